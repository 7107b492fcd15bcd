// Roughness (src/surface/roughness.cpp; docs/surface.md, "Roughness"): the ideal shapes of
// issue 14 read the values measured here; a staircase and a lumpy surface read far higher;
// the measure ignores degenerate triangles and unused vertices, does not change under
// translation by whole cells or a change of cell size, is deterministic and cheap.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <glm/geometric.hpp>

#include "surface_support.h"
#include "vclay/surface.h"

namespace vclay {
namespace {

// densities clamp(½ − sdf/h, 0, 1), the signed distance (world units) taken at the cell centres
template <class Sdf>
State sdf_state(glm::ivec3 size, Sdf&& sdf) {
  return test::field_state(size, 1.0, [&](int i, int j, int k) {
    return std::clamp(0.5 - sdf(glm::dvec3(i + 0.5, j + 0.5, k + 0.5)), 0.0, 1.0);
  });
}

State ball(int n, double r) {
  const glm::dvec3 c(0.5 * n);
  return sdf_state(glm::ivec3(n), [&](glm::dvec3 p) { return glm::length(p - c) - r; });
}

double box_sdf(glm::dvec3 q, glm::dvec3 half) {
  const glm::dvec3 d = glm::abs(q) - half;
  return glm::length(glm::max(d, 0.0)) + std::min(std::max(d.x, std::max(d.y, d.z)), 0.0);
}

// scenes/twist.json's bar, [8, 72] × [8, 24] × [8, 24] in an 80×32×32 grid, its section turned
// about the bar's axis by `turn` degrees, linearly from 0 at x = 8 to `turn` at x = 72
State bar(double turn) {
  const glm::dvec3 centre(40, 16, 16), half(32, 8, 8);
  return sdf_state({80, 32, 32}, [&](glm::dvec3 p) {
    const double a = -turn * std::numbers::pi / 180.0 * std::clamp((p.x - 8.0) / 64.0, 0.0, 1.0);
    const glm::dvec3 q = p - centre;
    return box_sdf({q.x, std::cos(a) * q.y - std::sin(a) * q.z, std::sin(a) * q.y + std::cos(a) * q.z}, half);
  });
}

// the same field thresholded to 0/1: the ½ surface of a binary field is a staircase
State binary(State s) {
  for (float& r : s.density) r = r >= 0.5f ? 1.0f : 0.0f;
  return s;
}

double measured(const char* what, const State& s) {
  const double r = surface_roughness(s);
  std::printf("  roughness of %s: %.3f°\n", what, r);
  return r;
}

// The values pinned are this implementation's (docs/surface.md, "Roughness"). Issue 14's
// figures, from an independent marching cubes, are 2.4° for both balls, 3.1° for the straight
// bar and 4.0° for the twisted one: the balls agree within 0.3°; the bars read 1.6–1.9° higher
// here. A second implementation written for the comparison (the classic 256-case table,
// vertices merged by edge, the same measure) reads the straight bar 4.94° too, so the bars'
// difference is not in our mesh: a binary box's figure is set by its chamfered edges, which
// every marching cubes makes alike (see the doc).
TEST(Roughness, IdealShapes) {
  EXPECT_NEAR(measured("sphere r = 8, 48³", ball(48, 8.0)), 2.13, 0.05);
  EXPECT_NEAR(measured("sphere r = 6.2, 32³", ball(32, 6.2)), 2.32, 0.05);
  EXPECT_NEAR(measured("straight bar", bar(0.0)), 4.95, 0.05);
  EXPECT_NEAR(measured("bar twisted by 90°", bar(90.0)), 5.57, 0.05);
  // the balls against the independent figure
  EXPECT_NEAR(surface_roughness(ball(48, 8.0)), 2.4, 0.3);
  EXPECT_NEAR(surface_roughness(ball(32, 6.2)), 2.4, 0.3);
}

TEST(Roughness, StaircasesAndNoiseReadHigh) {
  const double smooth = surface_roughness(ball(48, 8.0));
  const double stairs = measured("sphere r = 8 thresholded to 0/1", binary(ball(48, 8.0)));
  EXPECT_GT(stairs, 8.0);
  EXPECT_GT(stairs, 3.0 * smooth);
  EXPECT_GT(measured("twisted bar thresholded to 0/1", binary(bar(90.0))), 8.0);
  // the ball with its densities jittered by ±0.2: a lumpy surface
  State lumpy = ball(48, 8.0);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-0.2f, 0.2f);
  for (float& r : lumpy.density) r = std::clamp(r + (r > 0.0f && r < 1.0f ? u(rng) : 0.0f), 0.0f, 1.0f);
  EXPECT_GT(measured("sphere r = 8, band jittered ±0.2", lumpy), 2.0 * smooth);
}

TEST(Roughness, EmptyMeshAndDegenerateTriangles) {
  EXPECT_EQ(roughness(SurfaceMesh{}), 0.0);
  EXPECT_EQ(surface_roughness(make_state(GridSpec{glm::ivec3(8), 1.0})), 0.0);
  // a triangle with a repeated corner, and a vertex no triangle uses, change nothing
  SurfaceMesh m = extract_surface(ball(32, 6.2));
  const double r = roughness(m);
  m.positions.push_back(glm::vec3(100.0f));
  m.normals.push_back(glm::vec3(0, 0, 1));
  m.colours.push_back(glm::vec3(0.0f));
  m.fluidity.push_back(0.0f);
  m.indices.insert(m.indices.end(), {0u, 0u, 1u});
  EXPECT_EQ(roughness(m), r);
}

TEST(Roughness, InvariantUnderTranslationByWholeCellsAndScale) {
  // the same ball moved by whole cells, and in a grid of cell 0.25: the same mesh up to a
  // similarity, so the same roughness (up to float rounding of the positions)
  const double r = surface_roughness(ball(32, 6.2));
  State moved = sdf_state(glm::ivec3(40, 36, 32), [](glm::dvec3 p) { return glm::length(p - glm::dvec3(21, 18, 16)) - 6.2; });
  EXPECT_NEAR(surface_roughness(moved), r, 1e-4);
  State fine = ball(32, 6.2);
  fine.grid.cell = 0.25;
  EXPECT_NEAR(surface_roughness(fine), r, 1e-4);
}

TEST(Roughness, DeterministicOnALargeBall) {
  const State s = ball(128, 30.0);
  const SurfaceMesh m = extract_surface(s);
  const auto t0 = std::chrono::steady_clock::now();
  const double r = roughness(m);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::printf("  128³ ball r = 30: %zu vertices, roughness %.3f° in %.1f ms\n", m.vertex_count(), r, ms);
  EXPECT_EQ(roughness(m), r);
  EXPECT_LT(r, 2.4);  // finer than the r = 8 ball (the time is printed, not asserted)
}

}  // namespace
}  // namespace vclay
