// Layer 2's way out for excess in full clay: the distance (cells) to the nearest cell with
// room, through cells with capacity, as the mean of the 6-connected and the 26-connected
// breadth-first distances. Reads: ρ, fields.phi (cover). Writes: room (dist and its search masks).
#include <algorithm>
#include <bit>
#include <cmath>
#include <tbb/blocked_range.h>
#include <type_traits>

#include "sim/layer2.h"

namespace vclay {

// Distance (cells) from every cell of the active blocks to the nearest cell with room, through
// cells with capacity: the way out for excess in full clay. Each search runs breadth-first,
// level by level, on bit masks: per active block, `enter` holds the cells the search may still
// enter (no room, capacity left, not reached yet) and `front` the cells reached at the last
// level, one bit a cell (bit lx + 8·ly of word lz). A level is the front grown by one cell,
// within the block and across its faces, and'ed with `enter`; only the blocks at or next to
// the front take part. Every cell gets its breadth-first level, a set computed block by block
// from the previous level alone, so the distances do not depend on the threads.
//
// The 6-connected distance alone is an L1 metric (a diagonal is √3 times as far as it is: the
// excess runs out along the axes and an injected ball grows into an octahedron); the
// 26-connected one alone is L∞ (a cube). Their mean is within 16 % of the Euclidean distance
// in every direction (1 along an axis, 1.06 on a face diagonal, 1.15 on a body diagonal).
// The 26-connected front grows along x, then y, then z (a separable dilation): along y it
// reads the x-grown front of the blocks beside it, along z the xy-grown one, so every block
// within one block of the front (active or not: an inactive block holds no front and no cell
// to enter, but a diagonal step between active blocks may cross its corner) takes part.
void room_distance(const Params& p, State& s, Workspace& w) {
  using Mask = CellMask;
  const GridSpec& g = s.grid;
  const auto& list = w.blocks.active.list;
  const std::size_t na = list.size();
  RoomScratch& room_s = w.room;
  room_s.mask_slot.resize(g.block_count());
  room_s.seed_enter.resize(na);
  room_s.seed_front.resize(na);
  room_s.enter.resize(na);
  room_s.front.resize(na);
  room_s.next.resize(na);
  // seeds (distance 0): the cells with room; the first front
  tbb::parallel_for(std::size_t(0), na, [&](std::size_t n) {
    const std::size_t b = list[n];
    room_s.mask_slot[b] = std::int32_t(n);
    const BlockRange r = block_range(g, b);
    Mask enter{}, front{};
    for (int k = r.lo.z; k < r.hi.z; ++k)
      for (int j = r.lo.y; j < r.hi.y; ++j)
        for (int i = r.lo.x; i < r.hi.x; ++i) {
          const std::size_t c = g.index(i, j, k);
          const bool seed = room(s, w, c) > p.excess_tolerance;
          room_s.dist.set(c, seed ? 0.0f : kInf);
          if (seed) set_cell_bit(front, r, i, j, k);
          else if (cover_of(w, c) < 1.0f) set_cell_bit(enter, r, i, j, k);
        }
    room_s.seed_enter[n] = enter;
    room_s.seed_front[n] = front;
  });
  const glm::ivec3 nbk = w.blocks.nblocks;
  const long bstride[3] = {1, long(nbk.x), long(nbk.x) * nbk.y};
  // the face neighbour of block b along axis a, direction d (−1, +1), as a block index; −1 if none
  auto neighbour_block = [&](std::size_t b, int a, int d) -> long {
    const long m = long(block_coords(nbk, b)[a]) + d;
    if (m < 0 || m >= (a == 0 ? nbk.x : a == 1 ? nbk.y : nbk.z)) return -1;
    return long(b) + d * bstride[a];
  };
  // the same neighbour as an active slot; −1 if none or not active
  auto neighbour_slot = [&](std::size_t b, int a, int d) -> std::int32_t {
    const long n = neighbour_block(b, a, d);
    return n >= 0 && w.blocks.active.flag[std::size_t(n)] ? room_s.mask_slot[std::size_t(n)] : -1;
  };
  constexpr std::uint64_t kCol0 = kMaskCol0, kCol7 = kMaskCol7;
  static const Mask kEmpty{};
  auto nonzero = [](const Mask& m) {
    std::uint64_t any = 0;
    for (std::uint64_t v : m) any |= v;
    return any != 0;
  };
  // grown along x within the block, with the fronts of the blocks on either side along x
  auto grow_x = [&](const Mask& f, const Mask& xm, const Mask& xp, int z) {
    return f[z] | ((f[z] << 1) & ~kCol0) | ((f[z] >> 1) & ~kCol7) | ((xm[z] & kCol7) >> 7) | ((xp[z] & kCol0) << 7);
  };
  std::vector<std::uint32_t>& fronts = room_s.fronts;
  // fn(block index) for every block of the grid within one block (26-neighbourhood) of a
  // front block, once per front block it neighbours
  auto each_block_around_fronts = [&](auto&& fn) {
    for (std::uint32_t n : fronts) {
      const glm::ivec3 bc = block_coords(nbk, list[n]);
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const glm::ivec3 m = bc + glm::ivec3(dx, dy, dz);
            if (m.x < 0 || m.y < 0 || m.z < 0 || m.x >= nbk.x || m.y >= nbk.y || m.z >= nbk.z) continue;
            fn(std::size_t(m.x + bstride[1] * m.y + bstride[2] * m.z));
          }
    }
  };
  std::vector<std::uint32_t>& cand = room_s.candidates;
  std::vector<std::uint32_t>& stamp = room_s.stamp;

