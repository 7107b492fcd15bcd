// Layer 1's pseudo-distance (src/sim/pseudo_distance.cpp, eq. 3 and 5), on tiny grids with exact values.
#include <gtest/gtest.h>
#include <cmath>
#include <cstring>
#include <queue>
#include <random>

#include "sim_support.h"
#include "support.h"

namespace vclay::test {
namespace {

TEST(PseudoDistance, PseudoDistanceGrowsWithFluidityAndThinness) {
  GridSpec g;
  g.size = {8, 1, 1};
  State s = make_state(g);
  for (int i = 0; i < 8; ++i) s.density[i] = 1.0f;
  s.density[5] = 0.5f;              // thin cell: costs 2
  s.props[kFluidity][6] = 0.75f;    // wet cell: costs 4
  Tool t;
  t.shape.kind = ShapeKind::Box;
  t.shape.half = {0.5, 0.5, 0.5};
  t.path = {key(0, {0.5, 0.5, 0.5}), key(1, {1.5, 0.5, 0.5})};
  std::vector<Tool> tools = {t};
  Workspace w;
  ready(s, w);
  const SubStep sub = grabbers_of(tools);
  pseudo_distances(Params{}, sub, s, w);
  const float expected[8] = {0, 1, 2, 3, 4, 6, 10, 11};
  for (int i = 0; i < 8; ++i) EXPECT_FLOAT_EQ(w.layer1.dist[0][i], expected[i]) << "cell " << i;
}

// The bucket queue gives Dijkstra's distances bit for bit: random densities and fluidities
// (some very wet cells make steps long enough for the far heap), three grabbing tools. The
// oracle is a plain Dijkstra with a binary heap over the whole grid, written here from
// MODEL.md's eq. 3 and 5 (cost ℓ / ((1 − f)·min(ρ, 1)), ℓ into another tool's cells, never
// through them), with the engine's float arithmetic.
TEST(PseudoDistance, BucketQueueEqualsDijkstra) {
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
  std::vector<Tool> tools(3);
  const glm::dvec3 at[3] = {{4, 4, 4}, {19, 15, 9}, {10, 16, 14}};
  for (int t = 0; t < 3; ++t) {
    tools[t].shape.kind = ShapeKind::Sphere;
    tools[t].shape.radius = 2.0;
    tools[t].grab = true;
    tools[t].path = {key(0, at[t]), key(1, at[t] + glm::dvec3(0.3, 0, 0))};
  }
  const SubStep sub = grabbers_of(tools);
  Workspace w;
  ready(s, w);
  pseudo_distances(Params{}, sub, s, w);
  const std::vector<std::vector<float>> fast(w.layer1.dist.begin(), w.layer1.dist.begin() + 3);
  // the oracle's tool cells: coverage ≥ ½ at the start pose
  std::vector<unsigned> owner(g.cells(), 0);  // bit t: a cell of tool t
  for (int t = 0; t < 3; ++t)
    for (int k = 0; k < g.size.z; ++k)
      for (int j = 0; j < g.size.y; ++j)
        for (int i = 0; i < g.size.x; ++i)
          if (coverage(tools[t], sub.grabbers[t].start, g.centre(i, j, k), g.cell) >= 0.5) owner[g.index(i, j, k)] |= 1u << t;
  std::size_t finite = 0, far = 0;
  for (int t = 0; t < 3; ++t) {
    std::vector<float> d(g.cells(), kInf);
    using Entry = std::pair<float, std::size_t>;
    std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> heap;
    auto own = [&](std::size_t c) { return ((owner[c] >> t) & 1u) != 0; };
    for (std::size_t c = 0; c < g.cells(); ++c)
      if (own(c)) { d[c] = 0.0f; heap.push({0.0f, c}); }
    while (!heap.empty()) {
      const auto [du, u] = heap.top();
      heap.pop();
      if (du > d[u]) continue;
      const int i = int(u % std::size_t(g.size.x)), j = int(u / std::size_t(g.size.x) % std::size_t(g.size.y)),
                k = int(u / (std::size_t(g.size.x) * std::size_t(g.size.y)));
      if (owner[u] != 0 && !own(u)) continue;  // another tool's cell: reached, never passed
      for (int dk = -1; dk <= 1; ++dk)
        for (int dj = -1; dj <= 1; ++dj)
          for (int di = -1; di <= 1; ++di) {
            if (!(di || dj || dk) || !g.inside(i + di, j + dj, k + dk)) continue;
            const std::size_t v = g.index(i + di, j + dj, k + dk);
            const double len = std::sqrt(double(di * di + dj * dj + dk * dk));
            float nd;
            if (owner[v] != 0) nd = du + float(len);
            else {
              const float rho = s.density[v], dry = 1.0f - s.props[kFluidity][v];
              if (rho < Params{}.rho_empty || dry <= 0.0f) continue;
              nd = (dry == 1.0f && rho >= 1.0f) ? du + float(len) : du + float(len / (double(dry) * std::min(double(rho), 1.0)));
            }
            if (nd < d[v]) { d[v] = nd; heap.push({nd, v}); }
          }
    }
    ASSERT_EQ(std::memcmp(fast[t].data(), d.data(), d.size() * sizeof(float)), 0) << "tool " << t;
    for (float x : fast[t]) {
      finite += std::isfinite(x);
      far += std::isfinite(x) && x > 1024.0f;
    }
  }
  // the field is worth the comparison: most cells reached, some beyond the bucket window
  EXPECT_GT(finite, 2 * g.cells());
  EXPECT_GT(far, 10u);
}

}  // namespace
}  // namespace vclay::test
