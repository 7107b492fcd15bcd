#include "app/history.h"

#include <cstring>

namespace vclay::app {
namespace {

std::size_t grid_bytes(const State& s) {
  std::size_t b = s.density.size() * sizeof(float);
  for (const auto& p : s.props) b += p.size() * sizeof(float);
  return b;
}

std::size_t tools_bytes(const std::vector<Tool>& tools) {
  std::size_t b = 0;
  for (const Tool& t : tools) b += sizeof(Tool) + t.path.size() * sizeof(Key) + t.properties.size() * sizeof(PropertyValue);
  return b;
}

}  // namespace

std::size_t EditRecord::bytes() const {
  std::size_t b = sizeof(EditRecord) + label.size() + blocks.size() * sizeof(std::uint32_t) + data.size() * sizeof(float);
  if (whole) b += grid_bytes(*whole);
  if (tools) b += tools_bytes(*tools);
  return b;
}

void gather_block(const State& s, std::uint32_t b, std::vector<float>& out) {
  const BlockRange r = block_range(s.grid, b);
  const std::size_t row = std::size_t(r.hi.x - r.lo.x);
  auto rows = [&](const std::vector<float>& v) {
    for (int k = r.lo.z; k < r.hi.z; ++k)
      for (int j = r.lo.y; j < r.hi.y; ++j) {
        const float* p = &v[s.grid.index(r.lo.x, j, k)];
        out.insert(out.end(), p, p + row);
      }
  };
  rows(s.density);
  for (const auto& p : s.props) rows(p);
}

std::size_t scatter_block(State& s, std::uint32_t b, const std::vector<float>& in, std::size_t at) {
  const BlockRange r = block_range(s.grid, b);
  const std::size_t row = std::size_t(r.hi.x - r.lo.x);
  auto rows = [&](std::vector<float>& v) {
    for (int k = r.lo.z; k < r.hi.z; ++k)
      for (int j = r.lo.y; j < r.hi.y; ++j) {
        std::memcpy(&v[s.grid.index(r.lo.x, j, k)], &in[at], row * sizeof(float));
        at += row;
      }
  };
  rows(s.density);
  for (auto& p : s.props) rows(p);
  return at;
}

void History::reset(const State& s) {
  mirror_ = s;
  undo_.clear();
  redo_.clear();
  bytes_ = 0;
}

std::size_t History::bytes() const { return bytes_; }
std::size_t History::mirror_bytes() const { return grid_bytes(mirror_); }

void History::set_cap(std::size_t bytes) {
  cap_ = bytes;
  enforce_cap();
}

void History::enforce_cap() {
  // The redo records go first (they are the least likely to be wanted), then the oldest undo.
  while (bytes_ > cap_ && !redo_.empty()) {
    bytes_ -= redo_.front().bytes();
    redo_.pop_front();
  }
  while (bytes_ > cap_ && undo_.size() > 1) {
    bytes_ -= undo_.front().bytes();
    undo_.pop_front();
  }
}

bool History::commit(const State& s, const std::vector<std::uint8_t>& candidates, const std::string& label,
                     std::optional<std::vector<Tool>> tools_before) {
  if (s.grid.size != mirror_.grid.size || s.grid.cell != mirror_.grid.cell) {
    commit_whole(s, label, std::move(tools_before));
    return true;
  }
  EditRecord r;
  r.label = label;
  std::vector<float> now, before;
  for (std::size_t b = 0; b < candidates.size() && b < s.grid.block_count(); ++b) {
    if (!candidates[b]) continue;
    now.clear();
    before.clear();
    gather_block(s, std::uint32_t(b), now);
    gather_block(mirror_, std::uint32_t(b), before);
    if (std::memcmp(now.data(), before.data(), now.size() * sizeof(float)) == 0) continue;
    r.blocks.push_back(std::uint32_t(b));
    r.data.insert(r.data.end(), before.begin(), before.end());
    scatter_block(mirror_, std::uint32_t(b), now, 0);
  }
  r.step = mirror_.step;
  r.initial_mass = mirror_.initial_mass;
  r.added = mirror_.added;
  r.removed = mirror_.removed;
  mirror_.step = s.step;
  mirror_.initial_mass = s.initial_mass;
  mirror_.added = s.added;
  mirror_.removed = s.removed;
  if (r.blocks.empty() && !tools_before) return false;
  r.tools = std::move(tools_before);
  for (const EditRecord& e : redo_) bytes_ -= e.bytes();
  redo_.clear();
  bytes_ += r.bytes();
  undo_.push_back(std::move(r));
  enforce_cap();
  return true;
}

void History::commit_whole(const State& s, const std::string& label, std::optional<std::vector<Tool>> tools_before) {
  EditRecord r;
  r.label = label;
  r.whole = std::move(mirror_);
  r.tools = std::move(tools_before);
  mirror_ = s;
  for (const EditRecord& e : redo_) bytes_ -= e.bytes();
  redo_.clear();
  bytes_ += r.bytes();
  undo_.push_back(std::move(r));
  enforce_cap();
}

std::optional<std::string> History::swap(State& s, std::vector<Tool>& tools, std::deque<EditRecord>& from,
                                         std::deque<EditRecord>& to, std::vector<std::uint32_t>* blocks, bool* whole) {
  if (from.empty()) return std::nullopt;
  EditRecord r = std::move(from.back());
  from.pop_back();
  bytes_ -= r.bytes();
  if (whole) *whole = r.whole.has_value();
  if (blocks) {
    if (r.whole) blocks->clear();
    else *blocks = r.blocks;
  }
  if (r.whole) {
    std::swap(s, *r.whole);
    mirror_ = s;
  } else {
    std::vector<float> now;
    std::size_t at = 0;
    for (std::uint32_t b : r.blocks) {
      gather_block(s, b, now);
      scatter_block(s, b, r.data, at);
      at = scatter_block(mirror_, b, r.data, at);
    }
    r.data = std::move(now);
    std::swap(s.step, r.step);
    std::swap(s.initial_mass, r.initial_mass);
    std::swap(s.added, r.added);
    std::swap(s.removed, r.removed);
    mirror_.step = s.step;
    mirror_.initial_mass = s.initial_mass;
    mirror_.added = s.added;
    mirror_.removed = s.removed;
  }
  if (r.tools) std::swap(tools, *r.tools);
  std::string label = r.label;
  bytes_ += r.bytes();
  to.push_back(std::move(r));
  enforce_cap();
  return label;
}

std::optional<std::string> History::undo(State& s, std::vector<Tool>& tools, std::vector<std::uint32_t>* blocks, bool* whole) {
  return swap(s, tools, undo_, redo_, blocks, whole);
}
std::optional<std::string> History::redo(State& s, std::vector<Tool>& tools, std::vector<std::uint32_t>* blocks, bool* whole) {
  return swap(s, tools, redo_, undo_, blocks, whole);
}

}  // namespace vclay::app
