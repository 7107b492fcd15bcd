// Layer 1, pseudo-distance (paper eq. 3 with fluidity, eq. 5; MODEL.md §3 layer 1).
//
// For every grabbing tool i, a shortest-path propagation over the 26-neighbourhood from the
// tool's cells (cov ≥ ½ at the sub-step's start pose, d = 0). Stepping from a into a
// non-empty neighbour b costs ℓ_ab / ((1 − f_b)·min(ρ_b, 1)); empty and fully liquid cells are
// never entered. The propagation does not pass through other tools' cells but reaches them
// at cost ℓ_ab, which gives d_ij, floored at one cell. Each cell keeps the offset from the
// seed (tool cell) its path left from, and its distance is then scaled by the offset's
// length over the 26-neighbour path length along it, so that in uniform clay it is the
// Euclidean distance from the seed (docs/model.md, "Layer 1's isotropic distance").
//
// Reads: ρ, f, grabbing tools' start poses. Writes: layer1 (owner_slot/owner_list/owner_boxes,
// dist, ray, touched, buckets, far, dist_between), and wakes the blocks of the clay it reaches.
// Each tool's propagation is serial (Dijkstra with a bucket queue); tools run in parallel.
#include <algorithm>
#include <cmath>
#include <queue>
#include <tbb/parallel_for.h>

#include "sim/stages.h"

