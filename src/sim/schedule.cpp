// The block schedule: which blocks a pass visits (the awake set, grown around changes and
// tools), the next-state storage of the gathers (one pass or two slabs), the commit of a
// gathered block into the state, and the sleep and wake bookkeeping between passes and steps
// (docs/architecture.md, "The block schedule").
#include <algorithm>

#include "sim/workspace.h"

namespace vclay {

void Workspace::prepare(const State& s) {
  const std::size_t n = s.grid.cells();
  if (phi.size() == n && next_props.size() == s.props.size()) return;
  // every buffer starts as zeros (+inf for the LazyInfFloats), resident only once written
  phi.reset(n);
  tool_boxes.clear();
  static_phi.reset(n);
  static_key.clear();
  static_boxes.clear();
  placed_before.clear();
  owner_slot.reset(0);  // layer 1: allocated when first needed
  owner_boxes.clear();
  disp = DispField{};
  disp_z.reset(0);
  fed.reset(0);
  amount.reset(n);
  norm.reset(n);
  limit.reset(n);
  amount2.reset(n);
  room_dist.reset(n);
  mode.reset(n);
  draw_mode.reset(n);
  for (PlanSet* ps : {&pour_plan, &draw_plan}) {
    ps->dirty.assign(s.grid.block_count(), 0);
    ps->awake_before.assign(s.grid.block_count(), 0);
    ps->work.assign(s.grid.block_count(), 0);
    ps->fresh = true;
  }
  blur.reset(n);
  drop_mask.assign(s.grid.block_count(), {});
  blur_epoch = 0;
  slot.assign(s.grid.block_count(), 0);
  next_density.clear();
  next_kept.clear();
  next_props.assign(s.props.size(), {});
  block_sum.assign(s.grid.block_count(), 0.0);
  block_max.assign(s.grid.block_count(), 0.0);
  block_changed.assign(s.grid.block_count(), 0);
  gathered.assign(s.grid.block_count(), 0);
  active.flag.assign(s.grid.block_count(), 0);
  surrounded.assign(s.grid.block_count(), 0);
  around.assign(s.grid.block_count(), 0);
  giver_bits.assign(s.grid.block_count(), {});
  drawer_bits.assign(s.grid.block_count(), {});
  nblocks = s.grid.blocks();
  recent.assign(s.grid.block_count(), 0);
  changed_now.assign(s.grid.block_count(), 0);
  wake.assign(s.grid.block_count(), 0);
  spill.assign(s.grid.block_count(), 0);
  dist.clear();
  touched.clear();
  touched_flag.clear();
  dist_between.clear();
}

void Workspace::prepare_layer1(const State& s) {
  const std::size_t n = s.grid.cells();
  if (owner_slot.size() == n) return;
  owner_slot.reset(n);
  disp_z.reset(n);
  disp = DispField{amount.data(), amount2.data(), disp_z.data()};
  fed.reset(n);
}

void wake_all(const State& s, Workspace& w) {
  w.occupied.flag.assign(s.grid.block_count(), 0);
  for (std::size_t b = 0; b < w.occupied.flag.size(); ++b) w.occupied.flag[b] = block_holds_clay(s, b);
  w.occupied.rebuild_list();
  w.stale = true;
  wake_for_step(s, w);
}

void wake_for_step(const State& s, Workspace& w) {
  w.prepare(s);
  if (w.stale) {
    // the clay changed outside step(): wake every block that holds any
    w.recent = w.occupied.flag;
    w.stale = false;
  }
  // blocks changed outside step() (Engine::edited): they wake
  for (std::uint32_t b : w.woken) w.recent[b] = 1;
  w.woken.clear();
}

void update_active(State& s, Workspace& w) {
  auto& f = w.active.flag;
  for (std::size_t b = 0; b < f.size(); ++b) f[b] = w.recent[b] | w.changed_now[b] | w.wake[b];
  dilate_blocks(s.grid, f, w.block_scratch);
  for (const CellBox& b : w.tool_region) flag_blocks(s.grid, b, f);
  rebuild_active(s.grid, w);
}

void rebuild_active(const GridSpec& g, Workspace& w) {
  w.active.rebuild_list();
  // the next state's storage (gather_commit): a slot for every block when there are few;
  // otherwise the active blocks in slabs of one block layer along z (the list is ascending,
  // so z-major), alternate slabs taking the two halves of the storage, each half as large as
  // the largest slab
  w.slab_begin.clear();
  std::size_t widest = 0;
  w.one_pass = w.active.list.size() <= Workspace::kOnePassBlocks;
  if (w.one_pass) {
    for (std::size_t n = 0; n < w.active.list.size(); ++n) w.slot[w.active.list[n]] = std::int32_t(n);
    widest = (w.active.list.size() + 1) / 2;  // 2·widest slots: one per block
  } else {
    const std::size_t layer = std::size_t(w.nblocks.x) * std::size_t(w.nblocks.y);
    const auto& list = w.active.list;
    for (std::size_t n = 0; n < list.size(); ++n)
      if (n == 0 || list[n] / layer != list[n - 1] / layer) w.slab_begin.push_back(std::uint32_t(n));
    w.slab_begin.push_back(std::uint32_t(list.size()));
    for (std::size_t z = 0; z + 1 < w.slab_begin.size(); ++z) widest = std::max<std::size_t>(widest, w.slab_begin[z + 1] - w.slab_begin[z]);
    for (std::size_t z = 0; z + 1 < w.slab_begin.size(); ++z)
      for (std::size_t n = w.slab_begin[z]; n < w.slab_begin[z + 1]; ++n)
        w.slot[list[n]] = std::int32_t((z % 2) * widest + (n - w.slab_begin[z]));
  }
  const std::size_t need = 2 * widest * Workspace::kBlockCells;
  if (w.next_density.size() < need) {
    // grown by at least an eighth each time, not doubled
    const std::size_t cap = std::max(need, w.next_density.size() + w.next_density.size() / 8);
    auto grow = [&](std::vector<float>& v) {
      std::vector<float>().swap(v);  // the old content is scratch: free it first
      v.reserve(cap);
      v.resize(cap);
    };
    grow(w.next_density);
    for (auto& v : w.next_props) grow(v);
    std::vector<std::uint8_t>().swap(w.next_kept);
    w.next_kept.reserve(cap);
    w.next_kept.resize(cap);
  }
  const glm::ivec3 nb = w.nblocks;
  const auto& f = w.active.flag;
  std::fill(w.surrounded.begin(), w.surrounded.end(), 0);
  for (std::uint32_t b : w.active.list) {
    const glm::ivec3 at = g.block_coords(b);
    const int x = at.x, y = at.y, z = at.z;
    bool all = true;
    std::uint32_t around = 0;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          int X = x + dx, Y = y + dy, Z = z + dz;
          if (X < 0 || Y < 0 || Z < 0 || X >= nb.x || Y >= nb.y || Z >= nb.z) continue;  // the grid's edge: each_neighbour checks it
          const bool on = f[std::size_t(X) + std::size_t(nb.x) * (std::size_t(Y) + std::size_t(nb.y) * Z)] != 0;
          all &= on;
          if (on) around |= std::uint32_t(1) << ((dx + 1) + 3 * (dy + 1) + 9 * (dz + 1));
        }
    w.surrounded[b] = all;
    w.around[b] = around;
  }
}

