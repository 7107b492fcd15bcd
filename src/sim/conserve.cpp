// Layer 2, volume conservation (MODEL.md §3 layer 2).
//
// Capacity: 1 − cov of the deform tools covering a cell (0 inside a tool); excess:
// max(0, ρ − capacity). Jacobi iterations (read one buffer, write another), each pouring all
// of a cell's excess into its 26 neighbours:
//   - excess in tool-covered cells pours away from the tools: weights s·(Φ_n − Φ_c)₊/ℓ,
//     Φ the smallest signed distance to the deform tools;
//   - other excess pours into room: weights s·room_n; with no room around, it diffuses to
//     the neighbours that have any capacity, weights s.
// Dilation (decision of MODEL.md): under-full cells inside the surface (½ ≤ ρ < 1, no tool)
// draw their deficit from their outer neighbours, down the gradient of ρ̃ (ρ blurred by a
// Gaussian of σ = dilation_sigma): weights s·(ρ̃_c − ρ̃_n)₊/ℓ, never more than a neighbour
// holds. The void so moves outward to the surface and the clay thins instead of swelling.
// Iterations stop when every cell's excess is ≤ excess_tolerance and the total is
// ≤ volume_tolerance·mass, when nothing changes, or after volume_iterations; what is left
// waits for the next step.
//
// Reads: ρ, ν, cover, phi. Writes: ρ, ν.
#include <algorithm>
#include <bit>
#include <cmath>
#include <tbb/blocked_range.h>
#include <type_traits>

#include "sim/stages.h"

