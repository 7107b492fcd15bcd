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

// The dilation also fills band cells closer than this to a deform tool (cells).
inline constexpr float kDilateBandNearTool = 2.0f;

// Whether cell (i,j,k) lies on the surface band: a face neighbour (inside the grid; the grid's
// faces are walls) is outside the surface (ρ < ½). Its fraction places the surface between cell
// centres.
inline bool on_band(const GridSpec& g, const State& s, int i, int j, int k) {
  const std::size_t c = g.index(i, j, k), sy = std::size_t(g.size.x), sz = sy * std::size_t(g.size.y);
  return (i > 0 && s.density[c - 1] < 0.5f) || (i + 1 < g.size.x && s.density[c + 1] < 0.5f) ||
         (j > 0 && s.density[c - sy] < 0.5f) || (j + 1 < g.size.y && s.density[c + sy] < 0.5f) ||
         (k > 0 && s.density[c - sz] < 0.5f) || (k + 1 < g.size.z && s.density[c + sz] < 0.5f);
}

// The surface band that keeps its fractions: band clay (ρ ≥ ½, no tool) at least
// kDilateBandNearTool from every deform tool. The dilation does not fill it; the void's
// projection takes the clay it gives from it.
inline bool kept_band(const State& s, const Workspace& w, int i, int j, int k) {
  const std::size_t c = s.grid.index(i, j, k);
  return cover_of(w, c) == 0.0f && s.density[c] >= 0.5f && !(w.fields.phi[c] < kDilateBandNearTool) && on_band(s.grid, s, i, j, k);
}

// A cell the dilation fills (but for its ρ̃ test, dilation.cpp): clay (½ ≤ ρ < 1 −
// dilation_tolerance) no tool covers, off the kept band (the band within kDilateBandNearTool of
// a deform tool is filled).
inline bool void_source(const Params& p, const State& s, const Workspace& w, int i, int j, int k) {
  const std::size_t c = s.grid.index(i, j, k);
  const double rho = s.density[c];
  if (rho < 0.5 || 1.0 - rho <= p.dilation_tolerance || cover_of(w, c) > 0.0f) return false;
  return w.fields.phi[c] < kDilateBandNearTool || !on_band(s.grid, s, i, j, k);
}

// blur.cpp — ρ̃ over the active blocks and the blocks next to them (the dilation reads a
// cell's 26 neighbours): a separable Gaussian of σ = dilation_sigma. The blocks flagged in
// `also` (per block) are read as holding clay even where the schedule has none there (layer 3's
// grip contact raises ρ in cells of them, smooth.cpp).
void blur_density(const Params& p, State& s, Workspace& w, const std::vector<std::uint8_t>* also = nullptr);

// pour.cpp — pass 1 of pouring: each donor's excess, mode and normaliser, and the excess
// statistics (largest cell excess, total). Pass 2: the gather. Returns whether any cell changed.
void plan_pour(const Params& p, State& s, Workspace& w, double& max_e, double& total);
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
// The void (the deficit of clay a stretch leaves inside it) carried to the kept band by one
// solve, which gives it the clay: the surface gives way (docs/model.md, "The void's
// projection"). The band gives no more than it holds (an obstacle problem, by active sets).
ProjectionResult project_void(const Params& p, State& s, Workspace& w);
// The layer-2 iteration at whose start the void is projected.
inline constexpr int kVoidProjectionAt = 0;
// The void's box: the box of its sources grown by this (cells) and projection_margin at
// first, and then until it reaches kVoidBoxDepths times the deepest source's depth under the
// band (faces).
inline constexpr int kVoidReach = 8;
inline constexpr double kVoidBoxDepths = 1.5;
// The void's solve stops at this residual (density): below the dilation's tolerance, so what
// it leaves is left as it is.
inline constexpr double kVoidFloor = 1e-4;
// The void's box grows no larger than this (cells): the solve's time (about 0.5 µs a cell).
inline constexpr std::int64_t kVoidMaxCells = std::int64_t(1) << 18;
// The void's solves: a band cell that would give more than it holds gives all it holds, and
// the band around it the rest, for at most this many solves.
inline constexpr int kVoidSolves = 3;
// The void's sources: a deficit above this (density; a stretch's thin deficit, spread over much
// of the clay, is the dilation's) …
inline constexpr double kVoidSource = 0.05;
// … and clay this many cells along each axis on either side.
inline constexpr int kVoidDepth = 3;
// The void is projected once a source's deficit exceeds this (density).
inline constexpr double kVoidTrigger = 0.1;
// The pour's iterations before the projection: excess they carry out is near the surface,
// and what is left is deep (docs/model.md, "Layer 2's projection").
inline constexpr int kProjectionAfter = 4;
// The projection's box holds the cells with more excess than this (density): excess the pour
// has spread thinner is left to it.
inline constexpr double kProjectionSource = 0.01;
// The projection solves to this residual (density), and the pour's statistics leave out excess
// at most this (the solve's residual). (What the pour gives is excess above excess_tolerance:
// less is left where it is, a trace, not a giver; docs/model.md, "Layer 2's traces".)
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
