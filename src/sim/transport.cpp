// Layer 1, moving matter (MODEL.md §3, decision: finite-volume donor-cell transport).
//
// On the face between cells a and b the displacement is u = ½(δ_a + δ_b), or the clay side's
// δ alone when the other cell is empty. The flux is the upwind cell's clay times u·n, limited
// so that no cell gives more than it holds; properties travel with their clay (eq. 4, by
// property mass ρν). Each cell gathers from its own six faces, so the pass is deterministic.
// The grid boundary is a wall: no flux crosses it. Clay enters an empty cell only from a
// cell inside the surface (ρ ≥ ½): the front advances in whole cells (docs/model.md).
//
// Reads: ρ, ν, layer1.disp, layer1.reached. Writes: ρ, ν, plan.limiter, transport.fed.
#include <algorithm>

#include "sim/stages.h"

namespace vclay {

namespace {

const int kFace[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};

// Outward displacement through face q of cell c (toward neighbour n), in cells.
inline double face_out(const State& s, const Workspace& w, double empty, std::size_t c, std::size_t n, int q) {
  int axis = q / 2;
  double sign = (q & 1) ? -1.0 : 1.0;
  bool fc = s.density[c] >= empty, fn = s.density[n] >= empty;
  double u;
  const float* d = w.layer1.disp.plane(axis);
  if (fc && fn) u = 0.5 * (double(d[c]) + double(d[n]));
  else if (fc) u = d[c];
  else if (fn) u = d[n];
  else return 0.0;
  double out = sign * u;
  // the front advances in whole cells: clay enters an empty cell only from a cell inside
  // the surface (ρ ≥ ½), so a partly filled front is one cell thick and sheds no fog
  std::size_t donor = out > 0.0 ? c : n, receiver = out > 0.0 ? n : c;
  if (s.density[receiver] < empty && s.density[donor] < 0.5f) return 0.0;
  return out;
}

// Whether the face neighbour of cell ijk, at coordinate m along axis a, is in an active block.
inline bool face_active(const GridSpec& g, const Workspace& w, const int ijk[3], int a, int m) {
  int x[3] = {ijk[0], ijk[1], ijk[2]};
  x[a] = m;
  return active_at(g, w, x[0], x[1], x[2]);
}

// Whether block b and its six face neighbours hold no clay (ρ = 0 in every cell): then no face
// of b has clay on either side, so every flux is 0 and b is left as it is.
inline bool empty_with_faces(const Workspace& w, std::size_t b) {
  const glm::ivec3 n = w.blocks.nblocks;
  const auto& occ = w.blocks.occupied.flag;
  if (occ[b]) return false;
  const glm::ivec3 xyz = block_coords(n, b);
  const int x = xyz.x, y = xyz.y, z = xyz.z;
  const std::size_t sy = std::size_t(n.x), sz = std::size_t(n.x) * std::size_t(n.y);
  return !((x > 0 && occ[b - 1]) || (x + 1 < n.x && occ[b + 1]) || (y > 0 && occ[b - sy]) || (y + 1 < n.y && occ[b + sy]) ||
           (z > 0 && occ[b - sz]) || (z + 1 < n.z && occ[b + sz]));
}

}  // namespace

bool transport(const Params& p, State& s, Workspace& w) {
  const GridSpec& g = s.grid;
  const double empty = p.rho_empty;
  const long stride[3] = {1, long(g.size.x), long(g.size.x) * g.size.y};
  update_active(s, w);
  const LazyArray<std::uint8_t>& reached = w.layer1.reached;

  // pass 1: each cell's limiter, so that it never gives more than it holds
  for_active_blocks(g, w, [&](std::size_t b, BlockRange r) {
    bool spill = false;
    if (!w.blocks.occupied.flag[b]) {  // no clay: no cell gives anything
      for (int k = r.lo.z; k < r.hi.z; ++k)
        for (int j = r.lo.y; j < r.hi.y; ++j) std::fill_n(&w.plan.limiter[g.index(r.lo.x, j, k)], r.hi.x - r.lo.x, 1.0f);
      w.blocks.spill[b] = false;
      return;
    }
    for (int k = r.lo.z; k < r.hi.z; ++k)
      for (int j = r.lo.y; j < r.hi.y; ++j)
        for (int i = r.lo.x; i < r.hi.x; ++i) {
          std::size_t c = g.index(i, j, k);
          double out = 0.0;
          if (s.density[c] > 0.0f) {
            const int ijk[3] = {i, j, k};
            for (int q = 0; q < 6; ++q) {
              int a = q / 2, d = kFace[q][a];
              int m = ijk[a] + d;
              if (m < 0 || m >= g.size[a]) continue;
              if (!face_active(g, w, ijk, a, m)) { spill |= reached[c] != 0; continue; }
              out += std::max(0.0, face_out(s, w, empty, c, std::size_t(long(c) + d * stride[a]), q));
            }
          }
          w.plan.limiter[c] = out > 1.0 ? float(1.0 / out) : 1.0f;
        }
    w.blocks.spill[b] = spill;
  });

  // pass 2: gather — new content = old − outflows + inflows
  wake_spilled(g, w);  // for the next pass; this one keeps its active set
  return gather_commit(s, w, [&](std::size_t b, BlockRange r) {
    if (empty_with_faces(w, b)) {  // no flux: unchanged, and nothing fed
      for (int k = r.lo.z; k < r.hi.z; ++k)
        for (int j = r.lo.y; j < r.hi.y; ++j) std::fill_n(&w.transport.fed[g.index(r.lo.x, j, k)], r.hi.x - r.lo.x, std::uint8_t(0));
      return false;
    }
    return gather_block(
        s, w, b, r, [](int, int, int) { return true; },
        [&](int i, int j, int k, std::size_t c, Inflow& in) {
          const double rho = s.density[c];
          double out = 0.0;
          const int ijk[3] = {i, j, k};
          for (int q = 0; q < 6; ++q) {
            int a = q / 2, d = kFace[q][a];
            int m = ijk[a] + d;
            if (m < 0 || m >= g.size[a] || !face_active(g, w, ijk, a, m)) continue;
            std::size_t n = std::size_t(long(c) + d * stride[a]);
            double u = face_out(s, w, empty, c, n, q);
            if (u > 0.0) {
              out += rho * double(w.plan.limiter[c]) * u;
            } else if (u < 0.0) {
              double f = double(s.density[n]) * double(w.plan.limiter[n]) * -u;
              if (f <= 0.0) continue;
              in.add(f, n);
            }
          }
          w.transport.fed[c] = std::uint8_t((in.total() > 0.0 || out > 0.0 ? TransportScratch::kMoved : 0) |
                                            (in.total() > out ? TransportScratch::kFed : 0));
          return out;
        });
  });
}

}  // namespace vclay
