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

// projection.cpp — the sub-step's excess carried to the free surface by one Poisson solve
// over the box of the excess (docs/model.md, "Layer 2's projection"); wakes the box's blocks
// where clay flows. iterations: the solver's; cells: the box's.
struct ProjectionResult {
  bool changed = false;
  int iterations = 0;
  std::int64_t cells = 0;
};
ProjectionResult project_excess(const Params& p, State& s, Workspace& w);
// The pour's iterations before the projection: excess they carry out is near the surface,
// and what is left is deep (docs/model.md, "Layer 2's projection").
inline constexpr int kProjectionAfter = 4;
// The projection's box holds the cells with more excess than this (density): excess the pour
// has spread thinner is left to it.
inline constexpr double kProjectionSource = 0.01;
// The projection solves to this residual (density), and the pour leaves excess at most this
// (the solve's residual) where it is: a trace, not a giver.
inline constexpr double kGiveFloor = 1e-6;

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
