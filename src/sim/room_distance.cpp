// Layer 2's way out for excess in full clay: the distance (cells) to the nearest cell with
// room, through cells with capacity, as the mean of the 6-connected and the 26-connected
// breadth-first distances. Reads: ρ, fields.phi (cover). Writes: room (dist and its search masks).
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <tbb/blocked_range.h>
#include <type_traits>

#include "sim/layer2.h"

namespace vclay {

// Distance (cells) from every cell of the active blocks to the nearest cell with room, through
// cells with capacity: the way out for excess in full clay. Each search runs breadth-first,
// level by level, on bit masks: per active block, `enter` holds the cells the search may still
// enter (no room, capacity left, not reached yet), and per block of the grid `front` the cells
// reached at the last level, one bit a cell (bit lx + 8·ly of word lz). A level is the front
// grown by one cell, within the block and across its faces (6-connected) or also across its
// edges and corners (26-connected: near_bits, the separable dilation the gathers use), and'ed
// with `enter`; only the blocks at or next to the front take part. Every cell gets its
// breadth-first level, a set computed block by block from the previous level alone, so the
// distances do not depend on the threads.
//
// The 6-connected distance alone is an L1 metric (a diagonal is √3 times as far as it is: the
// excess runs out along the axes and an injected ball grows into an octahedron); the
// 26-connected one alone is L∞ (a cube). Their mean is within 16 % of the Euclidean distance
// in every direction (1 along an axis, 1.06 on a face diagonal, 1.15 on a body diagonal). A
// diagonal step between two active blocks may cross the corner of a sleeping one (which holds
// no front and no cell to enter).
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
  room_s.next.resize(na);
  if (room_s.front.size() != g.block_count()) room_s.front.assign(g.block_count(), Mask{});  // all empty between searches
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
  constexpr std::uint64_t kCol0 = kMaskCol0, kCol7 = kMaskCol7;
  static const Mask kEmpty{};
  auto nonzero = [](const Mask& m) {
    std::uint64_t any = 0;
    for (std::uint64_t v : m) any |= v;
    return any != 0;
  };
  // the front of the face neighbour of block b along axis a, direction d (−1, +1); empty if none
  auto front_beside = [&](std::size_t b, int a, int d) -> const Mask& {
    const long m = long(block_coords(nbk, b)[a]) + d;
    if (m < 0 || m >= (a == 0 ? nbk.x : a == 1 ? nbk.y : nbk.z)) return kEmpty;
    return room_s.front[std::size_t(long(b) + d * bstride[a])];
  };
  std::vector<std::uint32_t>& fronts = room_s.fronts;  // active slots
  std::vector<std::uint32_t>& cand = room_s.candidates;
  std::vector<std::uint32_t>& stamp = room_s.stamp;

  // One breadth-first search from the seeds: grow(b, out) fills out with the front grown into
  // block b; reached(c, level) records a cell. `diagonal`: the front reaches the blocks across
  // edges and corners too.
  auto search = [&](bool diagonal, auto&& grow, auto&& reached) {
    std::copy(room_s.seed_enter.begin(), room_s.seed_enter.end(), room_s.enter.begin());
    fronts.clear();
    stamp.assign(na, 0);
    for (std::size_t n = 0; n < na; ++n)
      if (nonzero(room_s.seed_front[n])) {
        room_s.front[list[n]] = room_s.seed_front[n];
        fronts.push_back(std::uint32_t(n));
      }
    for (std::uint32_t level = 1; !fronts.empty(); ++level) {
      // the active blocks the front can reach with cells left to enter
      cand.clear();
      for (std::uint32_t n : fronts) {
        const glm::ivec3 bc = block_coords(nbk, list[n]);
        for (int dz = -1; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              if (!diagonal && std::abs(dx) + std::abs(dy) + std::abs(dz) > 1) continue;
              const glm::ivec3 m = bc + glm::ivec3(dx, dy, dz);
              if (m.x < 0 || m.y < 0 || m.z < 0 || m.x >= nbk.x || m.y >= nbk.y || m.z >= nbk.z) continue;
              const std::size_t mb = std::size_t(m.x + bstride[1] * m.y + bstride[2] * m.z);
              if (!w.blocks.active.flag[mb]) continue;
              const std::uint32_t slot = std::uint32_t(room_s.mask_slot[mb]);
              if (stamp[slot] == level || !nonzero(room_s.enter[slot])) continue;
              stamp[slot] = level;
              cand.push_back(slot);
            }
      }
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cand.size(), 4), [&](const tbb::blocked_range<std::size_t>& rg) {
        for (std::size_t t = rg.begin(); t != rg.end(); ++t) {
          const std::uint32_t n = cand[t];
          const std::size_t b = list[n];
          Mask& out = room_s.next[n];
          Mask& enter = room_s.enter[n];
          grow(b, out);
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
      // the new front: the candidates' next masks (every other block's front is empty, and
      // all are once the search ends)
      for (std::uint32_t n : fronts) room_s.front[list[n]] = kEmpty;
      fronts.clear();
      for (std::uint32_t n : cand)
        if (nonzero(room_s.next[n])) {
          room_s.front[list[n]] = room_s.next[n];
          fronts.push_back(n);
        }
    }
  };

  // the 6-connected search: dist = its level
  search(false,
         [&](std::size_t b, Mask& out) {
           const Mask& f = room_s.front[b];
           const Mask &xm = front_beside(b, 0, -1), &xp = front_beside(b, 0, 1), &ym = front_beside(b, 1, -1),
                      &yp = front_beside(b, 1, 1), &zm = front_beside(b, 2, -1), &zp = front_beside(b, 2, 1);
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
  search(true, [&](std::size_t b, Mask& out) { near_bits(w, room_s.front, b, out); },
         [&](std::size_t c, std::uint32_t level) { room_s.dist.set(c, 0.5f * room_s.dist[c] + 0.5f * float(level)); });
}

}  // namespace vclay
