// app/file_browse.h — the file dialog's logic without ImGui (app/file_dialog.h draws it):
// a directory's listing filtered by extension, and the path a typed name stands for.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace vclay::app {

struct DirEntry {
  std::string name;
  bool is_dir = false;
  std::uintmax_t size = 0;  // bytes, files only
};

// The sub-directories (first, "..") and the files of `dir` whose extension (any case) is one
// of `exts` (".vdb", ".json"; empty = every file), each group sorted by name; hidden entries
// (a leading '.') are left out unless `hidden`. A directory that cannot be read gives an empty
// list and `*error`.
std::vector<DirEntry> list_directory(const std::string& dir, const std::vector<std::string>& exts, bool hidden,
                                     std::string* error);

// Whether `path` ends with one of `exts` (any case).
bool has_extension(const std::string& path, const std::vector<std::string>& exts);

// The path a name typed in directory `dir` means: absolute names stay, relative ones are
// taken in `dir`; for saving, a name with none of `exts` gets the first one appended.
std::string resolve_name(const std::string& dir, const std::string& name, const std::vector<std::string>& exts,
                         bool add_extension);

}  // namespace vclay::app
