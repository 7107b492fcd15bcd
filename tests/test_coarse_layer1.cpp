// Layer 1 on a grid twice as coarse (src/sim/coarse_layer1.cpp; docs/model.md, "Layer 1 on a
// coarse grid"): its displacement against full resolution's, where they must agree and where
// they may not, and its thin tools.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "sim_support.h"
#include "support.h"

namespace vclay::test {
namespace {

// A dry ball of radius r at c in an n³ grid (coverage densities).
State ball(int n, glm::dvec3 c, double r) {
  State s = make_state(GridSpec{{n, n, n}, 1.0});
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        s.density[s.grid.index(i, j, k)] = float(std::clamp(0.5 - (glm::length(s.grid.centre(i, j, k) - c) - r), 0.0, 1.0));
  return s;
}

struct Field {
  std::vector<glm::vec3> disp;
  std::vector<std::uint8_t> reached;
};

Field layer1_at(const State& st, const std::vector<Tool>& tools, bool coarse) {
  State s = st;
  const SubStep sub = grabbers_of(tools);
  Workspace w;
  ready(s, w);
  if (coarse) {
    // (the coarse mix alone, without Params::incompressible's projection: tested below)
    Params p;
    p.incompressible = false;
    coarse_pseudo_distances(p, sub, s, w);
    coarse_displacement_field(p, sub, s, w);
  } else {
    pseudo_distances(Params{}, sub, s, w);
    displacement_field(Params{}, sub, s, w);
  }
  Field f;
  for (std::size_t c = 0; c < s.grid.cells(); ++c) {
    f.disp.push_back(w.layer1.disp[c]);
    f.reached.push_back(w.layer1.reached[c]);
  }
  return f;
}

// One grabbing tool turning and moving: every cell it reaches follows its rigid motion (eq. 6
// with one tool), which is linear in x, so inside the clay (all eight coarse cells around a
// cell reached) the coarse field's trilinear mix gives it exactly, to float rounding. At the
// surface the mix renormalised over the reached coarse cells evaluates the motion at their
// centroid, up to a coarse cell from the cell: off by the motion's change over that distance.
TEST(CoarseLayer1, OneToolsRigidMotionIsExactInsideAndCloseAtTheSurface) {
  const State s = ball(32, {16, 16, 16}, 10);
  Tool t = sphere(4, {key(0, {16, 16, 22}), key(1, {16.3, 16.1, 22})});
  t.path[1].pose.rot = {0, 0, 2.0};  // and a 2° turn about z
  const Field fine = layer1_at(s, {t}, false), coarse = layer1_at(s, {t}, true);
  double inside = 0, surface = 0, largest = 0;
  std::size_t clay = 0, differ = 0;
  for (int k = 1; k < 31; ++k)
    for (int j = 1; j < 31; ++j)
      for (int i = 1; i < 31; ++i) {
        const std::size_t c = s.grid.index(i, j, k);
        if (s.density[c] < 1e-3f) continue;
        ++clay;
        differ += fine.reached[c] != coarse.reached[c];
        // inside: the 4³ cells around it (every coarse cell its mix reads) hold clay
        bool deep = true;
        for (int dk = -2; dk <= 2 && deep; ++dk)
          for (int dj = -2; dj <= 2 && deep; ++dj)
            for (int di = -2; di <= 2 && deep; ++di)
              deep = s.grid.inside(i + di, j + dj, k + dk) && s.density[s.grid.index(i + di, j + dj, k + dk)] > 0.0f;
        const double e = glm::length(fine.disp[c] - coarse.disp[c]);
        (deep ? inside : surface) = std::max(deep ? inside : surface, e);
        largest = std::max(largest, double(glm::length(fine.disp[c])));
      }
  std::printf("one tool: %zu clay cells, %zu reached differently; displacement up to %.3f cells, coarse − fine at most "
              "%.2g inside, %.3f at the surface\n", clay, differ, largest, inside, surface);
  EXPECT_EQ(differ, 0u);
  EXPECT_GT(largest, 0.3);
  EXPECT_LT(inside, 1e-5);
  // the turn's part of the motion changes by 2° · 2 cells ≈ 0.07 cells over a coarse cell
  EXPECT_LT(surface, 0.05);
}

// Two tools on a bar, one moving and one held: the weights of eq. 2 vary along the bar over
// the distance between the tools, so the coarse field follows the fine one to a small part of
// the motion (the coarse pseudo-distances are within a coarse cell of the fine ones).
TEST(CoarseLayer1, TwoToolsFollowEquation2ToWithinACoarseCell) {
  State s = make_state(GridSpec{{48, 16, 16}, 1.0});
  for (int k = 4; k < 12; ++k)
    for (int j = 4; j < 12; ++j)
      for (int i = 2; i < 46; ++i) s.density[s.grid.index(i, j, k)] = 1.0f;
  const Tool moving = sphere(3, {key(0, {5, 8, 8}), key(1, {5, 8.4, 8})}), held = sphere(3, {key(0, {43, 8, 8})});
  const Field fine = layer1_at(s, {moving, held}, false), coarse = layer1_at(s, {moving, held}, true);
  double worst = 0;
  for (int i = 2; i < 46; ++i) {
    const std::size_t c = s.grid.index(i, 8, 8);
    worst = std::max(worst, double(std::abs(fine.disp[c].y - coarse.disp[c].y)));
  }
  std::printf("two tools on a bar: |Δδ_y| along its axis at most %.4f of a motion of 0.4 cells\n", worst);
  EXPECT_LT(worst, 0.1 * 0.4);
  // the ends: each tool's own cells move with it alone
  EXPECT_NEAR(coarse.disp[s.grid.index(5, 8, 8)].y, 0.4, 1e-6);
  EXPECT_NEAR(coarse.disp[s.grid.index(43, 8, 8)].y, 0.0, 1e-6);
}

// A capsule thinner than a coarse cell (radius 0.6 cells, as a finger's bone at a small
// piece's size) whose axis passes between the coarse cells' centres covers none of them: it
// owns the coarse cells holding its own cells, and still carries its clay.
TEST(CoarseLayer1, AToolThinnerThanACoarseCellStillCarriesItsClay) {
  const State s = ball(32, {16, 16, 16}, 10);
  Tool t;
  t.shape.kind = ShapeKind::Capsule;
  t.shape.radius = 0.6;
  t.shape.half_length = 3;
  t.grab = true;
  // the axis along x through cells' centres (y = 16.5, z = 24.5); the coarse cells' centres lie
  // at odd coordinates, 0.71 cells from it
  t.path = {key(0, {16, 16.5, 24.5}), key(1, {16, 16.8, 24.5})};
  const Field coarse = layer1_at(s, {t}, true);
  std::size_t moved = 0, clay = 0;
  for (std::size_t c = 0; c < s.grid.cells(); ++c) {
    if (s.density[c] < 1e-3f) continue;
    ++clay;
    moved += std::abs(coarse.disp[c].y - 0.3f) < 1e-4f;
  }
  std::printf("a thin tool: %zu of %zu clay cells carried by its 0.3 cells\n", moved, clay);
  EXPECT_EQ(moved, clay);  // one tool: all the clay it reaches follows it
}


// Params::incompressible (docs/model.md, "Incompressible layer 1"): a grabbing sphere pulls the
// top of a ball up while a base holds its bottom. Layer 1's displacement stretches the clay, and
// transport leaves it diluted inside (ρ < 1 deep in the ball, where layer 2's dilation, drawing
// only down the gradient of ρ̃, reaches it slowly). Made divergence-free, the displacement thins
// the ball instead, and its inside stays nearly full (what is left is next to the tool, whose
// neighbouring coarse cells are walls that move with δ alone).
TEST(CoarseLayer1, AnIncompressibleLayer1KeepsStretchedClayFull) {
  struct Out {
    double lowest, mean, volume, mass;
  };
  auto pull = [](bool incompressible) {
    State s = ball(48, {24, 24, 18}, 13);
    Tool base;
    base.shape.kind = ShapeKind::Box;
    base.shape.half = {24, 24, 3};
    base.grab = true;
    base.path = {key(0, {24, 24, 2})};
    Tool hand = sphere(4, {key(0, {24, 24, 33}), key(60, {24, 24, 42})});
    Params p;
    p.incompressible = incompressible;
    Engine e(std::move(s), p, {base, hand});
    for (int n = 0; n < 60; ++n) e.step();
    const State& f = e.clay();
    const GridSpec& g = f.grid;
    // the inside: clay whose cells within two cells (along each axis) are all inside the surface
    Out o{2.0, 0.0, 0.0, 0.0};
    std::size_t inside = 0;
    for (int k = 2; k + 2 < g.size.z; ++k)
      for (int j = 2; j + 2 < g.size.y; ++j)
        for (int i = 2; i + 2 < g.size.x; ++i) {
          const float rho = f.density[g.index(i, j, k)];
          o.mass += rho;
          o.volume += rho >= 0.5f;
          bool deep = true;
          for (int d = -2; d <= 2 && deep; ++d)
            deep = f.density[g.index(i + d, j, k)] >= 0.5f && f.density[g.index(i, j + d, k)] >= 0.5f && f.density[g.index(i, j, k + d)] >= 0.5f;
          if (!deep) continue;
          ++inside;
          o.lowest = std::min(o.lowest, double(rho));
          o.mean += rho;
        }
    o.mean /= double(std::max<std::size_t>(inside, 1));
    return o;
  };
  const Out off = pull(false), on = pull(true);
  for (const auto& [name, o] : {std::pair{"as transported", off}, std::pair{"incompressible", on}})
    std::printf("%-14s inside: lowest ρ %.4f, mean %.5f; cells ρ ≥ ½ %.0f for a mass of %.1f (%+.2f %%)\n", name, o.lowest, o.mean, o.volume,
                o.mass, 100.0 * (o.volume / o.mass - 1.0));
  // measured (session 23, transport by the surface's plane): as transported lowest 0.947, mean
  // 0.9971; incompressible 0.983, 0.9987 (session 20, superbee: 0.946, 0.9940; 0.983, 0.9987)
  EXPECT_LT(off.lowest, 0.96);  // the dilution this option removes
  EXPECT_GE(on.lowest, 0.98);
  EXPECT_GT(on.mean, 0.998);
  EXPECT_GT(on.mean, off.mean);
  EXPECT_NEAR(on.volume / on.mass, 1.0, 0.005);
}

}  // namespace
}  // namespace vclay::test