namespace vclay {

// ---- the deform tools' fields at the end pose ----

// Φ = the smallest signed distance to the deform tools at the end pose. The tools that do
// not move in this sub-step are kept in static_phi for as long as they stay placed the same;
// phi is then static_phi with the moving tools' distances taken in (min is exact, so the
// order in which tools are taken does not matter).
void update_tool_fields(const Params& p, const SubStep& sub, State& s, Workspace& w) {
  (void)p;
  const GridSpec& g = s.grid;
  auto each_cell = [&](const CellBox& box, auto&& fn) {
    tbb::parallel_for(box.lo.z, box.hi.z, [&](int k) {
      for (int j = box.lo.y; j < box.hi.y; ++j)
        for (int i = box.lo.x; i < box.hi.x; ++i) fn(g.index(i, j, k), i, j, k);
    });
  };
  auto take_in = [&](LazyInfFloats& field, const ToolFrame& f, const CellBox& box) {
    each_cell(box, [&](std::size_t c, int i, int j, int k) {
      double d = tool_sdf(*f.tool, f.end, g.centre(i, j, k)) / g.cell;
      field.set(c, std::min(field[c], float(d)));
    });
  };
  std::vector<Workspace::Placement> key;
  std::vector<const ToolFrame*> moving;
  for (const ToolFrame& f : sub.deform) {
    if (f.moving) moving.push_back(&f);
    else key.push_back({f.tool->shape, f.tool->grab, f.end});
  }
  if (key != w.static_key) {  // the static tools changed: rebuild static_phi and all of phi
    for (const auto* boxes : {&w.static_boxes, &w.tool_boxes})
      for (const CellBox& b : *boxes) each_cell(b, [&](std::size_t c, int, int, int) { w.phi.set(c, kInf); });
    for (const CellBox& b : w.static_boxes) each_cell(b, [&](std::size_t c, int, int, int) { w.static_phi.set(c, kInf); });
    w.static_boxes.clear();
    w.tool_boxes.clear();
    for (const ToolFrame& f : sub.deform) {
      if (f.moving) continue;
      CellBox box = cells_near_tool(g, *f.tool, f.end, 2.0);
      w.static_boxes.push_back(box);
      take_in(w.static_phi, f, box);
    }
    for (const CellBox& b : w.static_boxes) each_cell(b, [&](std::size_t c, int, int, int) { w.phi.set(c, w.static_phi[c]); });
    w.static_key = std::move(key);
  } else {  // undo the moving tools' last boxes: the static tools' Φ there (+∞ elsewhere)
    for (const CellBox& b : w.tool_boxes) each_cell(b, [&](std::size_t c, int, int, int) { w.phi.set(c, w.static_phi[c]); });
    w.tool_boxes.clear();
  }
  for (const ToolFrame* f : moving) {
    CellBox box = cells_near_tool(g, *f->tool, f->end, 2.0);
    w.tool_boxes.push_back(box);
    take_in(w.phi, *f, box);
  }
}

namespace {

enum : std::uint8_t { kNone = 0, kAway = 1, kRoomInside = 2, kRoom = 3, kToward = 4, kFree = 5 };

// Room a cell offers to poured excess. Cells a tool touches offer none: excess poured there
// would only be poured away from the tool again.
[[gnu::always_inline]] inline double room(const State& s, const Workspace& w, std::size_t n) {
  return cover_of(w, n) > 0.0f ? 0.0 : std::max(0.0, 1.0 - double(s.density[n]));
}

// What a pour weight reads of the receiving cell, loaded once where one receiver meets many
// donors (the gather); where one donor meets many receivers (the plan) the weights below
// are inlined with a fixed mode and the fields they do not use are never loaded.
struct Receiver {
  double phi, room_dist, room, density_floor;
  bool inside, free;
};
[[gnu::always_inline]] inline Receiver receiver(const State& s, const Workspace& w, std::size_t n) {
  return {double(w.phi[n]), double(w.room_dist[n]), room(s, w, n), std::max(double(s.density[n]), 1e-3),
          s.density[n] >= 0.5f, cover_of(w, n) < 1.0f};
}

// The weight with which a donor at cell c in mode M pours into receiver r (table entry q).
template <std::uint8_t M>
[[gnu::always_inline]] inline double pour_weight(const Workspace& w, std::size_t c, const Receiver& r, const Neighbour& q) {
  if constexpr (M == kAway) return q.stencil * std::max(0.0, r.phi - double(w.phi[c])) / q.length;
  if constexpr (M == kRoomInside) return r.inside ? q.stencil * r.room : 0.0;
  if constexpr (M == kRoom) return q.stencil * r.room * r.density_floor;
  if constexpr (M == kToward) return q.stencil * std::max(0.0, double(w.room_dist[c]) - r.room_dist) / q.length;
  if constexpr (M == kFree) return r.free ? q.stencil : 0.0;
  return 0.0;
}
[[gnu::always_inline]] inline double pour_weight(std::uint8_t mode, const Workspace& w, std::size_t c, const Receiver& r, const Neighbour& q) {
  switch (mode) {
    case kAway: return pour_weight<kAway>(w, c, r, q);
    case kRoomInside: return pour_weight<kRoomInside>(w, c, r, q);
    case kRoom: return pour_weight<kRoom>(w, c, r, q);
    case kToward: return pour_weight<kToward>(w, c, r, q);
    case kFree: return pour_weight<kFree>(w, c, r, q);
    default: return 0.0;
  }
}
template <std::uint8_t M>
using PourMode = std::integral_constant<std::uint8_t, M>;

// The weight with which a drawer at c draws from neighbour n (dilation), 0 if n is no source.
[[gnu::always_inline]] inline double draw_weight(const Params& p, const State& s, const Workspace& w, std::size_t c, std::size_t n,
                          const Neighbour& q) {
  if (cover_of(w, n) > 0.0f || s.density[n] < p.rho_empty) return 0.0;
  double drop = double(w.blur[c]) - double(w.blur[n]);
  if (drop <= p.dilation_margin) return 0.0;
  return q.stencil * drop / q.length;
}



// ρ̃ over the active blocks: separable Gaussian. Each pass reads the previous one within
// R cells, so the x pass covers the active blocks grown by two, the y pass grown by one.
void blur_density(const Params& p, State& s, Workspace& w) {
  const GridSpec& g = s.grid;
  const int R = int(std::ceil(2.0 * p.dilation_sigma));  // ≤ 8 = kBlock
  std::vector<double> ker(static_cast<std::size_t>(2 * R + 1));
  double tot = 0.0;
  for (int r = -R; r <= R; ++r) tot += ker[r + R] = std::exp(-0.5 * r * r / (p.dilation_sigma * p.dilation_sigma));
  for (double& v : ker) v /= tot;
  const long stride[3] = {1, long(g.size.x), long(g.size.x) * g.size.y};
  // quiet[a][b]: pass a's result is zero over block b — no clay within R ≤ kBlock cells along
  // the axes blurred so far (the block and its neighbours along them hold none), so every
  // tap reads 0 and the sum is exactly 0
  const glm::ivec3 nbk = w.nblocks;
  const std::size_t nblk = g.block_count();
  std::vector<std::uint8_t> quiet[4];
  quiet[0].resize(nblk);
  for (std::size_t b = 0; b < nblk; ++b) quiet[0][b] = !w.occupied.flag[b];
  const std::size_t bstride[3] = {1, std::size_t(nbk.x), std::size_t(nbk.x) * std::size_t(nbk.y)};
  for (int a = 0; a < 3; ++a) {
    quiet[a + 1] = quiet[a];
    for (std::size_t b = 0; b < nblk; ++b) {
      if (!quiet[a][b]) continue;
      const int coord = a == 0 ? int(b % bstride[1]) : a == 1 ? int((b / bstride[1]) % std::size_t(nbk.y)) : int(b / bstride[2]);
      const int nmax = a == 0 ? nbk.x : a == 1 ? nbk.y : nbk.z;
      if ((coord > 0 && !quiet[a][b - bstride[a]]) || (coord + 1 < nmax && !quiet[a][b + bstride[a]])) quiet[a + 1][b] = 0;
    }
  }
  auto pass = [&](int axis, const float* src, LazyArray<float>& out) {
    const long st = stride[axis];
    for_active_blocks(g, w, [&](std::size_t b, BlockRange r) {
      const int nx = r.hi.x - r.lo.x;
      if (quiet[axis + 1][b]) {
        for (int k = r.lo.z; k < r.hi.z; ++k)
          for (int j = r.lo.y; j < r.hi.y; ++j) std::fill_n(&out[g.index(r.lo.x, j, k)], nx, 0.0f);
        return;
      }
      for (int k = r.lo.z; k < r.hi.z; ++k)
        for (int j = r.lo.y; j < r.hi.y; ++j) {
          const long c0 = long(g.index(r.lo.x, j, k));
          const int x[3] = {r.lo.x, j, k};
          // the taps inside the grid, the same for the whole row (x: away from the grid's faces)
          const bool row_same = axis != 0 || (r.lo.x - R >= 0 && r.hi.x - 1 + R <= g.size.x - 1);
          if (row_same) {
            const int olo = std::max(-R, -x[axis]), ohi = std::min(R, g.size[axis] - 1 - x[axis]);
            double acc[kBlock] = {};
            // per cell, the same sum in the same order (o ascending) as the cell-wise loop
            for (int o = olo; o <= ohi; ++o) {
              const double kw = ker[o + R];
              const float* in = src + c0 + o * st;
              for (int i = 0; i < nx; ++i) acc[i] += kw * double(in[i]);
            }
            for (int i = 0; i < nx; ++i) out[std::size_t(c0 + i)] = float(acc[i]);
            continue;
          }
          for (int i = 0; i < nx; ++i) {
            const int xi = r.lo.x + i;
            const int olo = std::max(-R, -xi), ohi = std::min(R, g.size.x - 1 - xi);
            double acc = 0.0;
            for (int o = olo; o <= ohi; ++o) acc += ker[o + R] * double(src[c0 + i + o]);
            out[std::size_t(c0 + i)] = float(acc);
          }
        }
    });
  };
  const BlockSet base = w.active;
  BlockSet grown1 = base;
  dilate_blocks(g, grown1.flag);
  grown1.rebuild_list();
  w.active = grown1;
  dilate_blocks(g, w.active.flag);
  w.active.rebuild_list();
  // w.limit is free until the dilation's pass 2 writes it: it holds the passes in between
  pass(0, s.density.data(), w.limit);
  w.active = grown1;
  pass(1, w.limit.data(), w.blur);
  w.active = base;
  pass(2, w.blur.data(), w.limit);
  std::swap(w.blur, w.limit);
  ++w.blur_epoch;  // every block's DropMask is out of date
}

// Grow the blocks marked in w.block_changed by one and make those of them that are active
// the active set.
void narrow_active(const GridSpec& g, Workspace& w) {
  std::vector<std::uint8_t> f(w.active.flag.size(), 0);
  for (std::uint32_t b : w.active.list) f[b] = w.block_changed[b];
  dilate_blocks(g, f);
  for (std::size_t b = 0; b < f.size(); ++b) f[b] &= w.active.flag[b];
  w.active.flag.swap(f);
  rebuild_active(g, w);
}

// Distance (cells, 6-connected) from every cell of the active blocks to the nearest cell with
// room, through cells with capacity: the way out for excess in full clay. A breadth-first
// search level by level on bit masks: per active block, `enter` holds the cells the search may
// still enter (no room, capacity left, not reached yet) and `front` the cells reached at the
// last level, one bit a cell (bit lx + 8·ly of word lz). A level is the front grown by one
// cell along the six axes, within the block and across its faces, and'ed with `enter`; only
// the blocks at or next to the front take part. Every cell gets its breadth-first level, a
// set computed block by block from the previous level alone, so the distances do not depend
// on the threads.
}  // namespace

void room_distance(const Params& p, State& s, Workspace& w) {
  using Mask = Workspace::CellMask;
  const GridSpec& g = s.grid;
  const auto& list = w.active.list;
  const std::size_t na = list.size();
  w.mask_slot.resize(g.block_count());
  w.room_enter.resize(na);
  w.room_front.resize(na);
  w.room_next.resize(na);
  // seeds (distance 0): the cells with room; the first front
  tbb::parallel_for(std::size_t(0), na, [&](std::size_t n) {
    const std::size_t b = list[n];
    w.mask_slot[b] = std::int32_t(n);
    const BlockRange r = block_range(g, b);
    Mask enter{}, front{};
    for (int k = r.lo.z; k < r.hi.z; ++k)
      for (int j = r.lo.y; j < r.hi.y; ++j)
        for (int i = r.lo.x; i < r.hi.x; ++i) {
          const std::size_t c = g.index(i, j, k);
          const bool seed = room(s, w, c) > p.excess_tolerance;
          w.room_dist.set(c, seed ? 0.0f : kInf);
          if (seed) set_cell_bit(front, r, i, j, k);
          else if (cover_of(w, c) < 1.0f) set_cell_bit(enter, r, i, j, k);
        }
    w.room_enter[n] = enter;
    w.room_front[n] = front;
  });
  const glm::ivec3 nbk = w.nblocks;
  const long bstride[3] = {1, long(nbk.x), long(nbk.x) * nbk.y};
  // the active face neighbour of block b along axis a, direction d (−1, +1), as a slot; −1 if none
  auto neighbour_slot = [&](std::size_t b, int a, int d) -> std::int32_t {
    const long coord = a == 0 ? long(b % std::size_t(nbk.x)) : a == 1 ? long((b / std::size_t(nbk.x)) % std::size_t(nbk.y))
                                                                  : long(b / (std::size_t(nbk.x) * nbk.y));
    const long m = coord + d;
    if (m < 0 || m >= (a == 0 ? nbk.x : a == 1 ? nbk.y : nbk.z)) return -1;
    const std::size_t n = std::size_t(long(b) + d * bstride[a]);
    return w.active.flag[n] ? w.mask_slot[n] : -1;
  };
  constexpr std::uint64_t kCol0 = Workspace::kMaskCol0, kCol7 = Workspace::kMaskCol7;
  static const Mask kEmpty{};
  auto nonzero = [](const Mask& m) {
    std::uint64_t any = 0;
    for (std::uint64_t v : m) any |= v;
    return any != 0;
  };
  // the front's blocks, then those and their neighbours with cells left to enter
  std::vector<std::uint32_t> fronts, cand;
  std::vector<std::uint32_t>& stamp = w.mask_stamp;
  stamp.assign(na, 0);
  for (std::size_t n = 0; n < na; ++n)
    if (nonzero(w.room_front[n])) fronts.push_back(std::uint32_t(n));
  for (std::uint32_t level = 1; !fronts.empty(); ++level) {
    cand.clear();
    auto consider = [&](std::int32_t n) {
      if (n < 0 || stamp[std::size_t(n)] == level || !nonzero(w.room_enter[std::size_t(n)])) return;
      stamp[std::size_t(n)] = level;
      cand.push_back(std::uint32_t(n));
    };
    for (std::uint32_t n : fronts) {
      consider(std::int32_t(n));
      for (int a = 0; a < 3; ++a)
        for (int d : {-1, 1}) consider(neighbour_slot(list[n], a, d));
    }
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cand.size(), 4), [&](const tbb::blocked_range<std::size_t>& rg) {
      for (std::size_t t = rg.begin(); t != rg.end(); ++t) {
        const std::uint32_t n = cand[t];
        const std::size_t b = list[n];
        const Mask& f = w.room_front[n];
        auto side = [&](int a, int d) -> const Mask& {
          const std::int32_t m = neighbour_slot(b, a, d);
          return m < 0 ? kEmpty : w.room_front[std::size_t(m)];
        };
        const Mask &xm = side(0, -1), &xp = side(0, 1), &ym = side(1, -1), &yp = side(1, 1), &zm = side(2, -1), &zp = side(2, 1);
        Mask& out = w.room_next[n];
        Mask& enter = w.room_enter[n];
        const BlockRange r = block_range(g, b);
        for (int z = 0; z < kBlock; ++z) {
          std::uint64_t v = ((f[z] << 1) & ~kCol0) | ((f[z] >> 1) & ~kCol7) | (f[z] << 8) | (f[z] >> 8);
          v |= ((xm[z] & kCol7) >> 7) | ((xp[z] & kCol0) << 7) | (ym[z] >> 56) | (yp[z] << 56);
          v |= z > 0 ? f[z - 1] : zm[kBlock - 1];
          v |= z < kBlock - 1 ? f[z + 1] : zp[0];
          v &= enter[z];
          enter[z] &= ~v;
          out[z] = v;
          for (std::uint64_t bits = v; bits; bits &= bits - 1) {
            const int l = std::countr_zero(bits);
            w.room_dist.set(g.index(r.lo.x + (l & 7), r.lo.y + (l >> 3), r.lo.z + z), float(level));
          }
        }
      }
    });
    // the new front: the candidates' next masks (every other block's front is empty)
    for (std::uint32_t n : fronts) w.room_front[n] = kEmpty;
    fronts.clear();
    for (std::uint32_t n : cand)
      if (nonzero(w.room_next[n])) {
        w.room_front[n] = w.room_next[n];
        fronts.push_back(n);
      }
  }
}

