// The engine (src/sim/engine.cpp): the step as a whole, determinism, rest and its key, edits,
// validation of what it is given, health checks, sub-step counts, and mass over a long run
// (MODEL.md §6.1, 6.6, 6.7).
#include <gtest/gtest.h>
#include <cmath>
#include <cstring>
#include <limits>
#include <tbb/global_control.h>

#include "alloc_count.h"
#include "sim_support.h"
#include "support.h"
#include "vclay/surface.h"

namespace vclay::test {
namespace {

bool same_state(const State& a, const State& b) {
  if (a.density.size() != b.density.size()) return false;
  if (std::memcmp(a.density.data(), b.density.data(), a.density.size() * sizeof(float)) != 0) return false;
  for (std::size_t q = 0; q < a.props.size(); ++q)
    if (std::memcmp(a.props[q].data(), b.props[q].data(), a.props[q].size() * sizeof(float)) != 0) return false;
  return true;
}

// A settled engine of `scene` (at most 60 steps), with `tools`.
Engine settled(const Scene& sc, const std::vector<Tool>& tools) {
  Engine e(build_state(sc), sc.params, tools);
  for (int i = 0; i < 60 && !e.last().at_rest; ++i) e.step();
  EXPECT_TRUE(e.last().at_rest) << "never came to rest";
  return e;
}

TEST(Engine, DeterministicForAnyThreadCount) {
  // a twist (layer 1 with two grabbing tools) and four tools pulling a ball (layer 2 with much
  // to pour): bit-identical for 1, 2, 3 and 4 threads
  for (const char* name : {"twist", "four-tools"}) {
    Scene sc = scene_file(name);
    auto run_with = [&](int threads) {
      tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
      Engine e(build_state(sc), sc.params, sc.tools);
      for (int i = 0; i < 30; ++i) e.step();
      return e.release();
    };
    const State one = run_with(1);
    for (int threads : {2, 3, 4}) EXPECT_TRUE(same_state(one, run_with(threads))) << name << ", " << threads << " threads";
    EXPECT_FALSE(same_state(one, build_state(sc))) << name << ": the run changed nothing";
  }
}

TEST(Engine, RestChangesNothing) {
  // a box of clay on a static base: it settles, then steps are skipped and bit-identical
  Scene sc = scene_file("press");
  sc.tools.resize(1);  // the base only
  Engine e(build_state(sc), sc.params, sc.tools);
  int settled_at = -1;
  for (int i = 0; i < 50 && settled_at < 0; ++i)
    if (e.step().at_rest) settled_at = e.clay().step;
  ASSERT_GT(settled_at, 0) << "never came to rest";
  const State before = e.clay();
  for (int i = 0; i < 5; ++i) e.step();
  EXPECT_TRUE(same_state(before, e.clay()));
  EXPECT_TRUE(e.last().at_rest);
  EXPECT_EQ(e.clay().step, before.step + 5);

  // an edit made outside step() wakes the clay again: the excess is poured at once
  const std::size_t c = e.clay().grid.index(24, 24, 10);
  e.edit().density[c] = 1.5f;
  e.step();
  EXPECT_FALSE(e.last().at_rest);
  EXPECT_LE(e.clay().density[c], 1.0f + 1e-3f);
}

TEST(Engine, ALocalEditWakesOnlyItsBlocks) {
  // a settled box (no tools, whose regions would wake too); one cell overfilled outside
  // step(): edited() with that cell's block wakes only it and its neighbours, and gives the
  // same clay as waking every block. With layer 2's projection the cell's excess goes to the
  // slab's surface through the clay between, whose blocks wake with it: the clay is still the
  // same as waking every block's, and the wake is checked with the pour alone.
  for (const bool projection : {false, true}) {
    SCOPED_TRACE(projection ? "projection" : "the pour alone");
    Scene sc = scene_file("press");
    sc.tools.clear();
    sc.params.projection = projection;
    Engine e = settled(sc, sc.tools);
    const std::size_t c = e.clay().grid.index(24, 24, 10);
    e.edit().density[c] = 1.5f;
    Engine all = e;  // a copy wakes every block holding clay, as an edit() not narrowed would
    e.edited({std::uint32_t(e.clay().grid.block_of(24, 24, 10))});
    e.step();
    all.step();
    EXPECT_FALSE(e.last().at_rest);
    EXPECT_LE(e.clay().density[c], 1.0f + 1e-3f);
    EXPECT_TRUE(same_state(e.clay(), all.clay()));
    std::size_t occupied = 0;
    for (std::uint8_t f : e.occupied_blocks()) occupied += f;
    EXPECT_GE(std::size_t(all.last().active_blocks), occupied);
    if (!projection) {
      EXPECT_LE(e.last().active_blocks, 4 * 27) << "of " << all.last().active_blocks;
    }
  }
}

TEST(Engine, ABendComesToRestAfterItsToolStops) {
  // the carrier stops at step 80; the clay settles and then steps change nothing
  Scene sc = scene_file("bend");
  Engine e(build_state(sc), sc.params, sc.tools);
  int rest_at = -1;
  for (int i = 0; i < 160 && rest_at < 0; ++i)
    if (e.step().at_rest) rest_at = e.clay().step;
  RecordProperty("rest_at_step", rest_at);
  ASSERT_GT(rest_at, 80) << "never came to rest";
  const State before = e.clay();
  e.step();
  EXPECT_TRUE(same_state(before, e.clay()));
}

TEST(Engine, ChangedBlocksDriveTheIncrementalSurface) {
  // the blocks a step reports changed are all a surface needs: remeshing only them equals a
  // full extraction after every step of a press, and at rest the list is empty. With the pour
  // alone a local press changes fewer than half the blocks; layer 2's projection carries the
  // finger's excess through the slab to the surface around it (the box reaches the room
  // nearest the deepest excess, and a cell beyond), and changes more of this small slab (6 × 6
  // blocks wide; measured in session 14: 108 of its 144 blocks at most, in one step).
  for (const bool projection : {false, true}) {
    SCOPED_TRACE(projection ? "projection" : "the pour alone");
    Scene sc = scene_file("press");
    sc.params.projection = projection;
    Engine e(build_state(sc), sc.params, sc.tools);
    Mesher mesher;
    mesher.update(e.clay());
    std::size_t most = 0;
    for (int i = 0; i < 60; ++i) {
      e.step();
      const SurfaceMesh& m = mesher.update(e.clay(), e.changed_blocks());
      most = std::max(most, e.changed_blocks().size());
      if (i % 10 == 9) {
        ASSERT_TRUE(m == extract_surface(e.clay())) << "after step " << e.clay().step;
      }
    }
    std::printf("press (%s): at most %zu of %zu blocks changed in a step\n", projection ? "projection" : "the pour alone", most,
                e.clay().grid.block_count());
    if (!projection) {
      EXPECT_LT(most, e.clay().grid.block_count() / 2) << "a local press should change few blocks";
    }
    for (int i = 0; i < 60 && !e.last().at_rest; ++i) e.step();
    ASSERT_TRUE(e.last().at_rest);
    EXPECT_TRUE(e.changed_blocks().empty());
  }
}

TEST(Engine, MassConservedOverAThousandSteps) {
  // a finger pressing in and out of a ball, 1,000 steps
  GridSpec g;
  g.size = {32, 32, 32};
  State s = make_state(g);
  blend_shape(s, sphere(9, {key(0, {16, 16, 16})}), {});
  reset_accounting(s);
  std::vector<Key> path;
  for (int k = 0; k <= 1000; k += 50) path.push_back(key(k, {16, 16, (k / 50) % 2 ? 22.0 : 28.0}));
  Engine e(std::move(s), Params{}, {sphere(3, path, false)});
  for (int i = 0; i < 1000; ++i) e.step();
  const double mass = total_mass(e.clay()), initial = e.clay().initial_mass;
  RecordProperty("relative_drift", std::to_string((mass - initial) / initial));
  EXPECT_NEAR(mass, initial, 1e-5 * initial);
}

// A 32×16×16 bar of clay.
State bar_state(double cell = 1.0) {
  GridSpec g;
  g.size = {32, 16, 16};
  g.cell = cell;
  State s = make_state(g);
  Tool bar;
  bar.shape.kind = ShapeKind::Box;
  bar.shape.half = glm::dvec3(10, 4, 4) * cell;
  bar.path = {key(0, glm::dvec3(16, 8, 8) * cell)};
  blend_shape(s, bar, {});
  reset_accounting(s);
  return s;
}

TEST(Engine, SubStepsKeepMotionBelowMaxMotion) {
  // a tool moving 3 cells in one step needs ceil(3 / 0.5) = 6 sub-steps
  Engine e(bar_state(), Params{}, {sphere(2, {key(0, {4, 8, 8}), key(1, {7, 8, 8})})});
  EXPECT_EQ(e.step().substeps, 6);
  EXPECT_FALSE(e.last().substeps_capped);
}

TEST(Engine, ASubStepCountBeyondAnIntIsCappedNotWrapped) {
  // cells of 1e-3 and a tool jumping 1e7 between two keys: 2·10¹⁰ sub-steps of ½ cell would
  // be needed, more than an int holds. The count is capped at max_substeps and said so (the
  // count used to be converted to int first: it wrapped to INT_MIN and became 1 sub-step).
  Params p;
  p.max_substeps = 64;
  Engine e(bar_state(1e-3), p, {sphere(2e-3, {key(0, {4e-3, 8e-3, 8e-3}), key(1, {1e7, 8e-3, 8e-3})})});
  const StepReport& r = e.step();
  EXPECT_EQ(r.substeps, 64);
  EXPECT_TRUE(r.substeps_capped);
  EXPECT_NEAR(total_mass(e.clay()), e.clay().initial_mass, 1e-5 * e.clay().initial_mass);
}

TEST(Engine, RestSkipIsKeyedByToolPlacementsAndParams) {
  // the press's clay on its base, settled: a further step with the same base is skipped
  Scene sc = scene_file("press");
  sc.tools.resize(1);
  Engine e = settled(sc, sc.tools);
  e.step();
  ASSERT_TRUE(e.last().at_rest);

  // the base replaced by one 3 cells higher, into the clay (still static, still tool 0): the
  // step must run and push the clay out of it (the rest used to be keyed by tool indices)
  std::vector<Tool> raised = sc.tools;
  raised[0].path[0].pose.pos.z += 3.0;
  Engine moved_base = e;
  moved_base.set_tools(raised);
  moved_base.step();
  EXPECT_FALSE(moved_base.last().at_rest);
  EXPECT_LE(tool_mass(moved_base.clay(), raised), tool_mass(e.clay(), raised) * 0.5);

  // other parameters (no surface tension, no dilation): the step must run with them
  Engine other_params = e;
  Params p = sc.params;
  p.tension = 0.5;
  other_params.set_params(p);
  other_params.step();
  EXPECT_FALSE(other_params.last().at_rest);

  // the same tools and parameters set again: still at rest
  e.set_tools(sc.tools);
  e.set_params(sc.params);
  e.step();
  EXPECT_TRUE(e.last().at_rest);
}

TEST(Engine, RejectsInvalidSetupNamingTheField) {
  auto field_of = [](auto&& make) -> std::string {
    try {
      make();
    } catch (const InvalidSetup& e) {
      EXPECT_NE(std::string(e.what()).find("expected"), std::string::npos) << e.what();
      return e.field;
    }
    return "(accepted)";
  };
  const State clay = bar_state();
  Params no_motion;
  no_motion.max_motion = 0.0;  // sub-steps would divide by it
  EXPECT_EQ(field_of([&] { Engine e(clay, no_motion); }), "max_motion");
  Tool bad = sphere(-1.0, {key(0, {4, 8, 8})});
  EXPECT_EQ(field_of([&] { Engine e(clay, Params{}, {bad}); }), "tools[0].radius");
  Tool nan_pose = sphere(1.0, {key(0, {4, 8, 8}), key(5, {std::nan(""), 8, 8})});
  EXPECT_EQ(field_of([&] { Engine e(clay, Params{}, {nan_pose}); }), "tools[0].path[1].pos");
  Tool painter = sphere(1.0, {key(0, {4, 8, 8})});
  painter.action = Action::Paint;
  painter.rate = 0.5;
  painter.properties = {{7, 1.0f}};  // there are 4 components (fluidity, colour)
  EXPECT_EQ(field_of([&] { Engine e(clay, Params{}, {painter}); }), "tools[0].properties[0].component");
  painter.properties = {{kFluidity, 1.0f}};  // all water
  EXPECT_EQ(field_of([&] { Engine e(clay, Params{}, {painter}); }), "tools[0].properties[0].value");
  State wet = clay;
  wet.props[kFluidity][100] = 1.0f;
  EXPECT_EQ(field_of([&] { Engine e(wet, Params{}); }), "clay.fluidity[100]");
  State negative = clay;
  negative.density[7] = -0.5f;
  EXPECT_EQ(field_of([&] { Engine e(negative, Params{}); }), "clay.density[7]");
  State huge = make_state(GridSpec{{kMaxGridAxis + 1, 1, 1}, 1.0});
  EXPECT_EQ(field_of([&] { Engine e(huge, Params{}); }), "clay.grid.size");
  // set_tools refuses too and keeps what it had
  Engine e(clay, Params{}, {sphere(1.0, {key(0, {4, 8, 8})})});
  EXPECT_EQ(field_of([&] { e.set_tools({bad}); }), "tools[0].radius");
  EXPECT_EQ(e.tools().size(), 1u);
  EXPECT_EQ(e.tools()[0].shape.radius, 1.0);
}

TEST(Engine, RepairsAndCountsBadValuesAnEditLeft) {
  // an edit leaves a NaN density, a negative one and an infinite colour: the next step
  // repairs and counts them before any stage reads them, and nothing NaN spreads
  Engine e(bar_state(), Params{}, {sphere(2, {key(0, {4, 8, 8}), key(1, {5, 8, 8})})});
  e.step();
  EXPECT_FALSE(e.last().health.repaired());
  const GridSpec& g = e.clay().grid;
  State& s = e.edit();
  s.density[g.index(16, 8, 8)] = std::numeric_limits<float>::quiet_NaN();
  s.density[g.index(20, 8, 8)] = -0.25f;
  s.props[kColour + 2][g.index(12, 8, 8)] = std::numeric_limits<float>::infinity();
  const StepReport& r = e.step();
  EXPECT_EQ(r.health.nonfinite, 2);
  EXPECT_EQ(r.health.negative, 1);
  EXPECT_DOUBLE_EQ(r.health.repaired_mass, 0.25);
  for (float v : e.clay().density) ASSERT_TRUE(std::isfinite(v) && v >= 0.0f);
  for (const auto& p : e.clay().props)
    for (float v : p) ASSERT_TRUE(std::isfinite(v));
  EXPECT_TRUE(std::isfinite(total_mass(e.clay())));
  e.step();
  EXPECT_FALSE(e.last().health.repaired());
}

TEST(Engine, CountsClayOverCapacityLeftAfterAStep) {
  // a cell filled to 3 with a layer-2 budget of one iteration and no projection: it is still
  // over capacity after the step, and the report says how many such cells there are
  Params p;
  p.volume_iterations = 1;
  p.projection = false;
  State s = bar_state();
  s.density[s.grid.index(16, 8, 8)] = 3.0f;
  Engine e(std::move(s), p);
  EXPECT_GE(e.step().health.over_capacity, 1);
  for (int i = 0; i < 60 && !e.last().at_rest; ++i) e.step();
  EXPECT_EQ(e.last().health.over_capacity, 0);
}

TEST(Engine, AStepWithMovingToolsAllocatesNothingAfterWarmUp) {
  // a grabbing tool pulling the bar, a pressing finger, an add nozzle and a paint brush:
  // every stage runs. After warm-up steps the scratch has grown to the work: step() allocates
  // nothing (counted by the test binary's replaced operator new).
  std::vector<Tool> tools = {sphere(2, {key(0, {8, 8, 8}), key(40, {4, 8, 14})}),
                             sphere(2, {key(0, {20, 8, 13}), key(40, {20, 8, 9})}, false)};
  Tool nozzle = sphere(1.5, {key(0, {14, 8, 12}), key(40, {18, 8, 12})});
  nozzle.action = Action::Add;
  nozzle.rate = 0.1;
  nozzle.properties = {{kColour, 1.0f}};
  Tool brush = sphere(2, {key(0, {24, 8, 11}), key(40, {24, 12, 11})});
  brush.action = Action::Paint;
  brush.rate = 0.3;
  brush.properties = {{kColour + 1, 0.2f}};
  tools.push_back(nozzle);
  tools.push_back(brush);
  Engine e(bar_state(), Params{}, tools);
  for (int i = 0; i < 8; ++i) e.step();
  const std::int64_t before = allocations();
  for (int i = 0; i < 8; ++i) e.step();
  const std::int64_t during = allocations() - before;
  EXPECT_EQ(during, 0) << "allocations in 8 steps after warm-up";
  EXPECT_GT(e.last().conserve_iterations, 0);
  EXPECT_FALSE(e.last().at_rest);
}

}  // namespace
}  // namespace vclay::test
