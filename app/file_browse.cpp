#include "app/file_browse.h"

#include <algorithm>
#include <cctype>
#include <filesystem>

namespace vclay::app {

namespace fs = std::filesystem;

namespace {
std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}
}  // namespace

bool has_extension(const std::string& path, const std::vector<std::string>& exts) {
  const std::string ext = lower(fs::path(path).extension().string());
  for (const std::string& e : exts)
    if (ext == lower(e)) return true;
  return false;
}

std::vector<DirEntry> list_directory(const std::string& dir, const std::vector<std::string>& exts, bool hidden,
                                     std::string* error) {
  std::vector<DirEntry> dirs, files;
  std::error_code ec;
  fs::directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec);
  if (ec) {
    if (error) *error = dir + ": " + ec.message();
    return {};
  }
  if (fs::path(dir).has_relative_path()) dirs.push_back({"..", true, 0});
  for (; it != fs::directory_iterator(); it.increment(ec)) {
    if (ec) break;
    const std::string name = it->path().filename().string();
    if (!hidden && !name.empty() && name[0] == '.') continue;
    std::error_code e2;
    if (it->is_directory(e2)) {
      dirs.push_back({name, true, 0});
    } else if (it->is_regular_file(e2) && (exts.empty() || has_extension(name, exts))) {
      files.push_back({name, false, it->file_size(e2)});
    }
  }
  auto by_name = [](const DirEntry& a, const DirEntry& b) { return a.name < b.name; };
  std::sort(dirs.begin() + (dirs.empty() || dirs[0].name != ".." ? 0 : 1), dirs.end(), by_name);
  std::sort(files.begin(), files.end(), by_name);
  dirs.insert(dirs.end(), files.begin(), files.end());
  if (error) error->clear();
  return dirs;
}

std::string resolve_name(const std::string& dir, const std::string& name, const std::vector<std::string>& exts,
                         bool add_extension) {
  if (name.empty()) return "";
  fs::path p(name);
  if (p.is_relative()) p = fs::path(dir) / p;
  std::string s = p.lexically_normal().string();
  if (add_extension && !exts.empty() && !has_extension(s, exts)) s += exts.front();
  return s;
}

}  // namespace vclay::app