namespace {

// The cells of block b that are set in `bits` or have a set cell among their 26 neighbours
// (in the blocks around it), one bit a cell; returns whether any is. Separable: the layers
// grown along x, then y, then z, each across the block's faces.
bool near_bits(const Workspace& w, const std::vector<Workspace::CellMask>& bits, std::size_t b, Workspace::CellMask& out) {
  constexpr std::uint64_t kCol0 = Workspace::kMaskCol0, kCol7 = Workspace::kMaskCol7;
  const glm::ivec3 nbk = w.nblocks;
  const int x = int(b % std::size_t(nbk.x)), y = int((b / std::size_t(nbk.x)) % std::size_t(nbk.y)), z = int(b / (std::size_t(nbk.x) * nbk.y));
  static const Workspace::CellMask kEmpty{};
  auto at = [&](int dx, int dy, int dz) -> const Workspace::CellMask& {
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

// Pass 1 of pouring: each donor's excess, mode and normaliser, and the excess statistics.
void plan_pour(State& s, Workspace& w, double& max_e, double& total) {
  const GridSpec& g = s.grid;
  const Neighbour* nb = neighbours26();
  plan_visit(g, w, w.pour_plan);
  for (std::uint32_t b : w.active.list) w.block_changed[b] = 0;
  for_blocks(g, w.visit, [&](std::size_t b, BlockRange r) {
    double mx = 0.0, sum = 0.0;
    bool spill = false;
    Workspace::CellMask givers{};
    for (int k = r.lo.z; k < r.hi.z; ++k)
      for (int j = r.lo.y; j < r.hi.y; ++j)
        for (int i = r.lo.x; i < r.hi.x; ++i) {
          std::size_t c = g.index(i, j, k);
          double e = double(s.density[c]) - (1.0 - double(cover_of(w, c)));
          w.mode[c] = kNone;
          if (e <= 0.0) continue;
          mx = std::max(mx, e);
          sum += e;
          // excess in tool cells pours away from the tools; other excess fills the room around
          // it — inside the surface first, then the densest cells outside it, so that it does
          // not spread the fog tension has just gathered — and what the room cannot take heads
          // through the clay for the nearest room
          std::uint8_t first = kNone;
          double wsum = 0.0, room_sum = 0.0;
          bool any_room = false;  // any neighbour with room: without one kRoom weighs 0 too
          auto weigh_first = [&](auto tag) {
            constexpr std::uint8_t m = decltype(tag)::value;
            wsum = room_sum = 0.0;
            each_active_neighbour(
                g, w, i, j, k,
                [&](int q, std::size_t n) {
                  const Receiver rn = receiver(s, w, n);
                  double wt = pour_weight<m>(w, c, rn, nb[q]);
                  wsum += wt;
                  if (wt > 0.0) room_sum += rn.room;
                  if constexpr (m == kRoomInside) any_room |= rn.room > 0.0;
                },
                [&](int q, std::size_t n) {
                  const Receiver rn = receiver(s, w, n);
                  spill |= pour_weight<m>(w, c, rn, nb[q]) > 0.0;
                  if constexpr (m == kRoomInside) any_room |= rn.room > 0.0;
                });
            return wsum > 0.0;
          };
          if (cover_of(w, c) > 0.0f && weigh_first(PourMode<kAway>{})) first = kAway;
          else if (weigh_first(PourMode<kRoomInside>{})) first = kRoomInside;
          else if (any_room && weigh_first(PourMode<kRoom>{})) first = kRoom;
          double primary = first == kAway ? e : std::min(e, room_sum);
          std::uint8_t mode = 0;
          if (first != kNone && primary > 0.0) {
            mode = first;
            w.norm[c] = float(wsum);
            w.amount[c] = float(primary);
          } else {
            primary = 0.0;
          }
          double rest = e - primary;
          auto weigh_rest = [&](auto tag) {
            constexpr std::uint8_t m = decltype(tag)::value;
            double sum2 = 0.0;
            each_active_neighbour(
                g, w, i, j, k, [&](int q, std::size_t n) { sum2 += pour_weight<m>(w, c, receiver(s, w, n), nb[q]); },
                [&](int, std::size_t) { spill = true; });
            if (sum2 <= 0.0) return false;
            mode |= std::uint8_t(m << 4);
            w.limit[c] = float(sum2);
            w.amount2[c] = float(rest);
            return true;
          };
          if (rest > 0.0 && !weigh_rest(PourMode<kToward>{})) weigh_rest(PourMode<kFree>{});
          w.mode[c] = mode;
          if (mode != kNone) set_cell_bit(givers, r, i, j, k);
        }
    w.giver_bits[b] = givers;
    w.block_max[b] = mx;
    w.block_sum[b] = sum;
    w.block_changed[b] = w.pour_plan.work[b] = sum > 0.0;
    w.spill[b] = spill;
  });
  max_e = max_active(w);
  total = sum_active(w);
}

// Pass 2 of pouring over the blocks near donors: gather. Returns whether any cell changed.
bool pour_excess(State& s, Workspace& w) {
  const GridSpec& g = s.grid;
  const Neighbour* nb = neighbours26();
  narrow_active(g, w);
  return gather_commit(s, w, [&](std::size_t b, BlockRange r) {
    std::vector<double> nu(static_cast<std::size_t>(s.components()));
    Workspace::CellMask near;  // cells with a donor in or around them
    if (!near_bits(w, w.giver_bits, b, near)) return false;  // no donor near
    for (int k = r.lo.z; k < r.hi.z; ++k)
      for (int j = r.lo.y; j < r.hi.y; ++j)
        for (int i = r.lo.x; i < r.hi.x; ++i) {
          std::size_t c = g.index(i, j, k);
          double in = 0.0;
          std::fill(nu.begin(), nu.end(), 0.0);
          if (!cell_bit(near, r, i, j, k)) {  // no donor around: the cell keeps its content
            write_cell(s, w, c, w.next_index(b, i, j, k), 0.0, 0.0, nu);
            continue;
          }
          const Receiver rc = receiver(s, w, c);
          each_active_neighbour(g, w, i, j, k, [&](int q, std::size_t n) {
            std::uint8_t m = w.mode[n];
            if (m == kNone) return;
            double f = 0.0;
            if (m & 15) {
              double wt = pour_weight(m & 15, w, n, rc, nb[25 - q]);
              if (wt > 0.0) f += double(w.amount[n]) * wt / double(w.norm[n]);
            }
            if (m >> 4) {
              double wt = pour_weight(m >> 4, w, n, rc, nb[25 - q]);
              if (wt > 0.0) f += double(w.amount2[n]) * wt / double(w.limit[n]);
            }
            if (f <= 0.0) return;
            in += f;
            for (std::size_t v = 0; v < nu.size(); ++v) nu[v] += f * s.props[v][n];
          }, [](int, std::size_t) {});
          double out = 0.0;
          if (w.mode[c] & 15) out += double(w.amount[c]);
          if (w.mode[c] >> 4) out += double(w.amount2[c]);
          write_cell(s, w, c, w.next_index(b, i, j, k), out, in, nu);
        }
    return true;
  });
}

// One dilation iteration. Returns whether any cell changed.
bool draw_void(const Params& p, State& s, Workspace& w) {
  const GridSpec& g = s.grid;
  const Neighbour* nb = neighbours26();
  // pass 1: drawers — their deficit and normaliser
  bool any = false;
  plan_visit(g, w, w.draw_plan);
  for (std::uint32_t b : w.active.list) w.block_changed[b] = 0;
  // whether cell c has a neighbour (any, in the grid) with ρ̃ lower by more than the margin:
  // without one every draw weight is 0 (drop ≤ margin for the lowest neighbour, hence for
  // all), so the cell is no drawer and spills nothing. ρ̃ is fixed for the sub-step, so the
  // answer is kept per block until the next blur.
  auto may_draw = [&](std::size_t b, const BlockRange& r, int i, int j, int k, std::size_t c) {
    Workspace::DropMask& m = w.drop_mask[b];
    if (m.epoch != w.blur_epoch) m = Workspace::DropMask{{}, {}, w.blur_epoch};
    const int l = mask_index(r, i, j, k);
    const std::uint64_t bit = std::uint64_t(1) << (l & 63);
    if (m.checked[l >> 6] & bit) return (m.drop[l >> 6] & bit) != 0;
    float lowest = kInf;
    each_neighbour(g, i, j, k, [&](int, std::size_t n) { lowest = std::min(lowest, w.blur[n]); });
    const bool drop = double(w.blur[c]) - double(lowest) > p.dilation_margin;
    m.checked[l >> 6] |= bit;
    if (drop) m.drop[l >> 6] |= bit;
    return drop;
  };
  for_blocks(g, w.visit, [&](std::size_t b, BlockRange r) {
    bool drawers = false, spill = false;
    Workspace::CellMask bits{};
    for (int k = r.lo.z; k < r.hi.z; ++k)
      for (int j = r.lo.y; j < r.hi.y; ++j)
        for (int i = r.lo.x; i < r.hi.x; ++i) {
          std::size_t c = g.index(i, j, k);
          w.draw_mode[c] = 0;
          double rho = s.density[c];
          if (cover_of(w, c) > 0.0f || rho < 0.5 || 1.0 - rho <= p.dilation_tolerance) continue;
          if (!may_draw(b, r, i, j, k, c)) continue;
          double sum = 0.0;
          each_active_neighbour(
              g, w, i, j, k, [&](int q, std::size_t n) { sum += draw_weight(p, s, w, c, n, nb[q]); },
              [&](int q, std::size_t n) { spill |= draw_weight(p, s, w, c, n, nb[q]) > 0.0; });
          if (sum <= 0.0) continue;
          w.draw_mode[c] = 1;
          w.norm[c] = float(sum);
          w.amount[c] = float(1.0 - rho);
          drawers = true;
          set_cell_bit(bits, r, i, j, k);
        }
    w.drawer_bits[b] = bits;
    w.block_changed[b] = w.draw_plan.work[b] = drawers;
    w.spill[b] |= spill;
  });
  for (std::uint32_t b : w.active.list) any |= w.block_changed[b] != 0;
  if (!any) return false;
  narrow_active(g, w);

  // what neighbour drawers ask of cell n (same arithmetic in passes 2 and 3)
  auto asked_of = [&](int i, int j, int k, std::size_t n) {
    double req = 0.0;
    each_active_neighbour(g, w, i, j, k, [&](int q, std::size_t c) {
      if (w.draw_mode[c] == 0 || s.density[c] < 0.5f) return;
      double wt = draw_weight(p, s, w, c, n, nb[25 - q]);
      if (wt > 0.0) req += double(w.amount[c]) * wt / double(w.norm[c]);
    }, [](int, std::size_t) {});
    return req;
  };
  // pass 2: each source's limit, so that it never gives more than it holds
  // (cells with no drawer around are asked nothing: limit 1)
  for_active_blocks(g, w, [&](std::size_t b, BlockRange r) {
    Workspace::CellMask near;
    near_bits(w, w.drawer_bits, b, near);
    for (int k = r.lo.z; k < r.hi.z; ++k)
      for (int j = r.lo.y; j < r.hi.y; ++j)
        for (int i = r.lo.x; i < r.hi.x; ++i) {
          std::size_t n = g.index(i, j, k);
          const bool asked = cell_bit(near, r, i, j, k) && s.density[n] >= p.rho_empty;
          double req = asked ? asked_of(i, j, k, n) : 0.0;
          w.limit[n] = req > double(s.density[n]) ? float(double(s.density[n]) / req) : 1.0f;
        }
  });
  // pass 3: gather — drawers take, sources give
  return gather_commit(s, w, [&](std::size_t b, BlockRange r) {
    std::vector<double> nu(std::size_t(s.components()));
    Workspace::CellMask near;
    if (!near_bits(w, w.drawer_bits, b, near)) return false;  // no drawer near: unchanged
    for (int k = r.lo.z; k < r.hi.z; ++k)
      for (int j = r.lo.y; j < r.hi.y; ++j)
        for (int i = r.lo.x; i < r.hi.x; ++i) {
          std::size_t c = g.index(i, j, k);
          double in = 0.0;
          std::fill(nu.begin(), nu.end(), 0.0);
          if (!cell_bit(near, r, i, j, k)) {  // no drawer in or around it: unchanged
            write_cell(s, w, c, w.next_index(b, i, j, k), 0.0, 0.0, nu);
            continue;
          }
          if (w.draw_mode[c] != 0) {
            each_active_neighbour(g, w, i, j, k, [&](int q, std::size_t n) {
              double wt = draw_weight(p, s, w, c, n, nb[q]);
              if (wt <= 0.0) return;
              double f = double(w.amount[c]) * wt / double(w.norm[c]) * double(w.limit[n]);
              in += f;
              for (std::size_t v = 0; v < nu.size(); ++v) nu[v] += f * s.props[v][n];
            }, [](int, std::size_t) {});
          }
          double out = 0.0;
          if (s.density[c] >= p.rho_empty && cover_of(w, c) == 0.0f) out = asked_of(i, j, k, c) * double(w.limit[c]);
          write_cell(s, w, c, w.next_index(b, i, j, k), out, in, nu);
        }
    return true;
  });
}

// The cells flagged in the masks of the active blocks. A block without work since its last
// plan has an empty mask (its plan found no cell), so the count is the last plans' cells.
std::int64_t flagged_cells(const Workspace& w, const std::vector<Workspace::CellMask>& bits) {
  std::int64_t n = 0;
  for (std::uint32_t b : w.active.list)
    for (std::uint64_t word : bits[b]) n += std::popcount(word);
  return n;
}

}  // namespace

ConserveResult conserve_volume(const Params& p, State& s, Workspace& w) {
  ConserveResult res;
  const double mass = s.initial_mass + s.added - s.removed;
  bool have_room_distance = false, have_blur = false;
  w.pour_plan.fresh = w.draw_plan.fresh = true;
  for (int it = 0; it < p.volume_iterations; ++it) {
    update_active(s, w);
    if (!have_room_distance) { room_distance(p, s, w); have_room_distance = true; }
    double max_e, total;
    plan_pour(s, w, max_e, total);
    bool settled = max_e <= p.excess_tolerance && total <= p.volume_tolerance * std::max(mass, 1.0);
    bool changed = false;
    if (!settled) {
      res.givers += flagged_cells(w, w.giver_bits);
      changed |= pour_excess(s, w);
    }
    if (p.dilation) {
      update_active(s, w);
      if (!have_blur) { blur_density(p, s, w); have_blur = true; }
      const bool drew = draw_void(p, s, w);
      if (drew) res.drawers += flagged_cells(w, w.drawer_bits);
      changed |= drew;
    }
    wake_spilled(s.grid, w);
    res.changed |= changed;
    if (!changed) break;
    res.iterations = it + 1;
  }
  update_active(s, w);
  double max_e;
  plan_pour(s, w, max_e, res.excess_left);
  return res;
}

}  // namespace vclay
