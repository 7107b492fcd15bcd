// Layer 3's surface smoothing (src/sim/smooth.cpp), driven directly: a bump on a coverage slab,
// with every cell marked as worked (as a tool's stroke marks the cells it moves).
#include <gtest/gtest.h>
#include <algorithm>
#include <cmath>
#include <random>

#include "sim/layer2.h"
#include "sim/plane_profile.h"
#include "sim_support.h"
#include "support.h"
#include "vclay/measure.h"
#include "vclay/surface.h"

namespace vclay::test {
namespace {

// A 56×56×16 grid: a slab whose surface is the plane z = 8.3, with a hemispherical bump of
// radius 2.5 on it at (28, 28), by coverage (clamp(½ − sdf, 0, 1)); the bump is painted red.
// (The slab meets the grid's walls, which the blur reads as empty: its edges there are rounded
// like any convex edge, and the smoothing works them within about 8 cells, so the far column
// below is 13 cells from them. As the bump sinks, its foot draws clay from the plane within
// about 10 cells of its centre, a dip of at most 0.05 cells: the far column is 14 cells out.)
State bumpy_slab() {
  GridSpec g;
  g.size = {56, 56, 16};
  State s = make_state(g);
  for (int k = 0; k < g.size.z; ++k)
    for (int j = 0; j < g.size.y; ++j)
      for (int i = 0; i < g.size.x; ++i) {
        const glm::dvec3 x = g.centre(i, j, k);
        const double plane = x.z - 8.3;
        const double bump = glm::length(x - glm::dvec3(28.0, 28.0, 8.3)) - 2.5;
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
  const double top0 = height(s, 27, 27), flat0 = height(s, 42, 27);
  const double rough0 = surface_roughness(s);
  Workspace w;
  ready(s, w);
  Params p;  // λ = 0.1
  for (int n = 0; n < 60; ++n) {
    begin_work_record(p, true, w);
    work_everywhere(s, w);
    smooth_surface(p, s, w);
  }
  const double top1 = height(s, 27, 27), flat1 = height(s, 42, 27), rough1 = surface_roughness(s);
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

// The table inverts the blurred coverage of a plane: for random directions and offsets d in
// [−0.7, 0.7] cells, the blur's value G(n, d) (summed over every tap) comes back as the coverage
// clamp(½ − d, 0, 1), for the default σ = 1 and for σ = 0.7 and 2.
TEST(PlaneProfile, InvertsTheBlurredCoverageOfAnyPlane) {
  std::mt19937 rng(11);
  std::normal_distribution<double> nd(0.0, 1.0);
  std::uniform_real_distribution<double> ud(-0.7, 0.7);
  for (double sigma : {1.0, 0.7, 2.0}) {
    const PlaneProfile prof(sigma);
    double worst = 0.0;
    for (int n = 0; n < 400; ++n) {
      const double dir[3] = {nd(rng), nd(rng), nd(rng)};
      const double d = ud(rng);
      const double rb = PlaneProfile::blurred_coverage(sigma, dir, d);
      worst = std::max(worst, std::fabs(prof.target(rb, dir) - std::clamp(0.5 - d, 0.0, 1.0)));
    }
    std::printf("σ = %.1f: largest error %.4f\n", sigma, worst);
    EXPECT_LT(worst, 0.005) << "σ = " << sigma;
  }
}

// Coverage planes in eight directions, each at nine sub-cell offsets, blurred by the engine's
// blur: every band cell's target t, read from ρ̃ and the central-difference ∇ρ̃ as the smoothing
// reads them, is the density the cell holds (within 0.006), so the smoothing moves no clay on a
// plane wherever it lies between cell centres. The linear estimate ½ + (ρ̃ − ½)/|∇ρ̃| the smoothing
// used before is off by 0.06–0.1 (printed): as a sphere's surface passes through the cells
// around a pole, that error made the smoothing carry clay from ring to ring.
TEST(Smooth, APlaneAtAnyOffsetIsItsOwnProfile) {
  GridSpec g;
  g.size = {32, 32, 32};
  Params p;
  const PlaneProfile prof(p.dilation_sigma);
  const double dirs[][3] = {{1, 0, 0}, {0, 1, 0.3}, {1, 1, 0}, {1, 1, 1}, {1, 0.3, 0.1}, {0.2, 1, 0.5}, {0.7, -0.2, 0.05}, {-1, 0.9, 0.05}};
  for (const auto& dv : dirs) {
    const glm::dvec3 n = glm::normalize(glm::dvec3(dv[0], dv[1], dv[2]));
    double worst = 0.0, linear = 0.0;
    for (int q = 0; q < 9; ++q) {
      State s = make_state(g);
      const double off = glm::dot(n, glm::dvec3(16.0)) + q / 9.0;
      for (int k = 0; k < g.size.z; ++k)
        for (int j = 0; j < g.size.y; ++j)
          for (int i = 0; i < g.size.x; ++i)
            s.density[g.index(i, j, k)] = float(std::clamp(0.5 - (glm::dot(n, g.centre(i, j, k)) - off), 0.0, 1.0));
      Workspace w;
      ready(s, w);
      w.blocks.active.flag.assign(g.block_count(), 1);
      rebuild_active(g, w);
      blur_density(p, s, w);
      for (int k = 8; k < 24; ++k)
        for (int j = 8; j < 24; ++j)
          for (int i = 8; i < 24; ++i) {
            const std::size_t c = g.index(i, j, k);
            const double rb = w.blur.density[c];
            if (!(rb > 0.01 && rb < 0.99)) continue;
            const double grad[3] = {0.5 * (w.blur.density[g.index(i + 1, j, k)] - w.blur.density[g.index(i - 1, j, k)]),
                                    0.5 * (w.blur.density[g.index(i, j + 1, k)] - w.blur.density[g.index(i, j - 1, k)]),
                                    0.5 * (w.blur.density[g.index(i, j, k + 1)] - w.blur.density[g.index(i, j, k - 1)])};
            const double rho = s.density[c];
            const double t = prof.target(rb, grad);
            if (!((rho > 0.0 && rho < 1.0) || (t > 0.0 && t < 1.0))) continue;
            worst = std::max(worst, std::fabs(rho - t));
            const double gn = std::sqrt(grad[0] * grad[0] + grad[1] * grad[1] + grad[2] * grad[2]);
            linear = std::max(linear, std::fabs(rho - std::clamp(0.5 + (rb - 0.5) / std::max(gn, 0.25), 0.0, 1.0)));
          }
    }
    std::printf("plane (%.2f, %.2f, %.2f): largest |ρ − t| %.4f (linear estimate %.4f)\n", n.x, n.y, n.z, worst, linear);
    EXPECT_LT(worst, 0.006);
  }
}

}  // namespace
}  // namespace vclay::test
