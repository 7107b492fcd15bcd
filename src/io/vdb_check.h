// vdb_check.h — a bounds-checked reading of an OpenVDB file's structure before OpenVDB sees it
// (internal to vclay_io). Debian's OpenVDB 10.0 trusts what it reads: sizes and counts in a
// hostile file become huge allocations or reads past a buffer. check_vdb walks the whole
// file as OpenVDB 10.0 would read it — header, file metadata, every grid descriptor, each
// grid's compression flags, metadata, transform, tree topology and leaf buffers, down to the
// size fields of every compressed chunk — and rejects what OpenVDB would misread, with the
// byte offset and what was expected there. It also bounds what loading would allocate.
// The format, as this reads it: docs/scene-format.md, "Documents".
#pragma once
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "vclay/scene.h"

namespace vclay {

// What loading a document may allocate at most: OpenVDB's trees plus vclay's dense state.
inline constexpr std::uint64_t kMaxDocumentLoadBytes = std::uint64_t(4) << 30;  // 4 GiB

struct VdbProblem {
  std::uint64_t offset = 0;  // byte offset in the file where the problem was found
  std::string message;       // what was expected there, and what was found
};

struct VdbGridInfo {
  std::string name;
  std::string type;          // e.g. "Tree_float_5_4_3"
  std::uint64_t leaves = 0;  // leaf nodes (8³ voxels) in its tree
};

struct VdbSummary {
  std::uint32_t file_version = 0;
  std::vector<VdbGridInfo> grids;
  std::uint64_t load_bytes = 0;  // estimate of what loading allocates (trees + dense state)
};

// Checks `size` bytes of a .vdb file held in memory. Never reads outside [data, data + size)
// and allocates only in proportion to the counts it has checked against `size`.
std::variant<VdbSummary, VdbProblem> check_vdb(const std::uint8_t* data, std::size_t size,
                                               std::uint64_t max_load_bytes = kMaxDocumentLoadBytes);

// Checks the file at `path` (mapped, not copied): nothing when it is fine, else an error whose
// `where` is "byte N".
std::optional<InputError> check_vdb_file(const std::string& path, std::uint64_t max_load_bytes = kMaxDocumentLoadBytes);

}  // namespace vclay
