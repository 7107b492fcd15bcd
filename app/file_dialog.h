// app/file_dialog.h — a file browser drawn with Dear ImGui (which has no native dialog):
// a path field, the directory's listing (sub-directories, then files of the wanted types),
// a file-type filter, and for saving a confirmation before replacing an existing file.
#pragma once
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "app/file_browse.h"

namespace vclay::app {

class FileDialog {
 public:
  enum class Mode { Open, Save };
  struct Filter {
    std::string label;              // "Documents (.vdb)"
    std::vector<std::string> exts;  // {".vdb"}; empty = all files
  };

  // Opens the dialog in `dir` with `name` filled in (saving).
  void open(std::string title, Mode mode, std::string dir, std::string name, std::vector<Filter> filters);
  bool is_open() const { return open_; }
  // Draws the dialog when it is open; returns the chosen path once, when the user confirms.
  std::optional<std::string> draw();
  // Extra controls under the listing (e.g. the export size), drawn every frame.
  std::function<void()> extra;
  const std::string& directory() const { return dir_; }
  // The filter chosen when the dialog closed (for an export: the format).
  int filter_index() const { return filter_; }

 private:
  void refresh();
  std::string title_;
  Mode mode_ = Mode::Open;
  std::string dir_, name_, error_;
  std::vector<Filter> filters_;
  int filter_ = 0;
  std::vector<DirEntry> entries_;
  bool open_ = false, request_open_ = false, confirm_ = false, hidden_ = false;
  std::string pending_;
  char path_buf_[1024] = {};
  char name_buf_[512] = {};
};

}  // namespace vclay::app