  // One breadth-first search from the seeds: level(n, out) fills out (the next masks of
  // candidate slot n, the cells it reaches) from the fronts; reached(c, level) records a cell.
  auto search = [&](auto&& prepare_level, auto&& grow, auto&& reached) {
    std::copy(room_s.seed_enter.begin(), room_s.seed_enter.end(), room_s.enter.begin());
    std::copy(room_s.seed_front.begin(), room_s.seed_front.end(), room_s.front.begin());
    fronts.clear();
    stamp.assign(na, 0);
    for (std::size_t n = 0; n < na; ++n)
      if (nonzero(room_s.front[n])) fronts.push_back(std::uint32_t(n));
    for (std::uint32_t level = 1; !fronts.empty(); ++level) {
      prepare_level();
      cand.clear();
      // the blocks the front can reach with cells left to enter
      auto consider = [&](std::int32_t n) {
        if (n < 0 || stamp[std::size_t(n)] == level || !nonzero(room_s.enter[std::size_t(n)])) return;
        stamp[std::size_t(n)] = level;
        cand.push_back(std::uint32_t(n));
      };
      each_block_around_fronts([&](std::size_t mb) { consider(w.blocks.active.flag[mb] ? room_s.mask_slot[mb] : -1); });
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cand.size(), 4), [&](const tbb::blocked_range<std::size_t>& rg) {
        for (std::size_t t = rg.begin(); t != rg.end(); ++t) {
          const std::uint32_t n = cand[t];
          const std::size_t b = list[n];
          Mask& out = room_s.next[n];
          Mask& enter = room_s.enter[n];
          grow(b, n, out);
          const BlockRange r = block_range(g, b);
          for (int z = 0; z < kBlock; ++z) {
            const std::uint64_t v = out[z] & enter[z];
            enter[z] &= ~v;
            out[z] = v;
            for (std::uint64_t bits = v; bits; bits &= bits - 1) {
              const int l = std::countr_zero(bits);
              reached(g.index(r.lo.x + (l & 7), r.lo.y + (l >> 3), r.lo.z + z), level);
            }
          }
        }
      });
      // the new front: the candidates' next masks (every other block's front is empty)
      for (std::uint32_t n : fronts) room_s.front[n] = kEmpty;
      fronts.clear();
      for (std::uint32_t n : cand)
        if (nonzero(room_s.next[n])) {
          room_s.front[n] = room_s.next[n];
          fronts.push_back(n);
        }
    }
  };
  auto front_slot = [&](std::int32_t m) -> const Mask& { return m < 0 ? kEmpty : room_s.front[std::size_t(m)]; };

  // the 6-connected search: dist = its level
  search([] {},
         [&](std::size_t b, std::uint32_t n, Mask& out) {
           const Mask& f = room_s.front[n];
           const Mask &xm = front_slot(neighbour_slot(b, 0, -1)), &xp = front_slot(neighbour_slot(b, 0, 1));
           const Mask &ym = front_slot(neighbour_slot(b, 1, -1)), &yp = front_slot(neighbour_slot(b, 1, 1));
           const Mask &zm = front_slot(neighbour_slot(b, 2, -1)), &zp = front_slot(neighbour_slot(b, 2, 1));
           for (int z = 0; z < kBlock; ++z) {
             std::uint64_t v = ((f[z] << 1) & ~kCol0) | ((f[z] >> 1) & ~kCol7) | (f[z] << 8) | (f[z] >> 8);
             v |= ((xm[z] & kCol7) >> 7) | ((xp[z] & kCol0) << 7) | (ym[z] >> 56) | (yp[z] << 56);
             v |= z > 0 ? f[z - 1] : zm[kBlock - 1];
             v |= z < kBlock - 1 ? f[z + 1] : zp[0];
             out[z] = v;
           }
         },
         [&](std::size_t c, std::uint32_t level) { room_s.dist.set(c, float(level)); });

  // the 26-connected search: dist = ½ (6-connected level + its level)
  room_s.touched_stamp.resize(g.block_count());
  room_s.touched_slot.resize(g.block_count());
  auto touched_at = [&](long mb) -> std::int32_t {
    return mb >= 0 && room_s.touched_stamp[std::size_t(mb)] == room_s.level_stamp ? room_s.touched_slot[std::size_t(mb)] : -1;
  };
  auto front_of = [&](long mb) -> const Mask& {
    return mb >= 0 && w.blocks.active.flag[std::size_t(mb)] ? room_s.front[std::size_t(room_s.mask_slot[std::size_t(mb)])] : kEmpty;
  };
  auto prepare26 = [&] {
    // a new stamp for the level's blocks (all stamps cleared when the counter wraps)
    if (++room_s.level_stamp == 0) {
      std::fill(room_s.touched_stamp.begin(), room_s.touched_stamp.end(), 0u);
      room_s.level_stamp = 1;
    }
    std::vector<std::uint32_t>& touched = room_s.touched;
    touched.clear();
    each_block_around_fronts([&](std::size_t mb) {
      if (room_s.touched_stamp[mb] == room_s.level_stamp) return;
      room_s.touched_stamp[mb] = room_s.level_stamp;
      room_s.touched_slot[mb] = std::int32_t(touched.size());
      touched.push_back(std::uint32_t(mb));
    });
    room_s.grown_x.resize(touched.size());
    room_s.grown_xy.resize(touched.size());
    // along x: from the fronts of the block and of its two x neighbours
    tbb::parallel_for(std::size_t(0), touched.size(), [&](std::size_t t) {
      const std::size_t mb = touched[t];
      const Mask &f = front_of(long(mb)), &xm = front_of(neighbour_block(mb, 0, -1)), &xp = front_of(neighbour_block(mb, 0, 1));
      Mask& out = room_s.grown_x[t];
      for (int z = 0; z < kBlock; ++z) out[z] = grow_x(f, xm, xp, z);
    });
    // along y: from the x-grown fronts of the block and of its two y neighbours (a block whose
    // x-grown front is not kept has none: it is farther than one block from every front)
    auto grown_x = [&](long mb) -> const Mask& {
      const std::int32_t t = touched_at(mb);
      return t < 0 ? kEmpty : room_s.grown_x[std::size_t(t)];
    };
    tbb::parallel_for(std::size_t(0), touched.size(), [&](std::size_t t) {
      const std::size_t mb = touched[t];
      const Mask &x = room_s.grown_x[t], &ym = grown_x(neighbour_block(mb, 1, -1)), &yp = grown_x(neighbour_block(mb, 1, 1));
      Mask& out = room_s.grown_xy[t];
      for (int z = 0; z < kBlock; ++z) out[z] = x[z] | (x[z] << 8) | (x[z] >> 8) | (ym[z] >> 56) | (yp[z] << 56);
    });
  };
  auto grown_xy = [&](long mb) -> const Mask& {
    const std::int32_t t = touched_at(mb);
    return t < 0 ? kEmpty : room_s.grown_xy[std::size_t(t)];
  };
  search(prepare26,
         [&](std::size_t b, std::uint32_t, Mask& out) {
           // along z: from the xy-grown fronts of the block and of its two z neighbours
           const Mask &y = grown_xy(long(b)), &zm = grown_xy(neighbour_block(b, 2, -1)), &zp = grown_xy(neighbour_block(b, 2, 1));
           for (int z = 0; z < kBlock; ++z) out[z] = y[z] | (z > 0 ? y[z - 1] : zm[kBlock - 1]) | (z < kBlock - 1 ? y[z + 1] : zp[0]);
         },
         [&](std::size_t c, std::uint32_t level) { room_s.dist.set(c, 0.5f * room_s.dist[c] + 0.5f * float(level)); });
}

}  // namespace vclay
