// The structure of an OpenVDB file, read with bounds checks (vdb_check.h). The layout followed
// is OpenVDB 10's (file format versions 222 to 224), as its readers consume it:
//
//   header        int64 magic 0x56444220, uint32 file version, uint32 library major, minor,
//                 char "has grid offsets", 36-character UUID
//   file metadata uint32 count, then per entry: string name, string type, uint32 size, value
//   grids         int32 count, then per grid: its descriptor (string unique name, string type,
//                 string instance parent, int64 grid, block and end offsets) followed by the
//                 grid itself at the grid offset: uint32 compression flags, grid metadata,
//                 transform (string map type, the map's doubles), topology (int32 buffer count,
//                 root: background, uint32 tiles, uint32 children, tiles, then each child's
//                 internal nodes depth-first: child mask, value mask, compressed values), and
//                 at the block offset the leaf buffers (value mask, compressed values), in the
//                 order OpenVDB reads them: root children by origin, nodes by mask position.
//
// Strings are uint32 length + bytes. Compressed values are a metadata byte (0–6), optional
// inactive values and selection mask, then a chunk: int64 n, n ≤ 0 meaning −n raw bytes, n > 0
// an n-byte zlib or Blosc stream. Every count and size is checked against the bytes that are
// left before anything is read, and the sizes OpenVDB 10.0 trusts (raw chunk sizes, Blosc
// header sizes, the delayed-load metadata's counts) against what the reader will expect.
#include "vdb_check.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <set>
#include <sys/mman.h>
#include <sys/stat.h>
#include <tuple>
#include <unistd.h>
#include <nlohmann/json.hpp>

namespace vclay {

namespace {

constexpr std::int64_t kMagic = 0x56444220;
constexpr std::uint32_t kOldestVersion = 222;  // OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION
constexpr std::uint32_t kNewestVersion = 224;  // OPENVDB_FILE_VERSION_MULTIPASS_IO (OpenVDB 10)
constexpr std::uint32_t kMaxNameBytes = 4096;  // grid and metadata names
constexpr std::uint32_t kMaxTypeBytes = 256;   // type names
constexpr std::int32_t kMaxGrids = 4096;
constexpr std::int32_t kMaxCoord = 1 << 30;    // |origin| of a root-level node, so bounds never overflow

// compression flags (io::COMPRESS_*)
constexpr std::uint32_t kZip = 1, kActiveMask = 2, kBlosc = 4;

struct Failure {
  std::uint64_t offset;
  std::string message;
};

std::string str(std::uint64_t v) { return std::to_string(v); }

// A cursor over the file's bytes; every read checks what is left first.
class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  std::size_t pos() const { return pos_; }
  std::size_t size() const { return size_; }
  std::size_t left() const { return size_ - pos_; }
  const std::uint8_t* here() const { return data_ + pos_; }

  [[noreturn]] void fail(std::uint64_t at, const std::string& message) const { throw Failure{at, message}; }
  [[noreturn]] void fail(const std::string& message) const { fail(pos_, message); }

  void need(std::uint64_t n, const std::string& what) const {
    if (n > left())
      fail(what + ": " + str(n) + " bytes expected, the file has " + str(left()) + " left (truncated?)");
  }
  void skip(std::uint64_t n, const std::string& what) {
    need(n, what);
    pos_ += std::size_t(n);
  }
  void seek(std::uint64_t to) { pos_ = std::size_t(to); }  // callers check to ≤ size()