void wake_spilled(const GridSpec& g, Workspace& w) {
  bool any = false;
  for (std::uint8_t v : w.spill) any |= v != 0;
  if (!any) return;
  dilate_blocks(g, w.spill, w.block_scratch);
  for (std::size_t b = 0; b < w.spill.size(); ++b) w.wake[b] |= w.spill[b];
  std::fill(w.spill.begin(), w.spill.end(), 0);
}

void commit_block(State& s, Workspace& w, std::size_t b) {
  const GridSpec& g = s.grid;
  const int P = s.components();
  const BlockRange r = block_range(g, b);
  bool changed = false, occupied = false;
  if (!w.gathered[b]) {  // the gather left the block as it is
    for (int k = r.lo.z; k < r.hi.z && !occupied; ++k)
      for (int j = r.lo.y; j < r.hi.y && !occupied; ++j)
        for (int i = r.lo.x; i < r.hi.x; ++i) occupied |= s.density[g.index(i, j, k)] > 0.0f;
    w.occupied.flag[b] = occupied;
    w.block_changed[b] = 0;
    return;
  }
  for (int k = r.lo.z; k < r.hi.z; ++k)
    for (int j = r.lo.y; j < r.hi.y; ++j) {
      const std::size_t c0 = g.index(r.lo.x, j, k), x0 = w.next_index(b, r.lo.x, j, k);
      for (std::size_t c = c0; c < c0 + std::size_t(r.hi.x - r.lo.x); ++c) {
        const std::size_t x = x0 + (c - c0);
        if (w.next_kept[x]) {
          occupied |= s.density[c] > 0.0f;
          continue;
        }
        float rho = w.next_density[x];
        if (rho != s.density[c]) { s.density[c] = rho; changed = true; }
        for (int q = 0; q < P; ++q) {
          float v = w.next_props[q][x];
          if (v != s.props[q][c]) { s.props[q][c] = v; changed = true; }
        }
        occupied |= rho > 0.0f;
      }
    }
  w.occupied.flag[b] = occupied;
  w.block_changed[b] = changed;
  if (changed) w.pour_plan.dirty[b] = w.draw_plan.dirty[b] = 1;
  w.changed_now[b] |= changed;
}

bool finish_commit(State& s, Workspace& w) {
  (void)s;
  w.occupied.rebuild_list();
  bool any = false;
  for (std::uint32_t b : w.active.list) any |= w.block_changed[b] != 0;
  return any;
}

void plan_visit(const GridSpec& g, Workspace& w, Workspace::PlanSet& ps) {
  const auto& awake = w.active.flag;
  w.visit.clear();
  if (ps.fresh) {
    w.visit.assign(w.active.list.begin(), w.active.list.end());
  } else {
    std::vector<std::uint8_t>& f = w.block_scratch2;
    f.resize(awake.size());
    for (std::size_t b = 0; b < f.size(); ++b) f[b] = ps.dirty[b] | ps.work[b] | (awake[b] & !ps.awake_before[b]);
    dilate_blocks(g, f, w.block_scratch);
    for (std::uint32_t b : w.active.list)
      if (f[b]) w.visit.push_back(b);
  }
  std::fill(ps.dirty.begin(), ps.dirty.end(), 0);
  ps.awake_before = awake;
  ps.fresh = false;
}

double sum_active(const Workspace& w) {
  double t = 0.0;
  for (std::uint32_t b : w.active.list) t += w.block_sum[b];
  return t;
}
double max_active(const Workspace& w) {
  double t = 0.0;
  for (std::uint32_t b : w.active.list) t = std::max(t, w.block_max[b]);
  return t;
}


}  // namespace vclay
