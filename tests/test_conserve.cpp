// Layer 2, volume conservation (src/sim/conserve.cpp), on tiny grids with exact values.
#include <gtest/gtest.h>
#include <algorithm>
#include <cstdio>
#include <random>
#include <glm/geometric.hpp>

#include "sim_support.h"
#include "support.h"

namespace vclay::test {
namespace {

TEST(Conserve, ExcessPoursWithTheIsotropicStencil) {
  GridSpec g;
  g.size = {3, 3, 3};
  State s = make_state(g);
  s.density[g.index(1, 1, 1)] = 1.5f;
  Workspace w;
  ready(s, w);
  Params p;
  p.dilation = false;
  p.projection = false;  // the pour alone (the projection's own tests: Conserve.Projection*)
  p.volume_iterations = 1;
  conserve_volume(p, s, w);
  // 0.5 of excess over 6·14 + 12·3 + 8·1 = 128 weight units
  EXPECT_FLOAT_EQ(s.density[g.index(1, 1, 1)], 1.0f);
  EXPECT_FLOAT_EQ(s.density[g.index(2, 1, 1)], float(0.5 * 14 / 128));
  EXPECT_FLOAT_EQ(s.density[g.index(2, 2, 1)], float(0.5 * 3 / 128));
  EXPECT_FLOAT_EQ(s.density[g.index(2, 2, 2)], float(0.5 * 1 / 128));
}

// Excess within excess_tolerance is settled (docs/model.md, "Layer 2's traces"): a trace
// stays where it is, the same excess above the tolerance pours.
TEST(Conserve, ExcessWithinTheToleranceStaysWhereItIs) {
  Params p;
  p.dilation = false;
  p.projection = false;
  for (double e : {0.5 * p.excess_tolerance, 3.0 * p.excess_tolerance}) {
    GridSpec g;
    g.size = {5, 5, 5};
    State s = make_state(g);
    s.density[g.index(2, 2, 2)] = float(1.0 + e);
    Workspace w;
    ready(s, w);
    const ConserveResult r = conserve_volume(p, s, w);
    const double left = double(s.density[g.index(2, 2, 2)]) - 1.0;
    std::printf("excess %.2g: %d givers, %.3g left in the cell\n", e, int(r.givers), left);
    if (e <= p.excess_tolerance) {
      EXPECT_EQ(r.givers, 0);
      EXPECT_NEAR(left, e, 1e-7);  // float storage of 1 + e
    } else {
      EXPECT_EQ(r.givers, 1);
      EXPECT_LE(left, 1e-7);  // it gives all its excess
      EXPECT_GT(double(s.density[g.index(3, 2, 2)]), 1e-6);  // to its neighbours
    }
  }
}

TEST(Conserve, LayerTwoCountsItsGiversAndDrawers) {
  Params p;
  p.projection = false;  // the pour's and the dilation's cells
  {  // one over-full cell in an empty grid: one giver, one iteration, then nothing left
    GridSpec g;
    g.size = {3, 3, 3};
    State s = make_state(g);
    s.density[g.index(1, 1, 1)] = 1.5f;
    p.dilation = false;
    Workspace w;
    ready(s, w);
    ConserveResult r = conserve_volume(p, s, w);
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
    p.dilation = true;
    p.volume_iterations = 1;
    Workspace w;
    ready(s, w);
    ConserveResult r = conserve_volume(p, s, w);
    EXPECT_EQ(r.iterations, 1);
    EXPECT_EQ(r.givers, 0);
    EXPECT_EQ(r.drawers, 1);
    EXPECT_GT(s.density[g.index(4, 4, 3)], 0.7f);
  }
}

// Layer 2's projection (projection.cpp): 27 units of excess at the centre of a full ball of
// radius 20, 20 cells deep, reach the surface in one sub-step's layer 2 — every cell ends
// within capacity, the mass is exact — where the pour alone, one cell an iteration, leaves
// the middle over-full after its 16 iterations.
// A ball of radius 20 cells centred in a 48³ grid, by coverage (clamp(½ − sdf, 0, 1)), with
// the cube [lo, hi)³ at density ρ inside (none when lo = hi); its initial mass set.
State ball_of_radius_20(int lo = 0, int hi = 0, float rho = 1.0f) {
  GridSpec g;
  g.size = {48, 48, 48};
  State s = make_state(g);
  const glm::dvec3 c(24.0);
  for (int k = 0; k < 48; ++k)
    for (int j = 0; j < 48; ++j)
      for (int i = 0; i < 48; ++i) {
        const bool cube = i >= lo && i < hi && j >= lo && j < hi && k >= lo && k < hi;
        s.density[g.index(i, j, k)] = cube ? rho : float(std::clamp(0.5 - (glm::length(glm::dvec3(i, j, k) + 0.5 - c) - 20.0), 0.0, 1.0));
      }
  double m0 = 0.0;
  for (float v : s.density) m0 += v;
  s.initial_mass = m0;
  return s;
}

TEST(Conserve, ProjectionCarriesDeepExcessToTheSurfaceInOneSubStep) {
  auto run = [](bool projection, double& top, double& drift) {
    State s = ball_of_radius_20(23, 26, 2.0f);
    const double m0 = s.initial_mass;
    Workspace w;
    ready(s, w);
    Params p;
    p.projection = projection;
    conserve_volume(p, s, w);
    top = 0.0;
    double m1 = 0.0;
    for (float v : s.density) {
      top = std::max(top, double(v));
      m1 += v;
    }
    drift = std::abs(m1 - m0) / m0;
  };
  double top, drift;
  run(true, top, drift);
  std::printf("with the projection: largest ρ %.5f, mass drift %.2g\n", top, drift);
  EXPECT_LE(top, 1.0 + 1e-3);
  EXPECT_LE(drift, 1e-6);
  double top_off, drift_off;
  run(false, top_off, drift_off);
  std::printf("the pour alone: largest ρ %.5f\n", top_off);
  EXPECT_GT(top_off, 1.05);
}

// The void's projection (docs/model.md, "The void's projection"): a stretch's deficit 16 cells
// deep in a ball (8³ cells at ρ = ½) is filled in one sub-step from the ball's band, which gives
// way evenly: the surface recedes the same along the axes and the diagonals. The dilation
// alone (one cell an iteration) leaves most of it where it was.
TEST(Conserve, VoidProjectionFillsDeepVoidFromTheSurfaceInOneSubStep) {
  const glm::dvec3 c(24.0);
  const State start = ball_of_radius_20();
  struct Result {
    double deep_deficit = 0.0, drift = 0.0, lowest = 1.0, axis_loss = 0.0, diagonal_loss = 0.0;
  };
  auto run = [&](bool void_projection) {
    State s = ball_of_radius_20(20, 28, 0.5f);
    const GridSpec& g = s.grid;
    const double m0 = s.initial_mass;
    Workspace w;
    ready(s, w);
    Params p;
    p.void_projection = void_projection;
    conserve_volume(p, s, w);
    Result r;
    double m1 = 0.0;
    for (int k = 0; k < 48; ++k)
      for (int j = 0; j < 48; ++j)
        for (int i = 0; i < 48; ++i) {
          const double v = s.density[g.index(i, j, k)];
          m1 += v;
          r.lowest = std::min(r.lowest, v);
          const glm::dvec3 d = glm::dvec3(i, j, k) + 0.5 - c;
          const double rad = glm::length(d);
          if (rad < 16.0) r.deep_deficit += 1.0 - v;
          // the clay the band gave, in cones of 20° about the axes and about the diagonals
          if (rad < 18.0) continue;
          const glm::dvec3 a = glm::abs(d) / rad;
          const double lost = double(start.density[g.index(i, j, k)]) - v;
          if (std::max({a.x, a.y, a.z}) > std::cos(glm::radians(20.0))) r.axis_loss += lost;
          if ((a.x + a.y + a.z) / std::sqrt(3.0) > std::cos(glm::radians(20.0))) r.diagonal_loss += lost;
        }
    r.drift = std::abs(m1 - m0) / m0;
    return r;
  };
  const Result on = run(true), off = run(false);
  std::printf("deficit deeper than 4 cells: %.4f with the void's projection, %.1f the dilation alone (256 at the start); "
              "mass drift %.2g; lowest ρ %.4f; the band gave %.3f in the axes' cones, %.3f in the diagonals'\n",
              on.deep_deficit, off.deep_deficit, on.drift, on.lowest, on.axis_loss, on.diagonal_loss);
  EXPECT_LE(std::abs(on.deep_deficit), 1e-2);  // filled, not over-filled (the solve's residual, 10⁻⁴ a cell)
  EXPECT_GE(off.deep_deficit, 100.0);
  EXPECT_LE(on.drift, 1e-6);
  EXPECT_GE(on.lowest, 0.0);
  // the six axis cones and the eight diagonal ones cover about the same solid angle each
  // (6 × 0.379 and 8 × 0.379 sr): per cone the band gave about the same
  EXPECT_NEAR(on.axis_loss / 6.0, on.diagonal_loss / 8.0, 0.1 * on.axis_loss / 6.0);
}

// The room distance's bit-mask searches give the breadth-first distances of a plain queue
// (their mean: ½ (6-connected + 26-connected)): random clay with holes (cells with room), a
// pressing tool whose core cells (no capacity) the search may not enter, about two thirds of
// the blocks awake, and a grid whose last blocks are partial. A diagonal step may pass the
// corner of a sleeping block between two awake cells.
TEST(Conserve, RoomDistanceEqualsBreadthFirstSearch) {
  GridSpec g;
  g.size = {30, 27, 21};
  State s = make_state(g);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (std::size_t c = 0; c < g.cells(); ++c) s.density[c] = u(rng) < 0.04f ? 0.3f : 1.0f;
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
  Workspace w;
  ready(s, w);
  update_tool_fields(p, sub, s, w);
  w.blocks.active.flag.assign(g.block_count(), 0);
  for (std::size_t b = 0; b < g.block_count(); ++b) w.blocks.active.flag[b] = u(rng) < 0.67f;
  rebuild_active(g, w);
  room_distance(p, s, w);
  // the oracle: a queue, level by level from every cell with room, within the awake blocks,
  // never into cells without capacity; 6- or 26-connected
  auto awake = [&](int i, int j, int k) { return active_at(g, w, i, j, k) != 0; };
  auto search = [&](bool diagonals) {
    std::vector<float> d(g.cells(), kInf);
    std::vector<std::size_t> queue;
    for (int k = 0; k < g.size.z; ++k)
      for (int j = 0; j < g.size.y; ++j)
        for (int i = 0; i < g.size.x; ++i) {
          const std::size_t c = g.index(i, j, k);
          if (awake(i, j, k) && cover_of(w, c) <= 0.0f && 1.0 - double(s.density[c]) > p.excess_tolerance) {
            d[c] = 0.0f;
            queue.push_back(c);
          }
        }
    for (std::size_t head = 0; head < queue.size(); ++head) {
      const std::size_t c = queue[head];
      const int x = int(c % std::size_t(g.size.x)), y = int((c / std::size_t(g.size.x)) % std::size_t(g.size.y)),
                z = int(c / (std::size_t(g.size.x) * g.size.y));
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int order = std::abs(dx) + std::abs(dy) + std::abs(dz);
            if (order == 0 || (order > 1 && !diagonals)) continue;
            if (!g.inside(x + dx, y + dy, z + dz) || !awake(x + dx, y + dy, z + dz)) continue;
            const std::size_t n = g.index(x + dx, y + dy, z + dz);
            if (d[n] != kInf || cover_of(w, n) >= 1.0f) continue;
            d[n] = d[c] + 1.0f;
            queue.push_back(n);
          }
    }
    return d;
  };
  const std::vector<float> d6 = search(false), d26 = search(true);
  std::size_t checked = 0, deep = 0, walled = 0, differ = 0;
  for (int k = 0; k < g.size.z; ++k)
    for (int j = 0; j < g.size.y; ++j)
      for (int i = 0; i < g.size.x; ++i) {
        if (!awake(i, j, k)) continue;
        const std::size_t c = g.index(i, j, k);
        const float want = 0.5f * d6[c] + 0.5f * d26[c];
        ASSERT_EQ(w.room.dist[c], want) << "cell " << i << "," << j << "," << k;
        ++checked;
        deep += want >= 3.0f && want != kInf;
        walled += want == kInf;
        differ += d6[c] != d26[c];
      }
  // the field is worth the comparison: long ways round the holes, cells no way reaches, and
  // the two metrics apart
  EXPECT_GT(checked, g.cells() / 2);
  EXPECT_GT(deep, 100u);
  EXPECT_GT(walled, 20u);
  EXPECT_GT(differ, 1000u);
  std::printf("room distance: %zu cells checked, %zu at 3 or more, %zu walled, %zu where the metrics differ\n", checked, deep,
              walled, differ);
}

struct Difference {
  double max_abs = 0.0;  // largest |ρ − ρ_ref| of any cell
  double l1 = 0.0;       // Σ|ρ − ρ_ref| / mass
  double mass_error = 0.0, mass_error_ref = 0.0;  // relative mass drift of each engine
  double ms = 0.0, ms_ref = 0.0;                   // time in step() of each engine
};

}  // namespace
}  // namespace vclay::test
