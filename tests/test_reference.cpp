// The optimised engine against the reference engine (State::reference: every stage over the
// whole grid, Dijkstra with a binary heap): the test oracle of issue 4 (docs/performance.md,
// "The reference").
#include <gtest/gtest.h>
#include <cmath>
#include <cstring>
#include <random>

#include "sim/stages.h"
#include "sim_support.h"
#include "support.h"

namespace vclay::test {
namespace {


// The bucket queue gives Dijkstra's distances bit for bit: random densities and fluidities
// (some very wet cells make steps long enough for the far heap), three grabbing tools.
TEST(Reference, BucketQueueEqualsDijkstra) {
  GridSpec g;
  g.size = {24, 20, 18};
  State s = make_state(g);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (std::size_t c = 0; c < g.cells(); ++c) {
    float r = u(rng);
    s.density[c] = r < 0.1f ? 0.0f : std::min(1.0f, 0.2f + r);
    float f = u(rng);
    s.props[kFluidity][c] = f < 0.05f ? 0.9999f : (f < 0.3f ? 0.9f * f : 0.0f);
  }
  refresh_occupied(s);
  std::vector<Tool> tools(3);
  const glm::dvec3 at[3] = {{4, 4, 4}, {19, 15, 9}, {10, 16, 14}};
  for (int t = 0; t < 3; ++t) {
    tools[t].shape.kind = ShapeKind::Sphere;
    tools[t].shape.radius = 2.0;
    tools[t].grab = true;
    tools[t].path = {key(0, at[t]), key(1, at[t] + glm::dvec3(0.3, 0, 0))};
  }
  const SubStep sub = grabbers_of(tools);
  std::vector<std::vector<float>> fast, slow, fast_between, slow_between;
  for (bool reference : {false, true}) {
    s.reference = reference;
    Workspace& w = workspace(s);
    pseudo_distances(Params{}, sub, s, w);
    (reference ? slow : fast) = std::vector<std::vector<float>>(w.dist.begin(), w.dist.begin() + 3);
    (reference ? slow_between : fast_between) = w.dist_between;
  }
  std::size_t finite = 0, far = 0;
  for (int t = 0; t < 3; ++t) {
    ASSERT_EQ(std::memcmp(fast[t].data(), slow[t].data(), fast[t].size() * sizeof(float)), 0) << "tool " << t;
    EXPECT_EQ(fast_between[t], slow_between[t]) << "tool " << t;
    for (float d : fast[t]) {
      finite += std::isfinite(d);
      far += std::isfinite(d) && d > 1024.0f;
    }
  }
  // the field is worth the comparison: most cells reached, some beyond the bucket window
  EXPECT_GT(finite, 2 * g.cells());
  EXPECT_GT(far, 10u);
}

// The room distance's bit-mask search gives the breadth-first distance of a plain queue:
// random clay with holes (cells with room), a pressing tool whose core cells (no capacity)
// the search may not enter, about two thirds of the blocks awake, and a grid whose last
// blocks are partial.
TEST(Reference, RoomDistanceEqualsBreadthFirstSearch) {
  GridSpec g;
  g.size = {30, 27, 21};
  State s = make_state(g);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (std::size_t c = 0; c < g.cells(); ++c) s.density[c] = u(rng) < 0.04f ? 0.3f : 1.0f;
  refresh_occupied(s);
  std::vector<Tool> tools(1);
  tools[0].shape.kind = ShapeKind::Sphere;
  tools[0].shape.radius = 4.0;
  tools[0].grab = false;
  tools[0].path = {key(0, {14, 13, 10})};
  SubStep sub;
  ToolFrame f;
  f.tool = &tools[0];
  f.start = f.end = pose_at(tools[0], 0);
  sub.deform.push_back(f);
  Params p;
  Workspace& w = workspace(s);
  update_tool_fields(p, sub, s, w);
  w.active.flag.assign(g.block_count(), 0);
  for (std::size_t b = 0; b < g.block_count(); ++b) w.active.flag[b] = u(rng) < 0.67f;
  rebuild_active(g, w);
  room_distance(p, s, w);
  // the oracle: a queue, level by level from every cell with room, 6-connected, within the
  // awake blocks, never into cells without capacity
  std::vector<float> want(g.cells(), kInf);
  std::vector<std::size_t> queue;
  auto awake = [&](int i, int j, int k) { return active_at(g, w, i, j, k) != 0; };
  std::size_t checked = 0, deep = 0, walled = 0;
  for (int k = 0; k < g.size.z; ++k)
    for (int j = 0; j < g.size.y; ++j)
      for (int i = 0; i < g.size.x; ++i) {
        const std::size_t c = g.index(i, j, k);
        if (awake(i, j, k) && cover_of(w, c) <= 0.0f && 1.0 - double(s.density[c]) > p.excess_tolerance) {
          want[c] = 0.0f;
          queue.push_back(c);
        }
      }
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const std::size_t c = queue[head];
    const int x[3] = {int(c % std::size_t(g.size.x)), int((c / std::size_t(g.size.x)) % std::size_t(g.size.y)),
                      int(c / (std::size_t(g.size.x) * g.size.y))};
    for (int q = 0; q < 6; ++q) {
      int y[3] = {x[0], x[1], x[2]};
      y[q / 2] += (q & 1) ? -1 : 1;
      if (!g.inside(y[0], y[1], y[2]) || !awake(y[0], y[1], y[2])) continue;
      const std::size_t n = g.index(y[0], y[1], y[2]);
      if (want[n] != kInf || cover_of(w, n) >= 1.0f) continue;
      want[n] = want[c] + 1.0f;
      queue.push_back(n);
    }
  }
  for (int k = 0; k < g.size.z; ++k)
    for (int j = 0; j < g.size.y; ++j)
      for (int i = 0; i < g.size.x; ++i) {
        if (!awake(i, j, k)) continue;
        const std::size_t c = g.index(i, j, k);
        ASSERT_EQ(w.room_dist[c], want[c]) << "cell " << i << "," << j << "," << k;
        ++checked;
        deep += want[c] >= 3.0f && want[c] != kInf;
        walled += want[c] == kInf;
      }
  // the field is worth the comparison: long ways round the holes, cells no way reaches
  EXPECT_GT(checked, g.cells() / 2);
  EXPECT_GT(deep, 100u);
  EXPECT_GT(walled, 20u);
}

struct Difference {
  double max_abs = 0.0;  // largest |ρ − ρ_ref| of any cell
  double l1 = 0.0;       // Σ|ρ − ρ_ref| / mass
  double mass_error = 0.0, mass_error_ref = 0.0;  // relative mass drift of each engine
  double ms = 0.0, ms_ref = 0.0;                   // time in step() of each engine
};

// A wide slab (56×56×8), then a sphere pressing 4 cells into one corner: most of the slab's
// blocks sleep in the optimised engine.
Scene corner_press() {
  Scene sc;
  sc.grid.size = {64, 64, 16};
  ClayEntry slab;
  slab.shape.shape.kind = ShapeKind::Box;
  slab.shape.shape.half = {28, 28, 4};
  slab.shape.path = {key(0, {32, 32, 5})};
  sc.clay.push_back(slab);
  Tool press;
  press.shape.kind = ShapeKind::Sphere;
  press.shape.radius = 4;
  press.path = {key(0, {12, 12, 13.5}), key(20, {12, 12, 9.5})};
  sc.tools.push_back(press);
  sc.steps = 40;
  return sc;
}

// Both engines from the same settled clay (the tools held at their first pose until the
// optimised engine reports rest, at most 150 steps), then `steps` steps of the scene.
Difference run_both(const Scene& sc, int steps) {
  State fast = build_state(sc);
  std::vector<Tool> held = sc.tools;
  for (Tool& t : held) t.path.resize(1);
  for (int n = 0; n < 150 && !fast.last.at_rest; ++n) step(sc.params, held, fast);
  fast.step = 0;
  State slow = fast;  // a copy starts with fresh scratch
  slow.reference = true;
  Difference d;
  for (int n = 0; n < steps; ++n) {
    step(sc.params, sc.tools, fast);
    step(sc.params, sc.tools, slow);
    d.ms += fast.last.ms.total;
    d.ms_ref += slow.last.ms.total;
  }
  double mass = 0.0, mf = 0.0, ms = 0.0;
  for (std::size_t c = 0; c < fast.density.size(); ++c) {
    double e = std::abs(double(fast.density[c]) - double(slow.density[c]));
    d.max_abs = std::max(d.max_abs, e);
    d.l1 += e;
    mf += fast.density[c];
    ms += slow.density[c];
  }
  mass = fast.initial_mass + fast.added - fast.removed;
  d.l1 /= mass;
  d.mass_error = std::abs(mf - mass) / mass;
  d.mass_error_ref = std::abs(ms - (slow.initial_mass + slow.added - slow.removed)) / mass;
  return d;
}

// Sleeping blocks hold back flows into clay that is at rest, so the two engines differ a
// little; both conserve mass. The tolerances are the measured differences with a margin
// (docs/performance.md lists the measured values).
TEST(Reference, OptimisedEngineAgreesWithTheReference) {
  struct Case { const char* scene; int steps; double max_abs, l1; };
  for (const Case& c : {Case{"corner-press", 25, 0.05, 1e-3}, Case{"press", 30, 0.05, 1e-3},
                        Case{"bend", 40, 0.05, 1e-3}}) {
    const Scene sc = std::string(c.scene) == "corner-press" ? corner_press() : scene_file(c.scene);
    const Difference d = run_both(sc, c.steps);
    std::printf("[ reference ] %-12s max |Δρ| %.3g   Σ|Δρ|/mass %.3g   mass drift %.2g (reference %.2g)   "
                "%.0f ms (reference %.0f ms)\n",
                c.scene, d.max_abs, d.l1, d.mass_error, d.mass_error_ref, d.ms, d.ms_ref);
    EXPECT_LE(d.max_abs, c.max_abs) << c.scene;
    EXPECT_LE(d.l1, c.l1) << c.scene;
    EXPECT_LE(d.mass_error, 1e-5) << c.scene;
    EXPECT_LE(d.mass_error_ref, 1e-5) << c.scene;
  }
}

}  // namespace
}  // namespace vclay::test