namespace vclay {

namespace {

// Mark the cells each grabbing tool owns (cov ≥ ½ at its start pose).
void mark_owners(const SubStep& sub, State& s, Workspace& w) {
  const GridSpec& g = s.grid;
  for (const CellBox& b : w.layer1.owner_boxes)
    for (int k = b.lo.z; k < b.hi.z; ++k)
      for (int j = b.lo.y; j < b.hi.y; ++j)
        for (int i = b.lo.x; i < b.hi.x; ++i) w.layer1.owner_slot[g.index(i, j, k)] = 0;
  w.layer1.owner_boxes.clear();
  std::size_t lists = 0;  // owner_list entries in use (their memory is kept for the next sub-step)
  for (std::size_t t = 0; t < sub.grabbers.size(); ++t) {
    const ToolFrame& f = sub.grabbers[t];
    CellBox box = cells_near_tool(g, *f.tool, f.start, 1.0);
    w.layer1.owner_boxes.push_back(box);
    for (int k = box.lo.z; k < box.hi.z; ++k)
      for (int j = box.lo.y; j < box.hi.y; ++j)
        for (int i = box.lo.x; i < box.hi.x; ++i) {
          if (coverage(*f.tool, f.start, g.centre(i, j, k), g.cell) < 0.5) continue;
          std::int32_t& slot = w.layer1.owner_slot[g.index(i, j, k)];
          if (slot == 0) {
            if (lists == w.layer1.owner_list.size()) w.layer1.owner_list.emplace_back();
            w.layer1.owner_list[lists++].clear();
            slot = std::int32_t(lists);
          }
          w.layer1.owner_list[std::size_t(slot - 1)].push_back(int(t));
        }
  }
}

bool owns(const Workspace& w, std::size_t c, int tool) {
  std::int32_t slot = w.layer1.owner_slot[c];
  if (slot == 0) return false;
  const auto& l = w.layer1.owner_list[std::size_t(slot - 1)];
  return std::find(l.begin(), l.end(), tool) != l.end();
}

using Entry = Layer1Scratch::FarEntry;

// A cell's offset from the seed (tool cell) its cheapest path left from, in cells, packed in
// 32 bits: per axis a the offset plus 256 (bits 9a..9a+8; the offset saturates at ±255), and
// whether its sign is either (bit 27 + a; the field then holds 256 + its magnitude): where
// paths of the same cost come from seeds that mirror each other across the cell's plane (a
// piece and tools symmetric about that plane), both are kept, so that mirrored input gives
// mirrored offsets bit for bit.
struct PathOffset {
  std::uint32_t bits = 256u | (256u << 9) | (256u << 18);  // the seed itself
  int value(int a) const { return int((bits >> (9 * a)) & 511u) - 256; }
  int mag(int a) const { return std::abs(value(a)); }
  bool either(int a) const { return (bits >> (27 + a)) & 1u; }
  std::uint32_t mags() const {  // the magnitudes alone, for comparing two offsets
    return std::uint32_t(mag(0)) | (std::uint32_t(mag(1)) << 9) | (std::uint32_t(mag(2)) << 18);
  }
  std::int64_t squared() const {
    const std::int64_t x = value(0), y = value(1), z = value(2);
    return x * x + y * y + z * z;
  }
  // no either-signed axis and every offset within ±254: a step is then one integer addition
  // of the step's packed offsets (no field leaves 1..511, so none carries into the next)
  bool plain() const {
    if (bits >> 27) return false;
    for (int a = 0; a < 3; ++a)
      if (std::abs(value(a)) > 254) return false;
    return true;
  }
  static std::uint32_t packed_step(int ex, int ey, int ez) {
    return std::uint32_t(std::int32_t(ex) + std::int32_t(ey) * 512 + std::int32_t(ez) * 512 * 512);
  }
  static std::uint32_t lane(int v) { return std::uint32_t(std::clamp(v, -255, 255) + 256); }
  // the offset one step e further on (an either-signed axis takes the sign that brings the
  // seed nearer: the step goes away from one of the two seeds and toward the other)
  PathOffset step(int ex, int ey, int ez) const {
    const int e[3] = {ex, ey, ez};
    PathOffset o;
    o.bits = 0;
    for (int a = 0; a < 3; ++a) {
      int v = value(a) + e[a];
      if (either(a)) {
        if (e[a] != 0) v = -e[a] * (value(a) - 1);  // from the seed the step goes toward: −sign(e)·(m − 1)
        else o.bits |= 1u << (27 + a);
      }
      o.bits |= lane(v) << (9 * a);
    }
    return o;
  }
};

// Of two paths of the same cost, the one from the nearer seed, then the one whose offset's
// magnitudes come first (x, then y, then z): a rule mirror images do not change
bool nearer(PathOffset a, PathOffset b) {
  const std::int64_t ea = a.squared(), eb = b.squared();
  if (ea != eb) return ea < eb;
  for (int k = 0; k < 3; ++k)
    if (a.mag(k) != b.mag(k)) return a.mag(k) < b.mag(k);
  return false;
}

// Two paths of the same cost from seeds at the same offset magnitudes: an axis where their
// signs differ becomes either-signed (its field the magnitude)
PathOffset merged(PathOffset a, PathOffset b) {
  PathOffset o = a;
  for (int k = 0; k < 3; ++k) {
    if (a.value(k) == 0 || (!a.either(k) && !b.either(k) && a.value(k) == b.value(k))) continue;
    o.bits = (o.bits & ~(511u << (9 * k))) | (PathOffset::lane(a.mag(k)) << (9 * k)) | (1u << (27 + k));
  }
  return o;
}

// b's offset after a path of the same cost along o: o's when its seed is nearer, both signs
// kept where they mirror each other, else b's own
PathOffset tie(PathOffset mine, PathOffset o) {
  if (nearer(o, mine)) return o;
  return o.mags() == mine.mags() ? merged(mine, o) : mine;
}

// |v| over the length of the cheapest 26-neighbour path along v, (a − b) + √2·(b − c) + √3·c
// with a ≥ b ≥ c the magnitudes of v's components: 1 along the axes and their diagonals,
// down to 0.92 (direction (2, 1, 0)) and 0.87 (near (3, 2, 1)); 1 for v = 0.
double straight_over_path(PathOffset o) {
  const int x = o.mag(0), y = o.mag(1), z = o.mag(2);
  const int a = std::max({x, y, z}), c = std::min({x, y, z}), b = x + y + z - a - c;
  if (a == 0) return 1.0;
  return std::sqrt(double(a) * a + double(b) * b + double(c) * c) /
         (double(a - b) + std::sqrt(2.0) * double(b - c) + std::sqrt(3.0) * double(c));
}

void propagate(const Params& p, const SubStep& sub, const State& s, Workspace& w, int tool) {
  const GridSpec& g = s.grid;
  LazyInfFloats& dist = w.layer1.dist[tool];
  LazyArray<std::uint32_t>& ray = w.layer1.ray[std::size_t(tool)];
  // reset the blocks the last propagation set, and mark those this one sets
  std::vector<std::uint8_t>& seen = w.layer1.touched_flag[tool];
  std::vector<std::uint32_t>& touched = w.layer1.touched[tool];
  seen.resize(g.block_count(), 0);
  for (std::uint32_t b : touched) {
    const BlockRange r = block_range(g, b);
    for (int k = r.lo.z; k < r.hi.z; ++k)
      for (int j = r.lo.y; j < r.hi.y; ++j)
        for (int i = r.lo.x; i < r.hi.x; ++i) dist.set(g.index(i, j, k), kInf);
    seen[b] = 0;
  }
  touched.clear();
  const std::size_t nx = std::size_t(g.size.x), ny = std::size_t(g.size.y), nbx = std::size_t(g.blocks().x),
                    nby = std::size_t(g.blocks().y);
  auto touch = [&](std::size_t c) {  // the first time cell c gets a distance
    const std::size_t i = c % nx, j = (c / nx) % ny, k = c / (nx * ny);
    const std::size_t b = i / kBlock + nbx * (j / kBlock + nby * (k / kBlock));
    if (!seen[b]) { seen[b] = 1; touched.push_back(std::uint32_t(b)); }
  };
  std::vector<float>& between = w.layer1.dist_between[tool];
  between.assign(sub.grabbers.size(), kInf);

  // Dial's bucket queue: bucket b holds the cells whose tentative distance d has
  // floor(d) = b. Every step costs at least one cell (ℓ ≥ 1, (1 − f)·min(ρ, 1) ≤ 1), so when
  // bucket b is reached its cells' distances are final and their order does not matter:
  // the distances equal Dijkstra's bit for bit (each is the same minimum of the same sums).
  // Buckets more than kWindow ahead wait in a heap (very wet or thin clay makes steps long).
  constexpr std::size_t kWindow = 1024;
  ChunkBuckets& ring = w.layer1.buckets[std::size_t(tool)];
  ring.reset(kWindow);
  // the far heap (a min-heap by distance, then cell), its memory kept between propagations
  std::vector<Entry>& far = w.layer1.far[std::size_t(tool)];
  far.clear();
  if (far.capacity() < 4096) far.reserve(4096);  // a few far cells need no allocation mid-stroke
  const auto later = std::greater<Entry>();
  auto far_push = [&](Entry e) { far.push_back(e); std::push_heap(far.begin(), far.end(), later); };
  auto far_pop = [&] { std::pop_heap(far.begin(), far.end(), later); far.pop_back(); };
  auto ring_push = [&](std::size_t b, std::uint32_t c) { ring.push(b % kWindow, c); };
  std::size_t cur = 0, queued = 0;
  // (distances beyond 1e15 cells share one bucket: only absurdly wet or thin clay gets there)
  auto bucket_of = [](float d) { return d < 1e15f ? std::size_t(d) : std::size_t(1e15); };
  auto push = [&](float d, std::uint32_t c) {
    std::size_t b = bucket_of(d);
    if (b - cur < kWindow) { ring_push(b, c); ++queued; }
    else far_push({d, c});
  };

  const CellBox& box = w.layer1.owner_boxes[tool];
  for (int k = box.lo.z; k < box.hi.z; ++k)
    for (int j = box.lo.y; j < box.hi.y; ++j)
      for (int i = box.lo.x; i < box.hi.x; ++i) {
        std::size_t c = g.index(i, j, k);
        if (!owns(w, c, tool)) continue;
        dist.set(c, 0.0f);
        ray[c] = PathOffset{}.bits;
        touch(c);
        push(0.0f, std::uint32_t(c));
      }

  const Neighbour* nb = neighbours26();
  const long sy = g.size.x, sz = long(g.size.x) * g.size.y;
  long off[26];
  for (int q = 0; q < 26; ++q) off[q] = nb[q].di + nb[q].dj * sy + nb[q].dk * sz;
  float lenf[26];
  for (int q = 0; q < 26; ++q) lenf[q] = float(nb[q].length);
  std::uint32_t packed[26];
  for (int q = 0; q < 26; ++q) packed[q] = PathOffset::packed_step(nb[q].di, nb[q].dj, nb[q].dk);
  const float* rho_of = s.density.data();
  const float* fluid_of = s.props[kFluidity].data();
  // b reached at distance nd along offset o, where it holds db: o replaces b's offset when
  // nd is less, and at the same distance when o's seed is nearer (or as near: both are kept).
  // Every tie is broken by the values, never by the order cells are drained in, and a
  // drained cell's offset is final (a tie comes from a cell at least one cell nearer).
  auto take = [&](std::size_t b, float nd, float db, PathOffset o) {
    ray[b] = nd < db ? o.bits : tie(PathOffset{ray[b]}, o).bits;
  };
  // u's offset one step q further on
  auto stepped = [&](PathOffset ou, bool plain, int q) {
    return plain ? PathOffset{ou.bits + packed[q]} : ou.step(nb[q].di, nb[q].dj, nb[q].dk);
  };
  // the distance a step q from u (at du) gives b, not a tool's cell; +inf where b is not entered
  auto through = [&](float du, float dl, std::size_t b, int q) __attribute__((always_inline)) {
    const float rho = rho_of[b];
    if (rho < p.rho_empty) return kInf;
    const float dry = 1.0f - fluid_of[b];
    if (dry <= 0.0f) return kInf;  // fully liquid: transmits nothing
    // full dry clay costs ℓ exactly: float(ℓ / (1·1)) is lenf[q]
    return (dry == 1.0f && rho >= 1.0f) ? dl : du + float(nb[q].length / (double(dry) * std::min(double(rho), 1.0)));
  };
  auto relax = [&](float du, PathOffset ou, bool plain, std::size_t b, int q) __attribute__((always_inline)) {
    // a step costs at least its length ((1 − f)·min(ρ, 1) ≤ 1, and rounding is monotone), so
    // a cell that du + ℓ cannot improve or tie is left before anything else of it is read.
    // (Own cells are seeds at 0, so they are never improved.)
    const float db = dist[b];
    const float dl = du + lenf[q];
    if (dl > db) return;
    if (dl == db) {
      // a tie at best, and only through a step that costs ℓ (into a tool's cell, or clay
      // whose cost rounds to ℓ): the offsets, compared first, settle most ties without
      // reading more
      const PathOffset o = stepped(ou, plain, q), mine{ray[b]};
      if (o.bits == mine.bits) return;  // the same seed by another path: the commonest tie
      const std::uint32_t next = tie(mine, o).bits;
      if (next == mine.bits) return;
      if (w.layer1.owner_slot[b] == 0 && through(du, dl, b, q) != db) return;
      ray[b] = next;  // b is queued already (or another tool's cell), and reads it when drained
      return;
    }
    if (w.layer1.owner_slot[b] != 0) {
      // another tool's cell: reached at cost ℓ, never passed (d_ij is read off these cells
      // after the propagation)
      if (db == kInf) touch(b);
      ray[b] = stepped(ou, plain, q).bits;
      dist.set(b, dl);
      return;
    }
    const float nd = through(du, dl, b, q);
    if (nd == kInf) return;
    if (nd == db) {  // b is queued already, and reads its offset when drained
      take(b, nd, db, stepped(ou, plain, q));
      return;
    }
    if (nd < db) {
      if (db == kInf) touch(b);
      take(b, nd, db, stepped(ou, plain, q));
      dist.set(b, nd);
      // already queued in the same bucket of the ring: that entry reads the new distance
      // when its bucket comes (a bucket's distances are final by then), so a second entry
      // would only repeat its relaxations
      const std::size_t bn = bucket_of(nd);
      if (db != kInf && bucket_of(db) == bn && bn - cur < kWindow) return;
      push(nd, std::uint32_t(b));
    }
  };
  while (queued > 0 || !far.empty()) {
    if (queued == 0) cur = bucket_of(far.front().d);  // jump over empty buckets
    while (!far.empty() && bucket_of(far.front().d) - cur < kWindow) {
      const Entry e = far.front();
      far_pop();
      if (e.d == dist[e.cell]) { ring_push(bucket_of(e.d), e.cell); ++queued; }
    }
    // cells pushed now land in later buckets, never in this one
    queued -= ring.size(cur % kWindow);
    ring.drain(cur % kWindow, [&](std::uint32_t u) {
      const float du = dist[u];
      if (bucket_of(du) != cur) return;  // improved since: a later copy in an earlier bucket ran
      const PathOffset ou{ray[u]};
      const bool plain = ou.plain();
      int i = int(u % g.size.x), j = int((u / g.size.x) % g.size.y), k = int(u / (std::size_t(g.size.x) * g.size.y));
      if (i > 0 && j > 0 && k > 0 && i < g.size.x - 1 && j < g.size.y - 1 && k < g.size.z - 1) {
        for (int q = 0; q < 26; ++q) relax(du, ou, plain, std::size_t(long(u) + off[q]), q);
      } else {
        for (int q = 0; q < 26; ++q) {
          int ni = i + nb[q].di, nj = j + nb[q].dj, nk = k + nb[q].dk;
          if (g.inside(ni, nj, nk)) relax(du, ou, plain, g.index(ni, nj, nk), q);
        }
      }
    });
    // the drained bucket's chunks went back to the pool, for the buckets ahead: the queue
    // holds only the buckets ahead (a few shells of the front), not every cell it ever queued
    ++cur;
  }
  // Isotropy (docs/model.md, "Layer 1's isotropic distance"): a path over the 26 neighbours
  // is up to 15 % longer than the straight line from its seed, by its direction on the grid,
  // so a pull along a diagonal would reach a different share of the clay than the same pull
  // along an axis. Each distance is scaled by that ratio for its offset from its seed: in clay
  // of uniform cost with the seed in sight this is the Euclidean distance from the seed, and
  // elsewhere the path keeps its extra cost.
  {
    for (std::uint32_t b : touched) {
      const BlockRange r = block_range(g, b);
      for (int k = r.lo.z; k < r.hi.z; ++k)
        for (int j = r.lo.y; j < r.hi.y; ++j)
          for (int i = r.lo.x; i < r.hi.x; ++i) {
            const std::size_t c = g.index(i, j, k);
            const float d = dist[c];
            if (d == kInf || d == 0.0f) continue;
            dist.set(c, float(double(d) * straight_over_path(PathOffset{ray[c]})));
          }
    }
  }
  // d_ij: the smallest distance this propagation gave a cell of tool j that is not also its
  // own (the same minimum of the same sums as taking it at each step into such a cell)
  for (std::size_t j = 0; j < sub.grabbers.size(); ++j) {
    if (int(j) == tool) continue;
    const CellBox& bj = w.layer1.owner_boxes[j];
    for (int k = bj.lo.z; k < bj.hi.z; ++k)
      for (int jj = bj.lo.y; jj < bj.hi.y; ++jj)
        for (int i = bj.lo.x; i < bj.hi.x; ++i) {
          const std::size_t c = g.index(i, jj, k);
          if (w.layer1.owner_slot[c] == 0) continue;
          const float d = dist[c];
          if (d < between[j] && owns(w, c, int(j)) && !owns(w, c, tool)) between[j] = d;
        }
  }
  for (std::size_t j = 0; j < between.size(); ++j)
    if (int(j) != tool && between[j] < 1.0f) between[j] = 1.0f;
  between[tool] = kInf;
}

}  // namespace

void pseudo_distances(const Params& p, const SubStep& sub, State& s, Workspace& w) {
  w.prepare_layer1(s);
  mark_owners(sub, s, w);
  const std::size_t n = sub.grabbers.size();
  while (w.layer1.dist.size() < n) {
    w.layer1.dist.emplace_back();
    w.layer1.dist.back().reset(s.grid.cells());
    w.layer1.ray.emplace_back();
    w.layer1.ray.back().reset(s.grid.cells());
  }
  if (w.layer1.touched.size() < n) {
    w.layer1.touched.resize(n);
    w.layer1.touched_flag.resize(n);
  }
  if (w.layer1.buckets.size() < n) {
    w.layer1.buckets.resize(n);
    w.layer1.far.resize(n);
  }
  w.layer1.dist_between.resize(n);
  tbb::parallel_for(std::size_t(0), n, [&](std::size_t t) { propagate(p, sub, s, w, int(t)); });
  // the clay the tools reach moves: wake its blocks. A block the propagation touched that
  // holds no clay (a static base's floor, seeded whole) has nothing to move; it wakes only if
  // a neighbour does (transport's inflow reaches it through the awake blocks' dilation).
  for (std::size_t t = 0; t < n; ++t)
    for (std::uint32_t b : w.layer1.touched[t])
      if (w.blocks.occupied.flag[b]) w.blocks.wake[b] = 1;
}

}  // namespace vclay
