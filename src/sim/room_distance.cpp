// Layer 2's way out for excess in full clay: the 6-connected breadth-first distance (cells)
// to the nearest cell with room, through cells with capacity. Reads: ρ, fields.phi (cover).
// Writes: room (dist and its search masks).
#include <algorithm>
#include <bit>
#include <cmath>
#include <tbb/blocked_range.h>
#include <type_traits>

#include "sim/layer2.h"

namespace vclay {

// Distance (cells, 6-connected) from every cell of the active blocks to the nearest cell with
// room, through cells with capacity: the way out for excess in full clay. A breadth-first
// search level by level on bit masks: per active block, `enter` holds the cells the search may
// still enter (no room, capacity left, not reached yet) and `front` the cells reached at the
// last level, one bit a cell (bit lx + 8·ly of word lz). A level is the front grown by one
// cell along the six axes, within the block and across its faces, and'ed with `enter`; only
// the blocks at or next to the front take part. Every cell gets its breadth-first level, a
// set computed block by block from the previous level alone, so the distances do not depend
// on the threads.
void room_distance(const Params& p, State& s, Workspace& w) {
  using Mask = CellMask;
  const GridSpec& g = s.grid;
  const auto& list = w.blocks.active.list;
  const std::size_t na = list.size();
  w.room.mask_slot.resize(g.block_count());
  w.room.enter.resize(na);
  w.room.front.resize(na);
  w.room.next.resize(na);
  // seeds (distance 0): the cells with room; the first front
  tbb::parallel_for(std::size_t(0), na, [&](std::size_t n) {
    const std::size_t b = list[n];
    w.room.mask_slot[b] = std::int32_t(n);
    const BlockRange r = block_range(g, b);
    Mask enter{}, front{};
    for (int k = r.lo.z; k < r.hi.z; ++k)
      for (int j = r.lo.y; j < r.hi.y; ++j)
        for (int i = r.lo.x; i < r.hi.x; ++i) {
          const std::size_t c = g.index(i, j, k);
          const bool seed = room(s, w, c) > p.excess_tolerance;
          w.room.dist.set(c, seed ? 0.0f : kInf);
          if (seed) set_cell_bit(front, r, i, j, k);
          else if (cover_of(w, c) < 1.0f) set_cell_bit(enter, r, i, j, k);
        }
    w.room.enter[n] = enter;
    w.room.front[n] = front;
  });
  const glm::ivec3 nbk = w.blocks.nblocks;
  const long bstride[3] = {1, long(nbk.x), long(nbk.x) * nbk.y};
  // the active face neighbour of block b along axis a, direction d (−1, +1), as a slot; −1 if none
  auto neighbour_slot = [&](std::size_t b, int a, int d) -> std::int32_t {
    const long coord = block_coords(nbk, b)[a];
    const long m = coord + d;
    if (m < 0 || m >= (a == 0 ? nbk.x : a == 1 ? nbk.y : nbk.z)) return -1;
    const std::size_t n = std::size_t(long(b) + d * bstride[a]);
    return w.blocks.active.flag[n] ? w.room.mask_slot[n] : -1;
  };
  constexpr std::uint64_t kCol0 = kMaskCol0, kCol7 = kMaskCol7;
  static const Mask kEmpty{};
  auto nonzero = [](const Mask& m) {
    std::uint64_t any = 0;
    for (std::uint64_t v : m) any |= v;
    return any != 0;
  };
  // the front's blocks, then those and their neighbours with cells left to enter
  std::vector<std::uint32_t>& fronts = w.room.fronts;
  std::vector<std::uint32_t>& cand = w.room.candidates;
  fronts.clear();
  std::vector<std::uint32_t>& stamp = w.room.stamp;
  stamp.assign(na, 0);
  for (std::size_t n = 0; n < na; ++n)
    if (nonzero(w.room.front[n])) fronts.push_back(std::uint32_t(n));
  for (std::uint32_t level = 1; !fronts.empty(); ++level) {
    cand.clear();
    auto consider = [&](std::int32_t n) {
      if (n < 0 || stamp[std::size_t(n)] == level || !nonzero(w.room.enter[std::size_t(n)])) return;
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
        const Mask& f = w.room.front[n];
        auto side = [&](int a, int d) -> const Mask& {
          const std::int32_t m = neighbour_slot(b, a, d);
          return m < 0 ? kEmpty : w.room.front[std::size_t(m)];
        };
        const Mask &xm = side(0, -1), &xp = side(0, 1), &ym = side(1, -1), &yp = side(1, 1), &zm = side(2, -1), &zp = side(2, 1);
        Mask& out = w.room.next[n];
        Mask& enter = w.room.enter[n];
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
            w.room.dist.set(g.index(r.lo.x + (l & 7), r.lo.y + (l >> 3), r.lo.z + z), float(level));
          }
        }
      }
    });
    // the new front: the candidates' next masks (every other block's front is empty)
    for (std::uint32_t n : fronts) w.room.front[n] = kEmpty;
    fronts.clear();
    for (std::uint32_t n : cand)
      if (nonzero(w.room.next[n])) {
        w.room.front[n] = w.room.next[n];
        fronts.push_back(n);
      }
  }
}

}  // namespace vclay
