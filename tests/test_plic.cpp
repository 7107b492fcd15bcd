// Layer 1's transport with a surface cell's plane (src/sim/plic.h; docs/model.md, "Transport:
// the surface's plane"): the cube's cut, the plane fitted to a cell, and planes of clay moved by
// transport, along themselves and along their normals.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "sim/plic.h"
#include "sim_support.h"
#include "support.h"

namespace vclay::test {
namespace {

// The volume below m·y = a in the unit cube by a midpoint rule over (y1, y2) of the exact
// column height clamp((a − m1 y1 − m2 y2) / m0, 0, 1), m0 the largest coefficient.
double integrated_cut(double m0, double m1, double m2, double a, int n) {
  double v = 0.0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double y1 = (i + 0.5) / n, y2 = (j + 0.5) / n;
      v += std::clamp((a - m1 * y1 - m2 * y2) / m0, 0.0, 1.0);
    }
  return v / (double(n) * n);
}

TEST(Plic, TheCubesCutIsTheVolumeBelowThePlaneAndItsOffsetInvertsIt) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  double worst = 0.0, worst_inverse = 0.0;
  for (int t = 0; t < 200; ++t) {
    double m[3] = {unit(rng), unit(rng), unit(rng)};
    if (t % 4 == 0) m[1] = 0.0;  // planes along an axis, and along two
    if (t % 8 == 0) m[2] = 0.0;
    std::sort(m, m + 3, [](double x, double y) { return x > y; });
    const double a = unit(rng) * (m[0] + m[1] + m[2]);
    worst = std::max(worst, std::abs(cube_cut(m[0], m[1], m[2], a) - integrated_cut(m[0], m[1], m[2], a, 400)));
    const CubeCut c(m[0], m[1], m[2]);
    const double v = unit(rng);
    worst_inverse = std::max(worst_inverse, std::abs(c.volume(c.offset(v)) - v));
  }
  std::printf("cube cut: largest difference from the integral %.2e, offset's round trip %.2e\n", worst, worst_inverse);
  EXPECT_LT(worst, 2e-4);  // the floor on m: a plane within 10⁻⁴ rad of an axis is taken as tilted by that
  EXPECT_LT(worst_inverse, 1e-9);
  // the known values: a plane along an axis, and the diagonal plane through the centre
  EXPECT_NEAR(cube_cut(1.0, 0.0, 0.0, 0.3), 0.3, 1e-3);
  EXPECT_NEAR(cube_cut(1.0, 1.0, 1.0, 1.5), 0.5, 1e-12);
  EXPECT_NEAR(cube_cut(1.0, 1.0, 1.0, 1.0), 1.0 / 6.0, 1e-12);
}

// A grid whose cells hold the exact cover of the half-space n·x ≤ c (x in cells, cell (i, j, k)
// spanning [i, i + 1] × …), as plic.h's box_cut gives it.
State plane_state(const GridSpec& g, glm::dvec3 n, double c) {
  State s = make_state(g);
  n = glm::normalize(n);
  for (int k = 0; k < g.size.z; ++k)
    for (int j = 0; j < g.size.y; ++j)
      for (int i = 0; i < g.size.x; ++i) {
        const double nn[3] = {n.x, n.y, n.z}, lo[3] = {0.0, 0.0, 0.0}, h[3] = {1.0, 1.0, 1.0};
        s.density[g.index(i, j, k)] = float(box_cut(nn, c - glm::dot(n, glm::dvec3(i, j, k)), lo, h));
      }
  return s;
}

// The largest difference between s and the cover of n·x ≤ c over the cells at least `margin`
// from the grid's walls (the walls stop the flow: their cells pile up or drain).
double off_plane(const State& s, glm::dvec3 n, double c, int margin) {
  const GridSpec& g = s.grid;
  const State want = plane_state(g, n, c);
  double worst = 0.0;
  for (int k = margin; k < g.size.z - margin; ++k)
    for (int j = margin; j < g.size.y - margin; ++j)
      for (int i = margin; i < g.size.x - margin; ++i) {
        const std::size_t x = g.index(i, j, k);
        worst = std::max(worst, std::abs(double(s.density[x]) - double(want.density[x])));
      }
  return worst;
}

// n·x ≤ c moved by `steps` transports of the uniform displacement u; the largest difference
// from the cover of the plane moved by steps·u.
double moved_plane(const Params& p, glm::dvec3 n, double c, glm::dvec3 u, int steps) {
  GridSpec g;
  g.size = {24, 24, 24};
  State s = plane_state(g, n, c);
  Workspace w;
  for (int t = 0; t < steps; ++t) {
    ready(s, w);
    w.prepare_layer1(s);
    for (std::size_t x = 0; x < g.cells(); ++x) {
      w.layer1.disp[x] = glm::vec3(u);
      w.layer1.reached[x] = 1;
    }
    transport(p, s, w);
  }
  return off_plane(s, n, c + steps * glm::dot(glm::normalize(n), u), 7);
}

// A plane of clay sliding along itself (the sides of a carried or stretched piece) keeps its
// cells: along one axis the slab a cell gives through a face is the slab its upwind neighbour
// gives it. What is left here (0.057) is the corner the faces miss when the displacement crosses
// two axes at once (x, then y, then z in turn would leave 0.015, docs/model.md) and Youngs'
// normal. The superbee face value reshapes each row's ramp, by its own sub-cell offset (0.135).
TEST(Plic, APlaneSlidingAlongItselfKeepsItsCells) {
  const glm::dvec3 n(1.0, 2.0, 3.0);
  const glm::dvec3 along = 0.3 * glm::normalize(glm::cross(n, glm::dvec3(0.0, 0.0, 1.0)));  // in the plane
  Params plic, superbee;
  superbee.plic_transport = false;
  const double with = moved_plane(plic, n, 20.0, along, 10), without = moved_plane(superbee, n, 20.0, along, 10);
  std::printf("a plane slid 3 cells along itself: largest cell error %.4f with its plane, %.4f with superbee\n", with, without);
  EXPECT_LT(with, 0.07);
  EXPECT_GT(without, 2.0 * with);
}

// Moved along an axis, a plane of any direction arrives where it should: the slab a surface
// cell gives is the part of it that crosses the face.
TEST(Plic, APlaneMovedAlongAnAxisArrivesWhereItShould) {
  Params plic, superbee;
  superbee.plic_transport = false;
  for (const glm::dvec3 n : {glm::dvec3(1.0, 0.0, 0.0), glm::dvec3(1.0, 1.0, 0.0), glm::dvec3(2.0, 1.0, 1.0), glm::dvec3(1.0, 1.0, 1.0)}) {
    const double c = 12.0 * (n.x + n.y + n.z) / glm::length(n) + 0.3;  // near the grid's middle, off the cells
    const double with = moved_plane(plic, n, c, glm::dvec3(0.25, 0.0, 0.0), 8), without = moved_plane(superbee, n, c, glm::dvec3(0.25, 0.0, 0.0), 8);
    std::printf("plane (%g, %g, %g) moved 2 cells along x: largest cell error %.4f with its plane, %.4f with superbee\n", n.x, n.y, n.z,
                with, without);
    EXPECT_LT(with, 0.03);
    EXPECT_GT(without, 2.0 * with);
  }
}

}  // namespace
}  // namespace vclay::test
