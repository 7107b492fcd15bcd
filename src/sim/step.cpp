// One step of the layered clay model (Dewaele & Cani 2004; MODEL.md §3).
//
//   sub-steps   split the step so no tool point or displaced clay moves more than max_motion
//   per sub-step:
//     materials   add, remove, paint
//     layer 1     pseudo-distances (eq. 3, 5), weights (eq. 6), rigid displacement (eq. 7),
//                 (1 − f) scaling, mass-conserving transport
//     layer 3     surface tension (before layer 2, so layer 2 absorbs what it piles up)
//     layer 2     pour excess away from tools and out of full cells; pour void outward
#include "vclay/step.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <glm/geometric.hpp>

#include "sim/stages.h"

namespace vclay {

// ---- workspace plumbing ----

WorkspaceHandle::WorkspaceHandle() = default;
WorkspaceHandle::~WorkspaceHandle() { delete p; }
// A copy starts with empty scratch, so every block holding clay wakes: the stages' fields in
// sleeping blocks (what the last steps computed there) are not in it.
WorkspaceHandle::WorkspaceHandle(const WorkspaceHandle&) {}
WorkspaceHandle& WorkspaceHandle::operator=(const WorkspaceHandle& o) {
  if (this != &o) { delete p; p = nullptr; stale = true; woken.clear(); }
  return *this;
}
WorkspaceHandle::WorkspaceHandle(WorkspaceHandle&& o) noexcept : stale(o.stale), woken(std::move(o.woken)), p(o.p) { o.p = nullptr; }
WorkspaceHandle& WorkspaceHandle::operator=(WorkspaceHandle&& o) noexcept {
  if (this != &o) { delete p; p = o.p; stale = o.stale; woken = std::move(o.woken); o.p = nullptr; }
  return *this;
}
Workspace& WorkspaceHandle::ensure() {
  if (!p) p = new Workspace();
  return *p;
}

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

Workspace& workspace(State& s) {
  Workspace& w = s.work.ensure();
  w.prepare(s);
  w.reference = s.reference;
  if (s.work.stale) {
    // the clay changed outside step(): wake every block that holds any
    w.recent = s.occupied.flag;
    s.work.stale = false;
  }
  // blocks changed outside step() (refresh_occupied with blocks): they wake
  for (std::uint32_t b : s.work.woken) w.recent[b] = 1;
  s.work.woken.clear();
  return w;
}

void update_active(State& s, Workspace& w) {
  auto& f = w.active.flag;
  if (w.reference) {  // the whole grid, always
    std::fill(f.begin(), f.end(), 1);
    rebuild_active(s.grid, w);
    return;
  }
  for (std::size_t b = 0; b < f.size(); ++b) f[b] = w.recent[b] | w.changed_now[b] | w.wake[b];
  dilate_blocks(s.grid, f);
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
  (void)g;
  if (w.reference) return;  // every neighbour goes through the checked path
  for (std::uint32_t b : w.active.list) {
    int x = int(b % std::size_t(nb.x)), y = int((b / std::size_t(nb.x)) % std::size_t(nb.y)), z = int(b / (std::size_t(nb.x) * nb.y));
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
  dilate_blocks(g, w.spill);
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
    s.occupied.flag[b] = occupied;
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
  s.occupied.flag[b] = occupied;
  w.block_changed[b] = changed;
  if (changed) w.pour_plan.dirty[b] = w.draw_plan.dirty[b] = 1;
  w.changed_now[b] |= changed;
}

bool finish_commit(State& s, Workspace& w) {
  s.occupied.rebuild_list();
  bool any = false;
  for (std::uint32_t b : w.active.list) any |= w.block_changed[b] != 0;
  return any;
}

void plan_visit(const GridSpec& g, Workspace& w, Workspace::PlanSet& ps) {
  const auto& awake = w.active.flag;
  w.visit.clear();
  if (ps.fresh || w.reference) {
    w.visit = w.active.list;
  } else {
    std::vector<std::uint8_t> f(awake.size());
    for (std::size_t b = 0; b < f.size(); ++b) f[b] = ps.dirty[b] | ps.work[b] | (awake[b] & !ps.awake_before[b]);
    dilate_blocks(g, f);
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

bool Workspace::Placement::operator==(const Placement& o) const {
  return shape.kind == o.shape.kind && shape.radius == o.shape.radius && shape.half_length == o.shape.half_length &&
         shape.half == o.shape.half && grab == o.grab && pose.pos == o.pose.pos && pose.rot == o.pose.rot;
}

// ---- sub-steps ----

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// Largest motion (cells) of the motion's screw over a world box: |ω × x + v₀|, a convex function
// of x, is largest at a corner. It bounds the chord |M(x) − x| too (the rotation's arc is
// longer than its chord), so it bounds both the tool's points and the clay transport moves.
double max_motion_over(const RigidMotion& m, glm::dvec3 lo, glm::dvec3 hi, double h) {
  double best = 0.0;
  for (int c = 0; c < 8; ++c) {
    glm::dvec3 x{(c & 1) ? hi.x : lo.x, (c & 2) ? hi.y : lo.y, (c & 4) ? hi.z : lo.z};
    best = std::max(best, glm::length(m.velocity(x)) / h);
  }
  return best;
}

// World bounding box of the occupied blocks.
bool clay_bounds(const State& s, glm::dvec3& lo, glm::dvec3& hi) {
  if (s.occupied.list.empty()) return false;
  glm::ivec3 a(std::numeric_limits<int>::max()), b(0);
  for (std::uint32_t blk : s.occupied.list) {
    BlockRange r = block_range(s.grid, blk);
    a = glm::min(a, r.lo);
    b = glm::max(b, r.hi);
  }
  lo = glm::dvec3(a) * s.grid.cell;
  hi = glm::dvec3(b) * s.grid.cell;
  return true;
}

// How many sub-steps step n needs (MODEL.md §3.0).
int substep_count(const Params& p, const std::vector<Tool>& tools, const State& s, int n) {
  glm::dvec3 clo, chi;
  bool clay = clay_bounds(s, clo, chi);
  double worst = 0.0;
  for (const Tool& t : tools) {
    if (!t.active_at(n)) continue;
    Pose a = pose_at(t, n), b = pose_at(t, n + 1);
    RigidMotion m = motion_between(a, b);
    if (m.identity()) continue;
    glm::dvec3 he = shape_half_extent(t.shape);
    double r = glm::length(he);  // the rotated shape lies within a ball of this radius
    worst = std::max(worst, max_motion_over(m, a.pos - r, a.pos + r, s.grid.cell));
    if (clay && t.is_deform() && t.grab) worst = std::max(worst, max_motion_over(m, clo, chi, s.grid.cell));
  }
  int count = int(std::ceil(worst / p.max_motion - 1e-9));
  return std::clamp(count, 1, p.max_substeps);
}

// The blocks around the sub-step's tools, at their start and end poses: tool fields
// (coverage, capacity) change there, or material is added, carved or painted, so those blocks
// are awake whatever else sleeps. A deform tool placed exactly as in the previous sub-step
// (a base, a pin, a tool at rest) changes no field: its blocks sleep like any clay at rest
// and wake only when the clay around them changes (docs/model.md, "Static tools sleep").
void set_tool_region(const State& s, const SubStep& ss, Workspace& w) {
  w.tool_region.clear();
  std::vector<Workspace::Placement> placed;
  for (const ToolFrame& f : ss.deform) {
    Workspace::Placement at{f.tool->shape, f.tool->grab, f.end};
    const bool kept = !f.moving && !w.reference &&
                      std::find(w.placed_before.begin(), w.placed_before.end(), at) != w.placed_before.end();
    placed.push_back(at);
    if (kept) continue;
    w.tool_region.push_back(cells_near_tool(s.grid, *f.tool, f.start, 2.0));
    w.tool_region.push_back(cells_near_tool(s.grid, *f.tool, f.end, 2.0));
  }
  for (const ToolFrame& f : ss.material) {
    w.tool_region.push_back(cells_near_tool(s.grid, *f.tool, f.start, 2.0));
    w.tool_region.push_back(cells_near_tool(s.grid, *f.tool, f.end, 2.0));
  }
  w.placed_before = std::move(placed);
}

std::vector<int> active_deform_tools(const std::vector<Tool>& tools, int n) {
  std::vector<int> out;
  for (std::size_t i = 0; i < tools.size(); ++i)
    if (tools[i].active_at(n) && tools[i].is_deform()) out.push_back(int(i));
  return out;
}

bool step_is_idle(const std::vector<Tool>& tools, int n) {
  for (const Tool& t : tools) {
    if (!t.active_at(n)) continue;
    if (!t.is_deform()) return false;
    if (!motion_between(pose_at(t, n), pose_at(t, n + 1)).identity()) return false;
  }
  return true;
}

}  // namespace

SubStep make_substep(const std::vector<Tool>& tools, int n, int sub, int count) {
  SubStep ss;
  ss.fraction = 1.0 / count;
  double t0 = n + double(sub) / count, t1 = n + double(sub + 1) / count;
  for (std::size_t i = 0; i < tools.size(); ++i) {
    const Tool& t = tools[i];
    if (!t.active_at(n)) continue;
    ToolFrame f;
    f.index = int(i);
    f.tool = &t;
    f.start = pose_at(t, t0);
    f.end = pose_at(t, t1);
    f.motion = motion_between(f.start, f.end);
    f.moving = !f.motion.identity();
    if (t.is_deform()) {
      ss.deform.push_back(f);
      if (t.grab) {
        ss.grabbers.push_back(f);
        ss.any_grabber_moving |= f.moving;
      }
    } else {
      ss.material.push_back(f);
    }
  }
  return ss;
}

void step(const Params& p, const std::vector<Tool>& tools, State& s) {
  const auto t_step = Clock::now();
  const int n = s.step;
  StepReport rep;

  // rest: the previous step changed nothing and this one has the same static deform tools
  std::vector<int> deform_now = active_deform_tools(tools, n);
  if (s.settled && !s.reference && step_is_idle(tools, n) && deform_now == s.settled_tools) {
    rep.at_rest = true;
    rep.excess_left = s.last.excess_left;
    s.changed.clear();
    rep.ms.total = ms_since(t_step);
    s.last = rep;
    ++s.step;
    return;
  }

  Workspace& w = workspace(s);
  bool changed = false;
  rep.substeps = substep_count(p, tools, s, n);
  for (int sub = 0; sub < rep.substeps; ++sub) {
    const SubStep ss = make_substep(tools, n, sub, rep.substeps);
    set_tool_region(s, ss, w);

    // materials: add, remove, paint
    auto t0 = Clock::now();
    changed |= apply_material_tools(p, ss, s, w);
    rep.ms.materials += ms_since(t0);

    // layer 1: large-scale plastic deformation, only when a grabbing tool moves
    bool moved = false;
    if (ss.any_grabber_moving) {
      t0 = Clock::now();
      pseudo_distances(p, ss, s, w);
      displacement_field(p, ss, s, w);
      rep.ms.pseudo_distance += ms_since(t0);
      t0 = Clock::now();
      moved = transport(p, s, w);
      changed |= moved;
      rep.ms.transport += ms_since(t0);
    }

    // the deform tools' cells at the end pose: layer 2's capacity
    t0 = Clock::now();
    update_tool_fields(p, ss, s, w);
    rep.ms.conserve += ms_since(t0);

    // layer 3: surface tension; the front that transport is advancing is not fog
    t0 = Clock::now();
    changed |= surface_tension(p, s, w, moved);
    rep.ms.tension += ms_since(t0);

    // layer 2: volume conservation
    t0 = Clock::now();
    ConserveResult cr = conserve_volume(p, s, w);
    changed |= cr.changed;
    rep.conserve_iterations += cr.iterations;
    rep.conserve_givers += cr.givers;
    rep.conserve_drawers += cr.drawers;
    rep.excess_left = cr.excess_left;
    rep.active_blocks = std::max(rep.active_blocks, int(w.active.list.size()));
    rep.ms.conserve += ms_since(t0);
  }

  // the blocks that changed stay awake (with their neighbours) for the next step
  w.recent.swap(w.changed_now);
  std::fill(w.changed_now.begin(), w.changed_now.end(), 0);
  s.changed.clear();
  for (std::size_t b = 0; b < w.recent.size(); ++b)
    if (w.recent[b]) s.changed.push_back(std::uint32_t(b));
  std::fill(w.wake.begin(), w.wake.end(), 0);

  s.settled = !changed && step_is_idle(tools, n);
  s.settled_tools = std::move(deform_now);
  rep.ms.total = ms_since(t_step);
  s.last = rep;
  ++s.step;
}

}  // namespace vclay

