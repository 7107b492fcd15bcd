// Layer 2, volume conservation (MODEL.md §3 layer 2).
//
// Capacity: 1 − cov of the deform tools covering a cell (0 inside a tool); excess:
// max(0, ρ − capacity). Jacobi iterations (read one buffer, write another), each pouring all
// of a cell's excess into its 26 neighbours:
//   - excess in tool-covered cells pours away from the tools, into clay before air:
//     weights s·(Φ_n − Φ_c)₊/ℓ·max(ρ_n, 10⁻³), Φ the smallest signed distance to the
//     deform tools;
//   - other excess pours into room: weights s·room_n; what the room cannot take heads down
//     the distance to the nearest room (room_distance.cpp); with none, it diffuses to the
//     neighbours that have any capacity, weights s.
// Dilation (decision of MODEL.md): under-full cells inside the surface (½ ≤ ρ < 1, no tool)
// draw their deficit from their outer neighbours, down the gradient of ρ̃ (ρ blurred by a
// Gaussian of σ = dilation_sigma): weights s·(ρ̃_c − ρ̃_n)₊/ℓ, never more than a neighbour
// holds. The void so moves outward to the surface and the clay thins instead of swelling.
// Projections (projection.cpp, docs/model.md "Layer 2's projection", "The void's projection"):
// at the start of iteration kVoidProjectionAt of a step's last sub-step the deep void goes to
// the surface band, which gives the clay, and at the start of iteration kProjectionAfter the
// excess left, deep in the clay, goes to the surface, each in one Poisson solve; the room
// distance (and after the void ρ̃) is then taken again.
// Iterations stop when every cell's excess is ≤ excess_tolerance and the total is
// ≤ volume_tolerance·mass, when nothing changes, or after volume_iterations; what is left
// waits for the next step.
//
// Reads: ρ, ν, fields.phi (Φ and cover). Writes: ρ, ν, and through its algorithms room, blur,
// pour, dilation, plan.
//
// The algorithms are in their own files: tool_fields.cpp (Φ), room_distance.cpp, blur.cpp,
// pour.cpp, dilation.cpp; this file holds the iteration loop.
#include <algorithm>
#include <bit>
#include <cmath>
#include <tbb/blocked_range.h>
#include <type_traits>

#include "sim/layer2.h"

