// The step as a whole and its stages on tiny grids: exact values, determinism, rest, and
// mass over a long run (MODEL.md §6.1, 6.6, 6.7).
#include <gtest/gtest.h>
#include <cstring>
#include <tbb/global_control.h>

#include "sim/stages.h"
#include "sim_support.h"
#include "support.h"
#include "vclay/surface.h"

namespace vclay::test {
namespace {

Tool sphere(double r, std::vector<Key> path, bool grab = true) {
  Tool t;
  t.shape.kind = ShapeKind::Sphere;
  t.shape.radius = r;
  t.path = std::move(path);
  t.grab = grab;
  return t;
}

bool same_state(const State& a, const State& b) {
  if (a.density.size() != b.density.size()) return false;
  if (std::memcmp(a.density.data(), b.density.data(), a.density.size() * sizeof(float)) != 0) return false;
  for (std::size_t q = 0; q < a.props.size(); ++q)
    if (std::memcmp(a.props[q].data(), b.props[q].data(), a.props[q].size() * sizeof(float)) != 0) return false;
  return true;
}

TEST(Step, DeterministicForAnyThreadCount) {
  Scene sc = scene_file("twist");
  auto run_with = [&](int threads) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    State s = build_state(sc);
    for (int i = 0; i < 30; ++i) step(sc.params, sc.tools, s);
    return s;
  };
  State one = run_with(1), two = run_with(2);
  EXPECT_TRUE(same_state(one, two));
  EXPECT_FALSE(same_state(one, build_state(sc))) << "the run changed nothing";
}

TEST(Step, RestChangesNothing) {
  // a box of clay on a static base: it settles, then steps are skipped and bit-identical
  Scene sc = scene_file("press");
  sc.tools.resize(1);  // the base only
  State s = build_state(sc);
  int settled_at = -1;
  for (int i = 0; i < 50 && settled_at < 0; ++i) {
    step(sc.params, sc.tools, s);
    if (s.last.at_rest) settled_at = s.step;
  }
  ASSERT_GT(settled_at, 0) << "never came to rest";
  State before = s;
  for (int i = 0; i < 5; ++i) step(sc.params, sc.tools, s);
  EXPECT_TRUE(same_state(before, s));
  EXPECT_TRUE(s.last.at_rest);
  EXPECT_EQ(s.step, before.step + 5);

  // an edit made outside step() wakes the clay again: the excess is poured at once
  const std::size_t c = s.grid.index(24, 24, 10);
  s.density[c] = 1.5f;
  refresh_occupied(s);
  step(sc.params, sc.tools, s);
  EXPECT_FALSE(s.last.at_rest);
  EXPECT_LE(s.density[c], 1.0f + 1e-3f);
}

TEST(Step, ALocalEditWakesOnlyItsBlocks) {
  // a settled box (no tools, whose regions would wake too); one cell overfilled outside
  // step(): refresh_occupied with that cell's block wakes only it and its neighbours, and
  // gives the same clay as waking every block
  Scene sc = scene_file("press");
  sc.tools.clear();
  State s = build_state(sc);
  for (int i = 0; i < 50 && !s.last.at_rest; ++i) step(sc.params, sc.tools, s);
  ASSERT_TRUE(s.last.at_rest);
  const std::size_t c = s.grid.index(24, 24, 10);
  s.density[c] = 1.5f;
  State all = s;  // (a copy wakes every block holding clay, as refresh_occupied(all) would)
  refresh_occupied(all);
  refresh_occupied(s, {std::uint32_t(s.grid.block_of(24, 24, 10))});
  step(sc.params, sc.tools, s);
  step(sc.params, sc.tools, all);
  EXPECT_FALSE(s.last.at_rest);
  EXPECT_LE(s.density[c], 1.0f + 1e-3f);
  EXPECT_TRUE(same_state(s, all));
  EXPECT_GE(std::size_t(all.last.active_blocks), s.occupied.list.size());
  EXPECT_LE(s.last.active_blocks, 4 * 27) << "of " << all.last.active_blocks;
}

TEST(Step, ABendComesToRestAfterItsToolStops) {
  // the carrier stops at step 80; the clay settles and then steps change nothing
  Scene sc = scene_file("bend");
  State s = build_state(sc);
  int rest_at = -1;
  for (int i = 0; i < 160 && rest_at < 0; ++i) {
    step(sc.params, sc.tools, s);
    if (s.last.at_rest) rest_at = s.step;
  }
  RecordProperty("rest_at_step", rest_at);
  ASSERT_GT(rest_at, 80) << "never came to rest";
  State before = s;
  step(sc.params, sc.tools, s);
  EXPECT_TRUE(same_state(before, s));
}

TEST(Step, ChangedBlocksDriveTheIncrementalSurface) {
  // the blocks a step reports changed are all a surface needs: remeshing only them equals a
  // full extraction after every step of a press, and at rest the list is empty
  Scene sc = scene_file("press");
  State s = build_state(sc);
  Mesher mesher;
  mesher.update(s);
  std::size_t most = 0;
  for (int i = 0; i < 60; ++i) {
    step(sc.params, sc.tools, s);
    const SurfaceMesh& m = mesher.update(s, s.changed);
    most = std::max(most, s.changed.size());
    if (i % 10 == 9) {
      ASSERT_TRUE(m == extract_surface(s)) << "after step " << s.step;
    }
  }
  EXPECT_LT(most, s.grid.block_count() / 2) << "a local press should change few blocks";
  for (int i = 0; i < 60 && !s.last.at_rest; ++i) step(sc.params, sc.tools, s);
  ASSERT_TRUE(s.last.at_rest);
  EXPECT_TRUE(s.changed.empty());
}

TEST(Step, MassConservedOverAThousandSteps) {
  // a finger pressing in and out of a ball, 1,000 steps
  GridSpec g;
  g.size = {32, 32, 32};
  State s = make_state(g);
  blend_shape(s, sphere(9, {key(0, {16, 16, 16})}), {});
  reset_accounting(s);
  std::vector<Key> path;
  for (int k = 0; k <= 1000; k += 50) path.push_back(key(k, {16, 16, (k / 50) % 2 ? 22.0 : 28.0}));
  std::vector<Tool> tools = {sphere(3, path, false)};
  Params p;
  for (int i = 0; i < 1000; ++i) step(p, tools, s);
  double mass = total_mass(s);
  RecordProperty("relative_drift", std::to_string((mass - s.initial_mass) / s.initial_mass));
  EXPECT_NEAR(mass, s.initial_mass, 1e-5 * s.initial_mass);
}

TEST(Step, SubStepsKeepMotionBelowMaxMotion) {
  GridSpec g;
  g.size = {32, 16, 16};
  State s = make_state(g);
  Tool bar;
  bar.shape.kind = ShapeKind::Box;
  bar.shape.half = {10, 4, 4};
  bar.path = {key(0, {16, 8, 8})};
  blend_shape(s, bar, {});
  reset_accounting(s);
  // a tool moving 3 cells in one step needs ceil(3 / 0.5) = 6 sub-steps
  std::vector<Tool> tools = {sphere(2, {key(0, {4, 8, 8}), key(1, {7, 8, 8})})};
  Params p;
  step(p, tools, s);
  EXPECT_EQ(s.last.substeps, 6);
}

// ---- stages on tiny grids ----

TEST(Stages, TensionMovesFogIntoItsDenserNeighbour) {
  GridSpec g;
  g.size = {3, 1, 1};
  State s = make_state(g);
  s.density = {0.0f, 0.8f, 0.2f};
  s.props[kColour][1] = 1.0f;
  s.props[kColour][2] = 0.0f;
  refresh_occupied(s);
  Workspace& w = workspace(s);
  Params p;
  EXPECT_TRUE(surface_tension(p, s, w, false));
  EXPECT_FLOAT_EQ(s.density[1], 1.0f);
  EXPECT_FLOAT_EQ(s.density[2], 0.0f);
  EXPECT_FLOAT_EQ(s.props[kColour][1], 0.8f);  // eq. 4: (0.8·1 + 0.2·0) / 1
}

TEST(Stages, PseudoDistanceGrowsWithFluidityAndThinness) {
  GridSpec g;
  g.size = {8, 1, 1};
  State s = make_state(g);
  for (int i = 0; i < 8; ++i) s.density[i] = 1.0f;
  s.density[5] = 0.5f;              // thin cell: costs 2
  s.props[kFluidity][6] = 0.75f;    // wet cell: costs 4
  refresh_occupied(s);
  Tool t;
  t.shape.kind = ShapeKind::Box;
  t.shape.half = {0.5, 0.5, 0.5};
  t.path = {key(0, {0.5, 0.5, 0.5}), key(1, {1.5, 0.5, 0.5})};
  std::vector<Tool> tools = {t};
  Workspace& w = workspace(s);
  const SubStep sub = grabbers_of(tools);
  pseudo_distances(Params{}, sub, s, w);
  const float expected[8] = {0, 1, 2, 3, 4, 6, 10, 11};
  for (int i = 0; i < 8; ++i) EXPECT_FLOAT_EQ(w.dist[0][i], expected[i]) << "cell " << i;
}

TEST(Stages, ExcessPoursWithTheIsotropicStencil) {
  GridSpec g;
  g.size = {3, 3, 3};
  State s = make_state(g);
  s.density[g.index(1, 1, 1)] = 1.5f;
  refresh_occupied(s);
  Workspace& w = workspace(s);
  Params p;
  p.dilation = false;
  p.volume_iterations = 1;
  conserve_volume(p, s, w);
  // 0.5 of excess over 6·14 + 12·3 + 8·1 = 128 weight units
  EXPECT_FLOAT_EQ(s.density[g.index(1, 1, 1)], 1.0f);
  EXPECT_FLOAT_EQ(s.density[g.index(2, 1, 1)], float(0.5 * 14 / 128));
  EXPECT_FLOAT_EQ(s.density[g.index(2, 2, 1)], float(0.5 * 3 / 128));
  EXPECT_FLOAT_EQ(s.density[g.index(2, 2, 2)], float(0.5 * 1 / 128));
}

TEST(Stages, LayerTwoCountsItsGiversAndDrawers) {
  Params p;
  {  // one over-full cell in an empty grid: one giver, one iteration, then nothing left
    GridSpec g;
    g.size = {3, 3, 3};
    State s = make_state(g);
    s.density[g.index(1, 1, 1)] = 1.5f;
    refresh_occupied(s);
    p.dilation = false;
    ConserveResult r = conserve_volume(p, s, workspace(s));
    EXPECT_EQ(r.iterations, 1);
    EXPECT_EQ(r.givers, 1);
    EXPECT_EQ(r.drawers, 0);
  }
  {  // a full cube with one under-full cell under its bottom face: it alone draws, from the
     // face's cells below it (one iteration, so the face's cells do not draw in turn)
    GridSpec g;
    g.size = {10, 10, 10};
    State s = make_state(g);
    for (int k = 2; k < 8; ++k)
      for (int j = 2; j < 8; ++j)
        for (int i = 2; i < 8; ++i) s.density[g.index(i, j, k)] = 1.0f;
    s.density[g.index(4, 4, 3)] = 0.7f;
    refresh_occupied(s);
    p.dilation = true;
    p.volume_iterations = 1;
    ConserveResult r = conserve_volume(p, s, workspace(s));
    EXPECT_EQ(r.iterations, 1);
    EXPECT_EQ(r.givers, 0);
    EXPECT_EQ(r.drawers, 1);
    EXPECT_GT(s.density[g.index(4, 4, 3)], 0.7f);
  }
}

TEST(Stages, CoverageIsFractionalAtTheBorder) {
  Tool t = sphere(2.0, {key(0, {0, 0, 0})});
  Pose p = pose_at(t, 0);
  EXPECT_DOUBLE_EQ(coverage(t, p, {0, 0, 0}, 1.0), 1.0);
  EXPECT_DOUBLE_EQ(coverage(t, p, {2.0, 0, 0}, 1.0), 0.5);
  EXPECT_DOUBLE_EQ(coverage(t, p, {2.25, 0, 0}, 1.0), 0.25);
  EXPECT_DOUBLE_EQ(coverage(t, p, {3.0, 0, 0}, 1.0), 0.0);
}

// A row of cells along x, holding `rho`, with colour red = `red`.
State row(std::vector<float> rho, std::vector<float> red = {}) {
  GridSpec g;
  g.size = {int(rho.size()), 1, 1};
  State s = make_state(g);
  s.density = rho;
  for (std::size_t i = 0; i < red.size(); ++i) s.props[kColour][i] = red[i];
  refresh_occupied(s);
  return s;
}

TEST(Stages, TransportIsDonorCellAndCarriesProperties) {
  State s = row({1.0f, 1.0f, 0.0f, 0.0f}, {1.0f, 0.0f, 0.0f, 0.0f});
  Workspace& w = workspace(s);
  w.prepare_layer1(s);  // layer 1's buffers, as a moving grabber would allocate them
  w.disp[0] = w.disp[1] = glm::vec3(0.25f, 0.0f, 0.0f);
  EXPECT_TRUE(transport(Params{}, s, w));
  // faces: 0→1 carries ρ0·0.25, 1→2 (an empty cell) ρ1·δ1 = 0.25
  EXPECT_FLOAT_EQ(s.density[0], 0.75f);
  EXPECT_FLOAT_EQ(s.density[1], 1.0f);
  EXPECT_FLOAT_EQ(s.density[2], 0.25f);
  EXPECT_FLOAT_EQ(s.density[3], 0.0f);
  EXPECT_FLOAT_EQ(s.props[kColour][1], 0.25f);  // eq. 4: (0.75·0 + 0.25·1) / 1
  EXPECT_FLOAT_EQ(s.props[kColour][2], 0.0f);
}

TEST(Stages, TheFrontAdvancesInWholeCells) {
  // a partly filled cell passes nothing into an empty one: it fills first
  State s = row({1.0f, 0.4f, 0.0f});
  Workspace& w = workspace(s);
  w.prepare_layer1(s);
  w.disp[0] = w.disp[1] = glm::vec3(0.25f, 0.0f, 0.0f);
  transport(Params{}, s, w);
  EXPECT_FLOAT_EQ(s.density[0], 0.75f);
  EXPECT_FLOAT_EQ(s.density[1], 0.65f);
  EXPECT_FLOAT_EQ(s.density[2], 0.0f);
}

TEST(Stages, TwoToolWeightsFollowEquation2) {
  // tools own the end cells of a 9-cell dry bar: d_A = i, d_B = 8 − i, d_AB = 8, so
  // k_A = 1 − i/8 and k_B = i/8 (eq. 2); A moves 0.4 along y, B holds still
  State s = row(std::vector<float>(9, 1.0f));
  Tool a, b;
  a.shape.kind = b.shape.kind = ShapeKind::Box;
  a.shape.half = b.shape.half = {0.5, 0.5, 0.5};
  a.path = {key(0, {0.5, 0.5, 0.5}), key(1, {0.5, 0.9, 0.5})};
  b.path = {key(0, {8.5, 0.5, 0.5})};
  std::vector<Tool> tools = {a, b};
  const SubStep sub = grabbers_of(tools);
  Workspace& w = workspace(s);
  pseudo_distances(Params{}, sub, s, w);
  EXPECT_FLOAT_EQ(w.dist_between[0][1], 8.0f);
  displacement_field(Params{}, sub, s, w);
  for (int i = 1; i < 8; ++i) EXPECT_NEAR(w.disp[i].y, 0.4 * (1.0 - i / 8.0), 1e-6) << "cell " << i;
  EXPECT_NEAR(w.disp[0].y, 0.4, 1e-6);  // the tool's own cell follows it alone
  EXPECT_FLOAT_EQ(w.disp[8].y, 0.0f);
}

// A tool's motion is performed by its screw: the flow of v(x) = ω × x + v₀ over one step
// carries every point onto its image R·x + t (integrated here by RK4 in 2000 steps).
TEST(Stages, TheScrewOfAToolMotionFlowsOntoIt) {
  Pose a, b;
  a.pos = {3.0, -2.0, 5.0};
  a.rot = {10.0, 20.0, -15.0};
  b.pos = {4.5, -1.0, 4.0};
  b.rot = {-25.0, 40.0, 10.0};
  const RigidMotion m = motion_between(a, b);
  EXPECT_GT(glm::length(m.omega), 0.5);  // a turn of over 30°
  for (glm::dvec3 x0 : {glm::dvec3(0.0), glm::dvec3(7.0, 1.0, -3.0), glm::dvec3(-4.0, 9.0, 2.0)}) {
    glm::dvec3 x = x0;
    const int n = 2000;
    const double h = 1.0 / n;
    for (int i = 0; i < n; ++i) {
      glm::dvec3 k1 = m.velocity(x), k2 = m.velocity(x + 0.5 * h * k1), k3 = m.velocity(x + 0.5 * h * k2),
                 k4 = m.velocity(x + h * k3);
      x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    EXPECT_LT(glm::length(x - m.apply(x0)), 1e-9) << x0.x << " " << x0.y << " " << x0.z;
  }
  // a translation is its own screw, exactly
  Pose c = a;
  c.pos += glm::dvec3(0.25, -0.5, 0.125);
  const RigidMotion t = motion_between(a, c);
  EXPECT_EQ(t.omega, glm::dvec3(0.0));
  EXPECT_EQ(t.v0, glm::dvec3(0.25, -0.5, 0.125));
}

// Layer 1 moves clay by the screw's velocity, which has no divergence: full clay turned by a
// grabbing tool stays full. (The chord M(x) − x would have squeezed every cell by 2(1 − cos θ):
// 1.2e-3 for this 2° turn, all of it excess for layer 2.)
TEST(Stages, FullClayTurnedByAGrabbingToolStaysFull) {
  GridSpec g;
  g.size = {24, 24, 24};
  State s = make_state(g);
  for (int k = 4; k < 20; ++k)
    for (int j = 4; j < 20; ++j)
      for (int i = 4; i < 20; ++i) s.density[g.index(i, j, k)] = 1.0f;
  refresh_occupied(s);
  Tool t;
  t.shape.kind = ShapeKind::Box;
  t.shape.half = {1.0, 1.0, 1.0};
  t.path = {key(0, {12.0, 12.0, 12.0}), key(1, {12.0, 12.0, 12.0})};
  t.path[1].pose.rot = {0.0, 0.0, 2.0};
  std::vector<Tool> tools = {t};
  const SubStep sub = grabbers_of(tools);
  Workspace& w = workspace(s);
  pseudo_distances(Params{}, sub, s, w);
  displacement_field(Params{}, sub, s, w);
  EXPECT_NEAR(w.disp[g.index(19, 12, 12)].y, 7.5 * glm::radians(2.0), 1e-6);  // the lever arm of the corner cell's row
  ASSERT_TRUE(transport(Params{}, s, w));
  double worst = 0.0;
  for (int k = 6; k < 18; ++k)
    for (int j = 6; j < 18; ++j)
      for (int i = 6; i < 18; ++i) worst = std::max(worst, std::abs(double(s.density[g.index(i, j, k)]) - 1.0));
  EXPECT_LT(worst, 1e-5);
}

TEST(Stages, CoverageOfEveryShape) {
  auto at = [](Tool t, glm::dvec3 rot, glm::dvec3 x) {
    t.path = {key(0, {0, 0, 0})};
    t.path[0].pose.rot = rot;
    return coverage(t, pose_at(t, 0), x, 1.0);
  };
  Tool box;
  box.shape.kind = ShapeKind::Box;
  box.shape.half = {3, 1, 1};
  EXPECT_DOUBLE_EQ(at(box, {0, 0, 0}, {2.75, 0, 0}), 0.75);
  EXPECT_DOUBLE_EQ(at(box, {0, 0, 90}, {0, 2.75, 0}), 0.75);  // turned 90° about z: long along y
  EXPECT_NEAR(at(box, {0, 0, 90}, {2.75, 0, 0}), 0.0, 1e-12);
  Tool capsule;
  capsule.shape.kind = ShapeKind::Capsule;
  capsule.shape.radius = 1;
  capsule.shape.half_length = 2;
  EXPECT_DOUBLE_EQ(at(capsule, {0, 0, 0}, {3.0, 0, 0}), 0.5);    // the cap's tip
  EXPECT_DOUBLE_EQ(at(capsule, {0, 0, 0}, {1.0, 1.25, 0}), 0.25);
  Tool cylinder = capsule;
  cylinder.shape.kind = ShapeKind::Cylinder;
  EXPECT_DOUBLE_EQ(at(cylinder, {0, 0, 0}, {2.25, 0, 0}), 0.25);  // flat end at x = 2
  EXPECT_DOUBLE_EQ(at(cylinder, {0, 0, 0}, {0, 0, 1.0}), 0.5);
}

// One material tool on a 3×3×3 grid whose centre cell alone holds clay, one step.
State material_step(Action action, double rate, std::vector<PropertyValue> props, float rho0) {
  GridSpec g;
  g.size = {3, 3, 3};
  State s = make_state(g);
  s.density[g.index(1, 1, 1)] = rho0;
  refresh_occupied(s);
  reset_accounting(s);
  Tool t = sphere(0.5, {key(0, {1.5, 1.5, 1.5})});  // covers the centre cell fully, nothing else
  t.action = action;
  t.rate = rate;
  t.properties = std::move(props);
  step(Params{}, {t}, s);
  return s;
}

TEST(Stages, AddMixesByEquation4AndIsAccounted) {
  State s = material_step(Action::Add, 0.25, {{kColour, 1.0f}}, 0.5f);
  const std::size_t c = s.grid.index(1, 1, 1);
  EXPECT_FLOAT_EQ(s.density[c], 0.75f);
  EXPECT_FLOAT_EQ(s.props[kColour][c], float((0.5 * kClayColour[0] + 0.25 * 1.0) / 0.75));
  EXPECT_DOUBLE_EQ(s.added, 0.25);
  EXPECT_NEAR(total_mass(s), s.initial_mass + s.added, 1e-6);
}

TEST(Stages, RemoveCarvesAtMostWhatIsThere) {
  State s = material_step(Action::Remove, 0.75, {}, 0.5f);
  EXPECT_FLOAT_EQ(s.density[s.grid.index(1, 1, 1)], 0.0f);
  EXPECT_DOUBLE_EQ(s.removed, 0.5);
}

TEST(Stages, PaintChangesColourNotDensity) {
  State s = material_step(Action::Paint, 0.5, {{kColour + 1, 1.0f}}, 1.0f);
  const std::size_t c = s.grid.index(1, 1, 1);
  EXPECT_FLOAT_EQ(s.density[c], 1.0f);
  EXPECT_FLOAT_EQ(s.props[kColour + 1][c], float(kClayColour[1] + 0.5 * (1.0 - kClayColour[1])));
  EXPECT_FLOAT_EQ(s.props[kColour][c], kClayColour[0]);  // red not named: untouched
  EXPECT_FLOAT_EQ(s.props[kColour + 1][s.grid.index(0, 1, 1)], kClayColour[1]);  // outside the tool
}

}  // namespace
}  // namespace vclay::test
