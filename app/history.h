// app/history.h — undo / redo that stores only what an edit changed.
//
// The history keeps a mirror of the state at the last commit. Committing an edit compares the
// candidate blocks (those Engine::changed_blocks() named during the edit, plus those edits outside
// step() marked) with the mirror, and keeps the mirror's contents of the blocks that differ:
// ρ and every property component of the block's cells, bit for bit. Undo swaps those blocks
// (and the step counter and mass accounting) between the state and the record, so the record
// then holds the undone contents for redo. Edits that change the grid (resample, new piece,
// import) keep the whole previous state instead. The session's tools (bases and pins) are
// saved with an edit when it changed them. Memory: the records' bytes, oldest dropped beyond
// the cap; the mirror costs one copy of the grids besides.
#pragma once
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "vclay/state.h"
#include "vclay/tool.h"

namespace vclay::app {

struct EditRecord {
  std::string label;
  std::vector<std::uint32_t> blocks;  // ascending
  std::vector<float> data;            // per block: ρ of its cells, then each component's
  std::optional<State> whole;         // the other side's whole state (grid changes)
  std::optional<std::vector<Tool>> tools;  // the other side's session tools
  int step = 0;
  double initial_mass = 0, added = 0, removed = 0;
  std::size_t bytes() const;
};

class History {
 public:
  // Starts over from `s` (no undo, no redo).
  void reset(const State& s);

  // Records the change from the mirror to `s` over the flagged candidate blocks (a flag per
  // grid block; blocks not flagged must not have changed) and, when given, the session's
  // tools as they were before the edit. Nothing is recorded when nothing changed. The redo
  // list is cleared when something is recorded. Returns whether it recorded.
  bool commit(const State& s, const std::vector<std::uint8_t>& candidates, const std::string& label,
              std::optional<std::vector<Tool>> tools_before = std::nullopt);
  // Records an edit that replaced the whole state (the mirror is the state before).
  void commit_whole(const State& s, const std::string& label, std::optional<std::vector<Tool>> tools_before = std::nullopt);

  // The state must equal the mirror (everything committed). Returns the label undone / redone,
  // or nothing when there is nothing to undo / redo. `tools` is swapped when the edit saved them.
  // `blocks`, when given, receives the blocks whose cells were swapped (for Engine::edited),
  // and `whole` whether the whole state was (then every block changed).
  std::optional<std::string> undo(State& s, std::vector<Tool>& tools, std::vector<std::uint32_t>* blocks = nullptr,
                                  bool* whole = nullptr);
  std::optional<std::string> redo(State& s, std::vector<Tool>& tools, std::vector<std::uint32_t>* blocks = nullptr,
                                  bool* whole = nullptr);

  std::size_t undo_depth() const { return undo_.size(); }
  std::size_t redo_depth() const { return redo_.size(); }
  std::size_t bytes() const;         // the records (undo and redo)
  std::size_t mirror_bytes() const;  // the mirror's grids
  const EditRecord* last() const { return undo_.empty() ? nullptr : &undo_.back(); }
  void set_cap(std::size_t bytes);
  std::size_t cap() const { return cap_; }
  const State& mirror() const { return mirror_; }

 private:
  std::optional<std::string> swap(State& s, std::vector<Tool>& tools, std::deque<EditRecord>& from, std::deque<EditRecord>& to,
                                  std::vector<std::uint32_t>* blocks, bool* whole);
  void enforce_cap();

  State mirror_;
  std::deque<EditRecord> undo_, redo_;
  std::size_t cap_ = std::size_t(512) << 20;
  std::size_t bytes_ = 0;
};

// ρ then every property component of block b's cells (x fastest), appended to `out`.
void gather_block(const State& s, std::uint32_t b, std::vector<float>& out);
// The inverse: writes block b's cells from `in` starting at `at`; returns the next position.
std::size_t scatter_block(State& s, std::uint32_t b, const std::vector<float>& in, std::size_t at);

}  // namespace vclay::app