namespace vclay {

// Grow the blocks marked in w.blocks.changed by one and make those of them that are active
// the active set.
void narrow_active(const GridSpec& g, Workspace& w) {
  std::vector<std::uint8_t>& f = w.blocks.scratch2;
  f.assign(w.blocks.active.flag.size(), 0);
  for (std::uint32_t b : w.blocks.active.list) f[b] = w.blocks.changed[b];
  dilate_blocks(g, f, w.blocks.scratch);
  for (std::size_t b = 0; b < f.size(); ++b) f[b] &= w.blocks.active.flag[b];
  w.blocks.active.flag.swap(f);
  rebuild_active(g, w);
}

// The cells of block b that are set in `bits` or have a set cell among their 26 neighbours
// (in the blocks around it), one bit a cell; returns whether any is. Separable: the layers
// grown along x, then y, then z, each across the block's faces.
bool near_bits(const Workspace& w, const std::vector<CellMask>& bits, std::size_t b, CellMask& out) {
  constexpr std::uint64_t kCol0 = kMaskCol0, kCol7 = kMaskCol7;
  const glm::ivec3 nbk = w.blocks.nblocks;
  const glm::ivec3 xyz = block_coords(nbk, b);
  const int x = xyz.x, y = xyz.y, z = xyz.z;
  static const CellMask kEmpty{};
  auto at = [&](int dx, int dy, int dz) -> const CellMask& {
    const int X = x + dx, Y = y + dy, Z = z + dz;
    if (X < 0 || Y < 0 || Z < 0 || X >= nbk.x || Y >= nbk.y || Z >= nbk.z) return kEmpty;
    return bits[std::size_t(X) + std::size_t(nbk.x) * (std::size_t(Y) + std::size_t(nbk.y) * std::size_t(Z))];
  };
  std::uint64_t grown_y[kBlock + 2];  // layers −1 … 8, grown along x and y
  for (int zz = -1; zz <= kBlock; ++zz) {
    const int dz = zz < 0 ? -1 : zz >= kBlock ? 1 : 0, l = (zz + kBlock) % kBlock;
    std::uint64_t grown_x[3];
    for (int dy = -1; dy <= 1; ++dy) {
      const std::uint64_t v = at(0, dy, dz)[std::size_t(l)];
      grown_x[dy + 1] = v | ((v << 1) & ~kCol0) | ((v >> 1) & ~kCol7) | ((at(-1, dy, dz)[std::size_t(l)] & kCol7) >> 7) |
                        ((at(1, dy, dz)[std::size_t(l)] & kCol0) << 7);
    }
    const std::uint64_t v = grown_x[1];
    grown_y[zz + 1] = v | (v << 8) | (v >> 8) | (grown_x[0] >> 56) | (grown_x[2] << 56);
  }
  std::uint64_t any = 0;
  for (int l = 0; l < kBlock; ++l) any |= out[std::size_t(l)] = grown_y[l] | grown_y[l + 1] | grown_y[l + 2];
  return any != 0;
}

// The cells flagged in the masks of the active blocks. A block without work since its last
// plan has an empty mask (its plan found no cell), so the count is the last plans' cells.
std::int64_t flagged_cells(const Workspace& w, const std::vector<CellMask>& bits) {
  std::int64_t n = 0;
  for (std::uint32_t b : w.blocks.active.list)
    for (std::uint64_t word : bits[b]) n += std::popcount(word);
  return n;
}

ConserveResult conserve_volume(const Params& p, State& s, Workspace& w, bool last_substep) {
  ConserveResult res;
  const double mass = s.initial_mass + s.added - s.removed;
  bool have_room_distance = false, have_blur = false;
  w.pour.plan.fresh = w.dilation.plan.fresh = true;
  // a projection: its statistics, and what its change takes again
  auto project = [&](ProjectionResult (*solve)(const Params&, State&, Workspace&), bool blur_again) {
    update_active(s, w);
    const ProjectionResult pr = solve(p, s, w);
    res.projection_iterations += pr.iterations;
    res.projection_cells += pr.cells;
    if (!pr.changed) return;
    res.changed = true;
    have_room_distance = false;
    if (blur_again) have_blur = false;
    w.pour.plan.fresh = w.dilation.plan.fresh = true;
  };
  for (int it = 0; it < p.volume_iterations; ++it) {
    // the void deep in the clay goes to the kept band in one solve, once a step (in its last
    // sub-step: a step of many sub-steps does not solve in each), then the room distance and
    // ρ̃ are taken again
    if (p.dilation && p.void_projection && last_substep && it == kVoidProjectionAt) project(project_void, true);
    // the excess the pour's first iterations left (deep in the clay) goes to the surface in one
    // solve; the pour and the dilation then settle it there, down a new room distance
    if (p.projection && it == kProjectionAfter) project(project_excess, false);
    update_active(s, w);
    if (!have_room_distance) { room_distance(p, s, w); have_room_distance = true; }
    double max_e, total;
    plan_pour(p, s, w, max_e, total);
    bool settled = max_e <= p.excess_tolerance && total <= p.volume_tolerance * std::max(mass, 1.0);
    bool changed = false;
    if (!settled) {
      res.givers += flagged_cells(w, w.pour.givers);
      changed |= pour_excess(s, w);
    }
    if (p.dilation) {
      update_active(s, w);
      if (!have_blur) { blur_density(p, s, w); have_blur = true; }
      const bool drew = draw_void(p, s, w);
      if (drew) res.drawers += flagged_cells(w, w.dilation.drawers);
      changed |= drew;
    }
    wake_spilled(s.grid, w);
    res.changed |= changed;
    if (!changed) break;
    res.iterations = it + 1;
  }
  update_active(s, w);
  double max_e;
  plan_pour(p, s, w, max_e, res.excess_left);
  return res;
}

}  // namespace vclay
