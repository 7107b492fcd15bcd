// Layer 3's surface smoothing (src/sim/smooth.cpp), driven directly: a bump on a coverage slab,
// with every cell marked as worked (as a tool's stroke marks the cells it moves).
#include <gtest/gtest.h>
#include <algorithm>
#include <cmath>

#include "sim_support.h"
#include "support.h"
#include "vclay/measure.h"
#include "vclay/surface.h"

namespace vclay::test {
namespace {

// A 40×40×16 grid: a slab whose surface is the plane z = 8.3, with a hemispherical bump of
// radius 2.5 on it at (20, 20), by coverage (clamp(½ − sdf, 0, 1)); the bump is painted red.
// (The slab meets the grid's walls, which the blur reads as empty: its edges there are rounded
// like any convex edge, so the far column below is 11 cells from them.)
State bumpy_slab() {
  GridSpec g;
  g.size = {40, 40, 16};
  State s = make_state(g);
  for (int k = 0; k < g.size.z; ++k)
    for (int j = 0; j < g.size.y; ++j)
      for (int i = 0; i < g.size.x; ++i) {
        const glm::dvec3 x = g.centre(i, j, k);
        const double plane = x.z - 8.3;
        const double bump = glm::length(x - glm::dvec3(20.0, 20.0, 8.3)) - 2.5;
        const double sdf = std::min(plane, bump);
        const std::size_t c = g.index(i, j, k);
        s.density[c] = float(std::clamp(0.5 - sdf, 0.0, 1.0));
        s.props[kColour][c] = bump < plane ? 1.0f : 0.0f;
      }
  s.initial_mass = total_mass(s);
  return s;
}

// The height of the ½ surface above cell column (i, j): the column's clay.
double height(const State& s, int i, int j) {
  double h = 0.0;
  for (int k = 0; k < s.grid.size.z; ++k) h += s.density[s.grid.index(i, j, k)];
  return h;
}

// Mark every cell as worked in the sub-step that begin_work_record opened.
void work_everywhere(const State& s, Workspace& w) {
  for (std::size_t c = 0; c < s.grid.cells(); ++c) w.smooth.stamp[c] = w.smooth.epoch;
  std::fill(w.smooth.block.begin(), w.smooth.block.end(), std::uint8_t(1));
}

TEST(Smooth, ABumpSinksIntoItsSurroundingsWithMassAndColourKept) {
  State s = bumpy_slab();
  const double mass = total_mass(s), red = property_mass(s)[kColour];
  const double top0 = height(s, 19, 19), flat0 = height(s, 29, 19);
  const double rough0 = surface_roughness(s);
  Workspace w;
  ready(s, w);
  Params p;  // λ = 0.2
  for (int n = 0; n < 60; ++n) {
    begin_work_record(p, true, w);
    work_everywhere(s, w);
    smooth_surface(p, s, w);
  }
  const double top1 = height(s, 19, 19), flat1 = height(s, 29, 19), rough1 = surface_roughness(s);
  std::printf("bump top %.3f → %.3f cells above the slab, far column %.3f → %.3f, roughness %.2f° → %.2f°\n",
              top0 - flat0, top1 - flat1, flat0, flat1, rough0, rough1);
  // it sinks, slowly: a feature five cells wide is the sculptor's, not the grid's roughness
  EXPECT_LT(top1 - flat1, 0.85 * (top0 - flat0)) << "the bump sinks";
  EXPECT_GT(top1 - flat1, 0.5 * (top0 - flat0)) << "the bump is kept";
  EXPECT_LT(rough1, rough0) << "the surface is smoother";
  EXPECT_NEAR(flat1, flat0, 0.02) << "the plane far from the bump stays where it was";
  EXPECT_NEAR(total_mass(s), mass, 1e-5 * mass);
  EXPECT_NEAR(property_mass(s)[kColour], red, 1e-4 * red);  // eq. 4: the colour travels with its clay
  for (std::size_t c = 0; c < s.grid.cells(); ++c) {
    ASSERT_GE(s.density[c], 0.0f);
    ASSERT_LE(s.density[c], 1.0f);
    ASSERT_GE(s.props[kColour][c], 0.0f);
    ASSERT_LE(s.props[kColour][c], 1.0f + 1e-6f);
  }
}

// Clay that no stage of the sub-step worked is left exactly as it is, and so is any clay when
// the step has no working tool (begin_work_record(…, false, …): nothing is stamped).
TEST(Smooth, UnworkedClayIsLeftAsItIs) {
  State s = bumpy_slab();
  const std::vector<float> before = s.density;
  Workspace w;
  ready(s, w);
  Params p;
  begin_work_record(p, true, w);
  EXPECT_FALSE(smooth_surface(p, s, w));
  EXPECT_EQ(s.density, before);
  begin_work_record(p, false, w);
  EXPECT_FALSE(w.smooth.record);
}

// λ = 0 is the paper's layer 3: nothing moves even where everything was worked.
TEST(Smooth, ZeroSmoothingIsThePapersLayer3) {
  State s = bumpy_slab();
  const std::vector<float> before = s.density;
  Workspace w;
  ready(s, w);
  Params p;
  p.smoothing = 0.0;
  begin_work_record(p, true, w);
  work_everywhere(s, w);
  EXPECT_FALSE(smooth_surface(p, s, w));
  EXPECT_EQ(s.density, before);
}

}  // namespace
}  // namespace vclay::test
