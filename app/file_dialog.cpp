#include "app/file_dialog.h"

#include <cstdio>
#include <filesystem>
#include <imgui.h>

namespace vclay::app {

namespace fs = std::filesystem;

void FileDialog::open(std::string title, Mode mode, std::string dir, std::string name, std::vector<Filter> filters) {
  title_ = std::move(title);
  mode_ = mode;
  std::error_code ec;
  if (dir.empty() || !fs::is_directory(dir, ec)) dir = fs::current_path(ec).string();
  dir_ = fs::absolute(dir, ec).lexically_normal().string();
  name_ = std::move(name);
  filters_ = std::move(filters);
  if (filters_.empty()) filters_.push_back({"All files", {}});
  filter_ = 0;
  confirm_ = false;
  pending_.clear();
  std::snprintf(path_buf_, sizeof path_buf_, "%s", dir_.c_str());
  std::snprintf(name_buf_, sizeof name_buf_, "%s", name_.c_str());
  refresh();
  open_ = true;
  request_open_ = true;
}

void FileDialog::refresh() {
  entries_ = list_directory(dir_, filters_[filter_].exts, hidden_, &error_);
}

std::optional<std::string> FileDialog::draw() {
  if (!open_) return std::nullopt;
  const std::string id = title_ + "##file_dialog";
  if (request_open_) {
    ImGui::OpenPopup(id.c_str());
    request_open_ = false;
  }
  std::optional<std::string> chosen;
  ImGui::SetNextWindowSize(ImVec2(620, 460), ImGuiCond_Appearing);
  bool keep = true;
  if (!ImGui::BeginPopupModal(id.c_str(), &keep)) {
    open_ = false;
    return std::nullopt;
  }
  const std::vector<std::string>& exts = filters_[filter_].exts;
  auto go_to = [&](const std::string& d) {
    std::error_code ec;
    const fs::path p = fs::path(d).lexically_normal();
    if (fs::is_directory(p, ec)) {
      dir_ = p.string();
      std::snprintf(path_buf_, sizeof path_buf_, "%s", dir_.c_str());
      refresh();
    } else {
      error_ = d + ": not a directory";
    }
  };
  auto choose = [&](const std::string& name) {
    const std::string path = resolve_name(dir_, name, exts, mode_ == Mode::Save);
    if (path.empty()) return;
    std::error_code ec;
    if (mode_ == Mode::Open) {
      if (fs::is_regular_file(path, ec)) chosen = path;
      else if (fs::is_directory(path, ec)) go_to(path);
      else error_ = path + ": no such file";
    } else if (fs::is_directory(path, ec)) {
      go_to(path);
    } else if (fs::exists(path, ec)) {
      pending_ = path;  // ask before replacing it
      confirm_ = true;
    } else if (!fs::is_directory(fs::path(path).parent_path(), ec)) {
      error_ = fs::path(path).parent_path().string() + ": no such directory";
    } else {
      chosen = path;
    }
  };

  ImGui::SetNextItemWidth(-70);
  if (ImGui::InputText("##dir", path_buf_, sizeof path_buf_, ImGuiInputTextFlags_EnterReturnsTrue)) go_to(path_buf_);
  ImGui::SameLine();
  if (ImGui::Button("Up")) go_to((fs::path(dir_) / "..").string());
  const float footer = ImGui::GetFrameHeightWithSpacing() * 3.2f + (extra ? ImGui::GetFrameHeightWithSpacing() * 2 : 0);
  if (ImGui::BeginListBox("##entries", ImVec2(-1, -footer))) {
    std::string go, pick;
    for (const DirEntry& e : entries_) {
      char label[600];
      if (e.is_dir) std::snprintf(label, sizeof label, "[dir]  %s", e.name.c_str());
      else std::snprintf(label, sizeof label, "       %s  (%.1f kB)", e.name.c_str(), double(e.size) / 1024.0);
      const bool selected = !e.is_dir && e.name == name_buf_;
      if (ImGui::Selectable(label, selected, ImGuiSelectableFlags_AllowDoubleClick)) {
        if (e.is_dir) {
          go = (fs::path(dir_) / e.name).string();
        } else {
          std::snprintf(name_buf_, sizeof name_buf_, "%s", e.name.c_str());
          if (ImGui::IsMouseDoubleClicked(0)) pick = e.name;
        }
      }
    }
    ImGui::EndListBox();
    if (!go.empty()) go_to(go);
    if (!pick.empty()) choose(pick);
  }
  ImGui::SetNextItemWidth(-160);
  const bool enter = ImGui::InputText("File name", name_buf_, sizeof name_buf_, ImGuiInputTextFlags_EnterReturnsTrue);
  ImGui::SetNextItemWidth(220);
  if (ImGui::BeginCombo("Type", filters_[filter_].label.c_str())) {
    for (int i = 0; i < int(filters_.size()); ++i) {
      if (ImGui::Selectable(filters_[i].label.c_str(), i == filter_)) {
        filter_ = i;
        // Saving: the typed name follows the chosen type.
        if (mode_ == Mode::Save && !filters_[i].exts.empty()) {
          fs::path n(name_buf_);
          if (!n.empty()) std::snprintf(name_buf_, sizeof name_buf_, "%s", n.replace_extension(filters_[i].exts[0]).string().c_str());
        }
        refresh();
      }
    }
    ImGui::EndCombo();
  }
  ImGui::SameLine();
  if (ImGui::Checkbox("Hidden files", &hidden_)) refresh();
  if (extra) extra();
  if (!error_.empty()) ImGui::TextColored(ImVec4(1, 0.5f, 0.4f, 1), "%s", error_.c_str());
  if (ImGui::Button(mode_ == Mode::Open ? "Open" : "Save") || enter) choose(name_buf_);
  ImGui::SameLine();
  if (ImGui::Button("Cancel")) keep = false;

  if (confirm_) ImGui::OpenPopup("Replace?");
  if (ImGui::BeginPopupModal("Replace?", nullptr, ImGuiWindowFlags_AlwaysAutoResize)) {
    ImGui::Text("%s exists. Replace it?", pending_.c_str());
    if (ImGui::Button("Replace")) {
      chosen = pending_;
      confirm_ = false;
      ImGui::CloseCurrentPopup();
    }
    ImGui::SameLine();
    if (ImGui::Button("Keep it")) {
      confirm_ = false;
      ImGui::CloseCurrentPopup();
    }
    ImGui::EndPopup();
  }
  if (chosen || !keep) {
    open_ = false;
    ImGui::CloseCurrentPopup();
  }
  ImGui::EndPopup();
  return chosen;
}

}  // namespace vclay::app
