// Internal: layer 2's algorithms, each in its own file, and what they share.
#pragma once
#include <cstdint>
#include <vector>

#include "sim/stages.h"

namespace vclay {

// Room a cell offers to poured excess. Cells a tool touches offer none: excess poured there
// would only be poured away from the tool again.
[[gnu::always_inline]] inline double room(const State& s, const Workspace& w, std::size_t n) {
  return cover_of(w, n) > 0.0f ? 0.0 : std::max(0.0, 1.0 - double(s.density[n]));
}

// blur.cpp — ρ̃ over the active blocks and the blocks next to them (the dilation reads a
// cell's 26 neighbours): a separable Gaussian of σ = dilation_sigma.
void blur_density(const Params& p, State& s, Workspace& w);

// pour.cpp — pass 1 of pouring: each donor's excess, mode and normaliser, and the excess
// statistics (largest cell excess, total). Pass 2: the gather. Returns whether any cell changed.
void plan_pour(State& s, Workspace& w, double& max_e, double& total);
bool pour_excess(State& s, Workspace& w);

// dilation.cpp — one dilation iteration. Returns whether any cell changed.
bool draw_void(const Params& p, State& s, Workspace& w);

// conserve.cpp — grow the blocks marked in w.blocks.changed by one and make those of them that
// are active the active set.
void narrow_active(const GridSpec& g, Workspace& w);
// The cells of block b that are set in `bits` or have a set cell among their 26 neighbours
// (in the blocks around it), one bit a cell; returns whether any is.
bool near_bits(const Workspace& w, const std::vector<CellMask>& bits, std::size_t b, CellMask& out);
// The cells flagged in the masks of the active blocks.
std::int64_t flagged_cells(const Workspace& w, const std::vector<CellMask>& bits);

}  // namespace vclay