  template <class T>
  T get(const std::string& what) {
    need(sizeof(T), what);
    T v;
    std::memcpy(&v, data_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }

  // uint32 length + bytes, the length at most `max`
  std::string string(const std::string& what, std::uint32_t max) {
    const std::size_t at = pos_;
    const std::uint32_t n = get<std::uint32_t>(what + " length");
    if (n > max) fail(at, what + ": length " + str(n) + " (expected at most " + str(max) + ")");
    need(n, what);
    std::string s(reinterpret_cast<const char*>(data_ + pos_), n);
    pos_ += n;
    return s;
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

bool all_finite(const std::uint8_t* p, int doubles) {
  for (int i = 0; i < doubles; ++i) {
    double d;
    std::memcpy(&d, p + 8 * i, 8);
    if (!std::isfinite(d)) return false;
  }
  return true;
}

// ---- metadata ----

// Fixed value sizes of OpenVDB's registered metadata types (string and __delayedload vary).
int metadata_size(const std::string& type) {
  static const std::pair<const char*, int> sizes[] = {
      {"bool", 1},   {"int32", 4},  {"int64", 8},  {"float", 4},  {"double", 8}, {"vec2i", 8},
      {"vec2s", 8},  {"vec2d", 16}, {"vec3i", 12}, {"vec3s", 12}, {"vec3d", 24}, {"vec4i", 16},
      {"vec4s", 16}, {"vec4d", 32}, {"mat4s", 64}, {"mat4d", 128}};
  for (const auto& [name, size] : sizes)
    if (type == name) return size;
  return -1;
}

// A Blosc chunk header (16 bytes: versions, flags, typesize, nbytes, blocksize, cbytes) that
// must announce `expect_bytes` uncompressed and exactly `chunk_bytes` compressed bytes.
// `padded`: the chunk may hold a buffer padded to 128 bytes (compression::bloscCompress pads
// shorter ones, and its reader decompresses into room for them).
void check_blosc_header(const Reader& r, std::uint64_t chunk_bytes, std::uint64_t expect_bytes, const std::string& what,
                        bool padded = false) {
  if (chunk_bytes < 16) r.fail(what + ": Blosc chunk of " + str(chunk_bytes) + " bytes (expected at least its 16-byte header)");
  std::uint32_t nbytes, blocksize, cbytes;
  std::memcpy(&nbytes, r.here() + 4, 4);
  std::memcpy(&blocksize, r.here() + 8, 4);
  std::memcpy(&cbytes, r.here() + 12, 4);
  if (nbytes != expect_bytes && !(padded && expect_bytes < 128 && nbytes == 128))
    r.fail(what + ": Blosc header announces " + str(nbytes) + " uncompressed bytes (expected " + str(expect_bytes) + ")");
  if (cbytes != chunk_bytes)
    r.fail(what + ": Blosc header announces " + str(cbytes) + " compressed bytes (expected the chunk's " + str(chunk_bytes) + ")");
  if (nbytes > 0 && (blocksize == 0 || blocksize > nbytes))
    r.fail(what + ": Blosc block size " + str(blocksize) + " (expected 1 to " + str(nbytes) + ")");
}

// io::DelayedLoadMetadata: uint32 count, uint32 mask bytes (0: count raw int8), mask, uint32
// size bytes (0xFFFFFFFF: none, 0: count raw int64), sizes — all inside its `size` bytes.
void check_delayed_load(Reader& r, std::uint32_t size, const std::string& what) {
  if (size == 0) return;
  const std::size_t end = r.pos() + size;
  Reader in = r;  // the entry's bytes only
  auto left = [&] { return end - in.pos(); };
  auto need = [&](std::uint64_t n, const std::string& part) {
    if (n > left()) in.fail(what + ": " + part + " needs " + str(n) + " bytes, the entry has " + str(left()) + " left");
  };
  need(8, "count and mask size");
  const std::uint32_t count = in.get<std::uint32_t>(what);
  const std::uint32_t mask_bytes = in.get<std::uint32_t>(what);
  if (mask_bytes > 0) {
    need(mask_bytes, "compressed mask");
    check_blosc_header(in, mask_bytes, count, what + " (mask)", true);
    in.skip(mask_bytes, what);
  } else {
    need(count, "mask");
    in.skip(count, what);
  }
  need(4, "size count");
  const std::uint32_t size_bytes = in.get<std::uint32_t>(what);
  if (size_bytes != 0xFFFFFFFFu) {
    if (size_bytes > 0) {
      need(size_bytes, "compressed sizes");
      check_blosc_header(in, size_bytes, std::uint64_t(count) * 8, what + " (sizes)", true);
      in.skip(size_bytes, what);
    } else {
      need(std::uint64_t(count) * 8, "sizes");
      in.skip(std::uint64_t(count) * 8, what);
    }
  }
  r.skip(size, what);
}

// Values of the file metadata that the document loader reads.
struct FileMeta {
  std::optional<std::array<std::int32_t, 3>> grid_size;
  std::size_t grid_size_at = 0;
  std::optional<std::string> extra_channels;
};

// MetaMap::readMeta: uint32 count, then name, type, uint32 size, value.
void check_metadata(Reader& r, const std::string& what, FileMeta* file_meta) {
  const std::size_t at = r.pos();
  const std::uint32_t count = r.get<std::uint32_t>(what + " count");
  if (count > r.left() / 12)
    r.fail(at, what + ": " + str(count) + " entries (expected at most " + str(r.left() / 12) +
                   ", as each takes at least 12 of the " + str(r.left()) + " bytes left)");
  for (std::uint32_t i = 0; i < count; ++i) {
    const std::string name = r.string(what + " entry " + str(i) + " name", kMaxNameBytes);
    const std::string entry = what + " '" + name + "'";
    const std::string type = r.string(entry + " type", kMaxTypeBytes);
    const std::size_t size_at = r.pos();
    const std::uint32_t size = r.get<std::uint32_t>(entry + " size");
    r.need(size, entry + " value");
    const int fixed = metadata_size(type);
    if (fixed >= 0 && size != std::uint32_t(fixed))
      r.fail(size_at, entry + ": a " + type + " of " + str(size) + " bytes (expected " + str(fixed) + ")");
    const std::uint8_t* v = r.here();
    if (type == "bool" && v[0] > 1) r.fail(entry + ": bool value " + str(v[0]) + " (expected 0 or 1)");
    const bool vclay = name.rfind("vclay_", 0) == 0;
    if (vclay && (type == "double" || type == "float")) {
      double d;
      if (type == "double") {
        std::memcpy(&d, v, 8);
      } else {
        float f;
        std::memcpy(&f, v, 4);
        d = f;
      }
      if (!std::isfinite(d)) r.fail(entry + ": a non-finite number (expected a finite " + type + ")");
    }
    if (file_meta && name == "vclay_grid_size" && type == "vec3i") {
      std::array<std::int32_t, 3> g;
      std::memcpy(g.data(), v, 12);
      file_meta->grid_size = g;
      file_meta->grid_size_at = std::size_t(v - r.here()) + r.pos();
    }
    if (file_meta && name == "vclay_extra_channels" && type == "string")
      file_meta->extra_channels = std::string(reinterpret_cast<const char*>(v), size);
    if (type == "__delayedload") {
      check_delayed_load(r, size, entry);
    } else {
      r.skip(size, entry);
    }
  }
}

// ---- transforms ----

// The linear maps of math/Maps.h and how many doubles each stores.
int map_doubles(const std::string& type) {
  static const std::pair<const char*, int> maps[] = {
      {"AffineMap", 16},        {"UnitaryMap", 16},      {"ScaleMap", 15},
      {"UniformScaleMap", 15},  {"TranslationMap", 3},   {"ScaleTranslateMap", 18},
      {"UniformScaleTranslateMap", 18}};
  for (const auto& [name, doubles] : maps)
    if (type == name) return doubles;
  return -1;
}

void check_transform(Reader& r, const std::string& grid) {
  const std::size_t at = r.pos();
  const std::string type = r.string(grid + " transform type", kMaxTypeBytes);
  const int doubles = map_doubles(type);
  if (doubles < 0)
    r.fail(at, grid + ": transform '" + type + "' (expected a linear map: AffineMap, UnitaryMap, ScaleMap, "
                      "UniformScaleMap, TranslationMap, ScaleTranslateMap or UniformScaleTranslateMap)");
  r.need(std::uint64_t(doubles) * 8, grid + " transform");
  if (!all_finite(r.here(), doubles)) r.fail(grid + ": transform " + type + " holds a non-finite number");
  r.skip(std::uint64_t(doubles) * 8, grid + " transform");
}

// ---- trees ----

struct TreeType {
  const char* name;
  int value_bytes;
  int floats;  // 4-byte floats (1 or 3) or 8-byte doubles (-1, -3) to check for finiteness; 0: integers
};
constexpr TreeType kTreeTypes[] = {
    {"Tree_float_5_4_3", 4, 1}, {"Tree_double_5_4_3", 8, -1}, {"Tree_int32_5_4_3", 4, 0}, {"Tree_int64_5_4_3", 8, 0},
    {"Tree_vec3i_5_4_3", 12, 0}, {"Tree_vec3s_5_4_3", 12, 3}, {"Tree_vec3d_5_4_3", 24, -3}};

std::string tree_type_list() {
  std::string s;
  for (const TreeType& t : kTreeTypes) s += (s.empty() ? "" : ", ") + std::string(t.name);
  return s;
}

bool finite_value(const TreeType& t, const std::uint8_t* p) {
  for (int i = 0; i < std::abs(t.floats); ++i) {
    if (t.floats > 0) {
      float f;
      std::memcpy(&f, p + 4 * i, 4);
      if (!std::isfinite(f)) return false;
    } else {
      double d;
      std::memcpy(&d, p + 8 * i, 8);
      if (!std::isfinite(d)) return false;
    }
  }
  return true;
}

std::uint64_t popcount(const std::uint8_t* mask, std::size_t bytes) {
  std::uint64_t n = 0;
  for (std::size_t i = 0; i < bytes; ++i) n += std::uint64_t(std::popcount(unsigned(mask[i])));
  return n;
}

class TreeChecker {
 public:
  TreeChecker(Reader& r, const TreeType& type, std::uint32_t compression, std::string grid)
      : r_(r), type_(type), compression_(compression), grid_(std::move(grid)) {}

  // Tree::readTopology; returns the leaves' active-value counts in the order their buffers follow.
  void topology() {
    const std::size_t at = r_.pos();
    const std::int32_t buffers = r_.get<std::int32_t>(grid_ + " buffer count");
    if (buffers != 1) r_.fail(at, grid_ + ": " + std::to_string(buffers) + " buffers per node (expected 1)");
    r_.need(std::uint64_t(type_.value_bytes), grid_ + " background");
    if (!finite_value(type_, r_.here())) r_.fail(grid_ + ": non-finite background value");
    r_.skip(std::uint64_t(type_.value_bytes), grid_ + " background");
    const std::size_t counts_at = r_.pos();
    const std::uint32_t tiles = r_.get<std::uint32_t>(grid_ + " root tile count");
    const std::uint32_t children = r_.get<std::uint32_t>(grid_ + " root child count");
    const std::uint64_t tile_bytes = 12 + std::uint64_t(type_.value_bytes) + 1;
    const std::uint64_t child_bytes = 12 + 2 * 4096 + 1;  // origin, masks, metadata byte at least
    if (tiles > r_.left() / tile_bytes || children > r_.left() / child_bytes ||
        std::uint64_t(tiles) * tile_bytes + std::uint64_t(children) * child_bytes > r_.left())
      r_.fail(counts_at, grid_ + ": " + str(tiles) + " root tiles and " + str(children) +
                             " root children do not fit in the " + str(r_.left()) + " bytes left");
    std::set<std::tuple<int, int, int>> origins;
    for (std::uint32_t n = 0; n < tiles; ++n) {
      const auto o = origin("root tile");
      if (!origins.insert(o).second) r_.fail(r_.pos() - 12, grid_ + ": two root entries at the same origin");
      r_.need(std::uint64_t(type_.value_bytes) + 1, grid_ + " root tile");
      if (!finite_value(type_, r_.here())) r_.fail(grid_ + ": non-finite tile value");
      r_.skip(std::uint64_t(type_.value_bytes), grid_ + " root tile");
      const std::uint8_t active = r_.get<std::uint8_t>(grid_ + " root tile state");
      if (active > 1) r_.fail(r_.pos() - 1, grid_ + ": tile state " + str(active) + " (expected 0 or 1)");
      bytes_ += 64;
    }
    for (std::uint32_t n = 0; n < children; ++n) {
      const auto o = origin("root child");
      if (!origins.insert(o).second) r_.fail(r_.pos() - 12, grid_ + ": two root entries at the same origin");
      roots_.push_back({o, {}});
      internal(/*log2=*/5, roots_.back().leaf_counts);
    }
    // RootNode::readBuffers visits its children in the order of its map: by origin
    std::sort(roots_.begin(), roots_.end(), [](const Root& a, const Root& b) { return a.origin < b.origin; });
  }

  // Tree::readBuffers: per leaf, its value mask and compressed values.
  void buffers() {
    for (const Root& root : roots_)
      for (std::uint64_t count : root.leaf_counts) {
        r_.need(64, grid_ + " leaf value mask");
        if (popcount(r_.here(), 64) != count)
          r_.fail(grid_ + ": leaf value mask with " + str(popcount(r_.here(), 64)) + " active values (expected " + str(count) +
                  ", as in the topology)");
        r_.skip(64, grid_ + " leaf value mask");
        compressed_values(512, count, "leaf values");
        ++leaves_;
      }
  }

  std::uint64_t leaves() const { return leaves_; }
  std::uint64_t bytes() const { return bytes_; }

 private:
  struct Root {
    std::tuple<int, int, int> origin;
    std::vector<std::uint64_t> leaf_counts;
  };

  std::tuple<int, int, int> origin(const char* what) {
    const std::size_t at = r_.pos();
    std::int32_t c[3];
    for (std::int32_t& v : c) v = r_.get<std::int32_t>(grid_ + " " + what + " origin");
    for (std::int32_t v : c)
      if (v % 4096 != 0 || v < -kMaxCoord || v > kMaxCoord)
        r_.fail(at, grid_ + ": " + what + " origin (" + std::to_string(c[0]) + ", " + std::to_string(c[1]) + ", " +
                        std::to_string(c[2]) + ") (expected multiples of 4096 within ±2³⁰)");
    return {c[0], c[1], c[2]};
  }

  // InternalNode::readTopology of a node of 2^(3·log2) entries (log2 5, then 4), then LeafNode's.
  void internal(int log2, std::vector<std::uint64_t>& leaf_counts) {
    const std::uint64_t entries = std::uint64_t(1) << (3 * log2);
    const std::uint64_t mask_bytes = entries / 8;
    r_.need(2 * mask_bytes, grid_ + " node masks");
    const std::uint8_t* child_mask = r_.here();
    const std::uint8_t* value_mask = r_.here() + mask_bytes;
    for (std::uint64_t b = 0; b < mask_bytes; ++b)
      if (child_mask[b] & value_mask[b])
        r_.fail(r_.pos() + mask_bytes + b, grid_ + ": a node entry marked both child and active tile");
    r_.skip(2 * mask_bytes, grid_ + " node masks");
    compressed_values(entries, popcount(value_mask, mask_bytes), "node values");
    bytes_ += entries * std::uint64_t(std::max(8, type_.value_bytes)) + 2 * mask_bytes + 64;
    for (std::uint64_t b = 0; b < mask_bytes; ++b)
      for (int bit = 0; bit < 8; ++bit) {
        if (!(child_mask[b] >> bit & 1)) continue;
        if (log2 == 5) {
          internal(4, leaf_counts);
        } else {
          r_.need(64, grid_ + " leaf value mask");
          leaf_counts.push_back(popcount(r_.here(), 64));
          r_.skip(64, grid_ + " leaf value mask");
          bytes_ += 512 * std::uint64_t(type_.value_bytes) + 128;
        }
      }
  }

  // io::readCompressedValues of `count` values, `active` of them on in the value mask.
  void compressed_values(std::uint64_t count, std::uint64_t active, const char* what) {
    const std::string part = grid_ + " " + what;
    const std::size_t at = r_.pos();
    const std::int8_t metadata = r_.get<std::int8_t>(part + " flag");
    if (metadata < 0 || metadata > 6) r_.fail(at, part + ": compression flag " + std::to_string(metadata) + " (expected 0 to 6)");
    const std::uint64_t vb = std::uint64_t(type_.value_bytes);
    if (metadata == 2 || metadata == 4 || metadata == 5) {
      const int inactive = metadata == 5 ? 2 : 1;
      r_.need(vb * std::uint64_t(inactive), part + " inactive values");
      for (int k = 0; k < inactive; ++k)
        if (!finite_value(type_, r_.here() + vb * std::uint64_t(k))) r_.fail(part + ": non-finite inactive value");
      r_.skip(vb * std::uint64_t(inactive), part + " inactive values");
    }
    if (metadata == 3 || metadata == 4 || metadata == 5) r_.skip(count / 8, part + " selection mask");
    const std::uint64_t n = (compression_ & kActiveMask) && metadata != 6 ? active : count;
    chunk(n * vb, part);
  }

  // io::readData: a Blosc or zlib chunk, or raw values
  void chunk(std::uint64_t expect_bytes, const std::string& part) {
    if (!(compression_ & (kZip | kBlosc))) {
      r_.skip(expect_bytes, part);
      return;
    }
    const std::size_t at = r_.pos();
    const std::int64_t n = r_.get<std::int64_t>(part + " chunk size");
    if (n <= 0) {
      const std::uint64_t raw = n == INT64_MIN ? UINT64_MAX : std::uint64_t(-n);
      if (raw != expect_bytes)
        r_.fail(at, part + ": uncompressed chunk of " + str(raw) + " bytes (expected " + str(expect_bytes) + ")");
      r_.skip(expect_bytes, part);
      return;
    }
    r_.need(std::uint64_t(n), part + " compressed chunk");
    if (compression_ & kBlosc) check_blosc_header(r_, std::uint64_t(n), expect_bytes, part);
    r_.skip(std::uint64_t(n), part);
  }

  Reader& r_;
  const TreeType& type_;
  std::uint32_t compression_;
  std::string grid_;
  std::vector<Root> roots_;
  std::uint64_t leaves_ = 0;
  std::uint64_t bytes_ = 0;
};

// ---- the file ----

void check_header(Reader& r, VdbSummary& summary) {
  if (r.size() < 8)
    r.fail(0, "not an OpenVDB file (" + str(r.size()) + " bytes, expected at least the 8-byte magic number)");
  const std::int64_t magic = r.get<std::int64_t>("magic number");
  if (magic != kMagic) r.fail(0, "not an OpenVDB file (expected the magic number 0x56444220)");
  const std::uint32_t version = r.get<std::uint32_t>("file format version");
  if (version < kOldestVersion || version > kNewestVersion)
    r.fail(8, "file format version " + str(version) + " (expected " + str(kOldestVersion) + " to " + str(kNewestVersion) +
                  ", as OpenVDB 10 writes)");
  summary.file_version = version;
  const std::uint32_t major = r.get<std::uint32_t>("library major version");
  const std::uint32_t minor = r.get<std::uint32_t>("library minor version");
  if (major < 1 || major > 99 || minor > 99)
    r.fail(12, "library version " + str(major) + "." + str(minor) + " (expected 1.0 to 99.99)");
  const std::uint8_t offsets = r.get<std::uint8_t>("grid offsets flag");
  if (offsets != 1)
    r.fail(20, "grid offsets flag " + str(offsets) + " (expected 1: a file written with grid offsets, as to a file)");
  r.need(36, "UUID");
  for (int i = 0; i < 36; ++i) {
    const char c = char(r.here()[i]);
    const bool dash = i == 8 || i == 13 || i == 18 || i == 23;
    if (dash ? c != '-' : !std::isxdigit(static_cast<unsigned char>(c)))
      r.fail(r.pos() + std::size_t(i), "UUID character (expected 36 characters, hexadecimal digits and dashes, 8-4-4-4-12)");
  }
  r.skip(36, "UUID");
}

// The dense state the document loader allocates for the file metadata's grid size and channels.
std::uint64_t dense_state_bytes(const FileMeta& meta) {
  if (!meta.grid_size) return 0;
  std::uint64_t cells = 1;
  for (std::int32_t n : *meta.grid_size) {
    if (n <= 0) return 0;  // the loader rejects it before allocating
    cells *= std::uint64_t(n);
  }
  std::uint64_t components = 1 + 1 + 3;  // density, fluidity, colour
  if (meta.extra_channels) {
    const nlohmann::json list = nlohmann::json::parse(*meta.extra_channels, nullptr, false);
    if (list.is_array())
      for (const nlohmann::json& c : list)
        if (c.is_object() && c.contains("components") && c["components"].is_number_integer())
          components += std::uint64_t(std::clamp<std::int64_t>(c["components"].get<std::int64_t>(), 0, 1 << 20));
  }
  // float per component per cell, with room for what a state keeps besides (flags, blocks)
  return cells * (4 * components + 4);
}

std::string gib(std::uint64_t bytes) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f GiB", double(bytes) / double(std::uint64_t(1) << 30));
  return b;
}

VdbSummary check_file(Reader& r, std::uint64_t max_load_bytes) {
  VdbSummary summary;
  check_header(r, summary);
  FileMeta meta;
  check_metadata(r, "file metadata", &meta);
  const std::uint64_t dense = dense_state_bytes(meta);
  if (dense > max_load_bytes)
    r.fail(meta.grid_size_at, "the document's grid (vclay_grid_size and channels) would need " + gib(dense) + " of memory (expected at most " +
                  gib(max_load_bytes) + ")");
  summary.load_bytes = dense;

  const std::size_t count_at = r.pos();
  const std::int32_t grids = r.get<std::int32_t>("grid count");
  if (grids < 0 || grids > kMaxGrids || std::uint64_t(grids) > r.left() / 36)
    r.fail(count_at, "grid count " + std::to_string(grids) + " (expected 0 to " +
                         std::to_string(std::min<std::uint64_t>(kMaxGrids, r.left() / 36)) + " for the bytes left)");
  for (std::int32_t g = 0; g < grids; ++g) {
    // the descriptor
    const std::string name = r.string("grid " + std::to_string(g) + " name", kMaxNameBytes);
    const std::string grid = "grid '" + name + "'";
    const std::size_t type_at = r.pos();
    const std::string type = r.string(grid + " type", kMaxTypeBytes);
    const TreeType* tree = nullptr;
    for (const TreeType& t : kTreeTypes)
      if (type == t.name) tree = &t;
    if (!tree)
      r.fail(type_at, grid + ": type '" + type + "' (expected one of " + tree_type_list() + "; half-float grids are not read)");
    const std::size_t parent_at = r.pos();
    if (!r.string(grid + " instance parent", kMaxNameBytes).empty())
      r.fail(parent_at, grid + ": an instance of another grid (expected grids with their own trees)");
    const std::size_t offsets_at = r.pos();
    const std::int64_t grid_pos = r.get<std::int64_t>(grid + " grid offset");
    const std::int64_t block_pos = r.get<std::int64_t>(grid + " block offset");
    const std::int64_t end_pos = r.get<std::int64_t>(grid + " end offset");
    const std::int64_t size = std::int64_t(r.size());
    if (grid_pos != std::int64_t(r.pos()) || block_pos <= grid_pos || end_pos < block_pos || end_pos > size)
      r.fail(offsets_at, grid + ": offsets " + std::to_string(grid_pos) + ", " + std::to_string(block_pos) + ", " +
                             std::to_string(end_pos) + " (expected " + str(r.pos()) + " right after the descriptor, then increasing, "
                             "within the file's " + str(r.size()) + " bytes)");

    // the grid: compression, metadata, transform, topology
    const std::size_t compression_at = r.pos();
    const std::uint32_t compression = r.get<std::uint32_t>(grid + " compression flags");
    if (compression > (kZip | kActiveMask | kBlosc))
      r.fail(compression_at, grid + ": compression flags " + str(compression) + " (expected a combination of 1, 2 and 4)");
    check_metadata(r, grid + " metadata", nullptr);
    check_transform(r, grid);
    TreeChecker checker(r, *tree, compression, grid);
    checker.topology();
    if (r.pos() != std::size_t(block_pos))
      r.fail(grid + ": topology ends at byte " + str(r.pos()) + " (expected the block offset " + std::to_string(block_pos) + ")");
    checker.buffers();
    if (r.pos() != std::size_t(end_pos))
      r.fail(grid + ": leaf buffers end at byte " + str(r.pos()) + " (expected the end offset " + std::to_string(end_pos) + ")");
    summary.grids.push_back({name, type, checker.leaves()});
    summary.load_bytes += checker.bytes();
    if (summary.load_bytes > max_load_bytes)
      r.fail(offsets_at, grid + ": loading the grids would need " + gib(summary.load_bytes) + " of memory (expected at most " +
                             gib(max_load_bytes) + ")");
  }
  // OpenVDB writes nothing after the last grid; bytes there are a damaged or joined file
  if (r.left() > 0)
    r.fail(r.pos(), str(r.left()) + " bytes after the last grid (expected the file to end at byte " + str(r.pos()) + ")");
  return summary;
}

}  // namespace

std::variant<VdbSummary, VdbProblem> check_vdb(const std::uint8_t* data, std::size_t size, std::uint64_t max_load_bytes) {
  Reader r(data, size);
  try {
    return check_file(r, max_load_bytes);
  } catch (const Failure& f) {
    return VdbProblem{f.offset, f.message};
  }
}

std::optional<InputError> check_vdb_file(const std::string& path, std::uint64_t max_load_bytes) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return InputError{path, "", std::string("cannot open: ") + std::strerror(errno)};
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return InputError{path, "", "not a regular file"};
  }
  if (st.st_size == 0) {
    ::close(fd);
    return InputError{path, "", "not an OpenVDB file (empty)"};
  }
  void* map = ::mmap(nullptr, std::size_t(st.st_size), PROT_READ, MAP_PRIVATE, fd, 0);
  ::close(fd);
  if (map == MAP_FAILED) return InputError{path, "", std::string("cannot read: ") + std::strerror(errno)};
  auto result = check_vdb(static_cast<const std::uint8_t*>(map), std::size_t(st.st_size), max_load_bytes);
  ::munmap(map, std::size_t(st.st_size));
  if (const VdbProblem* p = std::get_if<VdbProblem>(&result)) return InputError{path, "byte " + str(p->offset), p->message};
  return std::nullopt;
}

}  // namespace vclay
