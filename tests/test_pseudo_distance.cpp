// Layer 1's pseudo-distance (src/sim/pseudo_distance.cpp, eq. 3 and 5), on tiny grids with exact values.
#include <gtest/gtest.h>
#include <algorithm>
#include <cmath>
#include <cstdio>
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
  for (int i = 0; i < 8; ++i) EXPECT_FLOAT_EQ(w.layer1.distance(1, 0, std::size_t(i)), expected[i]) << "cell " << i;
}

// The labels are Dijkstra's distances bit for bit, for the 2 nearest tools of each group:
// random densities and fluidities (some very wet cells make steps long enough for the far
// heap), 3 and 5 grabbing tools (tool t in group t % 2: with 5, three share one propagation
// and only 2 of them fit a cell, docs/model.md, "Layer 1's nearest tools"). The oracle is a
// plain Dijkstra per tool with a binary heap over the whole grid, written here from MODEL.md's
// eq. 3 and 5 (cost ℓ / ((1 − f)·min(ρ, 1)), ℓ into another tool's cells, never through them),
// with the engine's float arithmetic, and docs/model.md's isotropic scaling: each cell keeps
// its seed's offset (of equal paths the nearest seed, then the smallest magnitudes x, y, z; an
// axis where two such differ in sign only keeps both signs), and its distance is scaled by
// |offset| over the 26-neighbour path length of the offset. At every cell outside the tools
// the engine keeps, per group, the 2 tools nearest by the oracle's path length (then by tool),
// with the oracle's scaled distances; d_ij is the least distance i gives a cell of j (with 5
// tools, i reaches j's cells only from where it is kept: never less than the oracle's).
void expect_labels_equal_dijkstra(int count) {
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
  std::vector<Tool> tools(static_cast<std::size_t>(count));
  const glm::dvec3 at[5] = {{4, 4, 4}, {19, 15, 9}, {10, 16, 14}, {18, 4, 12}, {6, 14, 6}};
  for (int t = 0; t < count; ++t) {
    tools[t].shape.kind = ShapeKind::Sphere;
    tools[t].shape.radius = 2.0;
    tools[t].grab = true;
    tools[t].path = {key(0, at[t]), key(1, at[t] + glm::dvec3(0.3, 0, 0))};
  }
  const SubStep sub = grabbers_of(tools);
  Workspace w;
  ready(s, w);
  pseudo_distances(Params{}, sub, s, w);
  // the oracle's tool cells: coverage ≥ ½ at the start pose
  std::vector<unsigned> owner(g.cells(), 0);  // bit t: a cell of tool t
  for (int t = 0; t < count; ++t)
    for (int k = 0; k < g.size.z; ++k)
      for (int j = 0; j < g.size.y; ++j)
        for (int i = 0; i < g.size.x; ++i)
          if (coverage(tools[t], sub.grabbers[t].start, g.centre(i, j, k), g.cell) >= 0.5) owner[g.index(i, j, k)] |= 1u << t;
  auto straight_over_path = [](glm::ivec3 m) {
    m = glm::abs(m);
    std::sort(&m[0], &m[0] + 3);  // m.z ≥ m.y ≥ m.x
    if (m.z == 0) return 1.0;
    const double path = double(m.z - m.y) + std::sqrt(2.0) * double(m.y - m.x) + std::sqrt(3.0) * double(m.x);
    return glm::length(glm::dvec3(m)) / path;
  };
  std::vector<std::vector<float>> path(static_cast<std::size_t>(count)), scaled(static_cast<std::size_t>(count));
  std::vector<std::vector<float>> between(static_cast<std::size_t>(count), std::vector<float>(static_cast<std::size_t>(count), kInf));
  for (int t = 0; t < count; ++t) {
    std::vector<float> d(g.cells(), kInf);
    struct Seed { glm::ivec3 v{0}; glm::bvec3 both{false}; };
    std::vector<Seed> seed(g.cells());
    auto mags = [](const Seed& o) { return glm::abs(o.v); };
    auto sq = [&](const Seed& o) { const glm::ivec3 m = mags(o); return m.x * m.x + m.y * m.y + m.z * m.z; };
    auto arrive = [&](std::size_t v, float nd, Seed o) {
      const glm::ivec3 a = mags(o), b = mags(seed[v]);
      const bool nearer = sq(o) < sq(seed[v]) || (sq(o) == sq(seed[v]) && (a.x < b.x || (a.x == b.x && (a.y < b.y || (a.y == b.y && a.z < b.z)))));
      if (nd < d[v] || nearer) seed[v] = o;
      else if (a == b)
        for (int x = 0; x < 3; ++x)
          if (a[x] != 0 && (o.both[x] || seed[v].both[x] || o.v[x] != seed[v].v[x])) { seed[v].both[x] = true; seed[v].v[x] = a[x]; }
    };
    auto step = [](Seed o, glm::ivec3 e) {
      for (int x = 0; x < 3; ++x) {
        if (o.both[x] && e[x] != 0) { o.v[x] = -e[x] * (o.v[x] - 1); o.both[x] = false; }
        else if (!o.both[x]) o.v[x] += e[x];
      }
      return o;
    };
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
            const Seed o = step(seed[u], glm::ivec3(di, dj, dk));
            if (owner[v] != 0) {
              nd = du + float(len);
            } else {
              const float rho = s.density[v], dry = 1.0f - s.props[kFluidity][v];
              if (rho < Params{}.rho_empty || dry <= 0.0f) continue;
              nd = (dry == 1.0f && rho >= 1.0f) ? du + float(len) : du + float(len / (double(dry) * std::min(double(rho), 1.0)));
            }
            if (nd > d[v]) continue;
            const bool push = nd < d[v];
            arrive(v, nd, o);
            d[v] = nd;
            if (push) heap.push({nd, v});
          }
    }
    path[t] = d;
    for (std::size_t c = 0; c < g.cells(); ++c)
      if (d[c] != kInf && d[c] != 0.0f) d[c] = float(double(d[c]) * straight_over_path(seed[c].v));
    scaled[t] = d;
    for (std::size_t c = 0; c < g.cells(); ++c)  // d_tj: the least distance t gives a cell of j not its own
      for (int j = 0; j < count; ++j)
        if (j != t && ((owner[c] >> j) & 1u) && !own(c)) between[t][j] = std::min(between[t][j], d[c]);
  }
  std::size_t labels = 0, dropped = 0, wrong = 0, far = 0;
  for (std::size_t c = 0; c < g.cells(); ++c) {
    if (owner[c] != 0) continue;
    for (int grp = 0; grp < 2; ++grp) {
      std::vector<std::pair<float, int>> near;  // the group's tools by path length, then tool
      for (int t = grp; t < count; t += 2)
        if (path[t][c] != kInf) near.push_back({path[t][c], t});
      std::sort(near.begin(), near.end());
      for (std::size_t r = 0; r < near.size(); ++r) {
        const int t = near[r].second;
        const float mine = w.layer1.distance(std::size_t(count), t, c);
        if (r >= 2) { dropped += 1; wrong += mine != kInf; continue; }
        ++labels;
        wrong += std::memcmp(&mine, &scaled[t][c], sizeof mine) != 0;
        far += mine > 1024.0f;
      }
    }
  }
  std::printf("%d tools: %zu labels, %zu dropped, %zu wrong\n", count, labels, dropped, wrong);
  EXPECT_EQ(wrong, 0u);
  // the field is worth the comparison: most cells reached, some beyond the bucket window, and
  // with 5 tools, many a third tool dropped
  EXPECT_GT(labels, 2 * g.cells());
  EXPECT_GT(far, 10u);
  if (count == 5) {
    EXPECT_GT(dropped, g.cells() / 4);
  }
  std::size_t same = 0;
  for (int t = 0; t < count; ++t)
    for (int j = 0; j < count; ++j) {
      if (j == t) continue;
      const float want = std::max(1.0f, between[t][j]), mine = w.layer1.dist_between[t][j];
      if (count == 3) {
        EXPECT_FLOAT_EQ(mine, want) << t << " to " << j;
      }
      EXPECT_GE(mine, want) << t << " to " << j;
      same += mine == want;
    }
  std::printf("d_ij as the oracle's: %zu of %d\n", same, count * (count - 1));
}

TEST(PseudoDistance, LabelsEqualDijkstraForThreeTools) { expect_labels_equal_dijkstra(3); }
TEST(PseudoDistance, LabelsEqualDijkstraForTheTwoNearestOfFiveTools) { expect_labels_equal_dijkstra(5); }

// Two tools of one group that own the same cells both seed them (those cells then hold two
// labels at 0): a third tool of the group, kept next to them, still reaches them for d_ij.
// Uniform clay; tools 0 and 2 one box (cells x, y, z in 4..7), tool 4 a box beside it (x 8..11,
// y 9..12): the cell (8, 8) is a face from tool 4 and a diagonal from the pair, so tool 4 is
// kept there and steps on into the pair's corner, d_40 = (1 + √2)·|(2, 1, 0)|/(1 + √2) = √5;
// tools 1 and 3 far off.
TEST(PseudoDistance, ToolsSharingTheirCellsAreReachedByTheirGroup) {
  GridSpec g;
  g.size = {24, 24, 12};
  State s = make_state(g);
  std::fill(s.density.begin(), s.density.end(), 1.0f);
  const glm::dvec3 at[5] = {{6, 6, 6}, {20, 20, 6}, {6, 6, 6}, {20, 3, 6}, {10, 11, 6}};
  std::vector<Tool> tools(5);
  for (int t = 0; t < 5; ++t) {
    tools[t].shape.kind = ShapeKind::Box;
    tools[t].shape.half = {2, 2, 2};
    tools[t].grab = true;
    tools[t].path = {key(0, at[t]), key(1, at[t] + glm::dvec3(0, 0, 0.3))};
  }
  Workspace w;
  ready(s, w);
  pseudo_distances(Params{}, grabbers_of(tools), s, w);
  const auto& d = w.layer1.dist_between;
  std::printf("d_40 %.4f, d_42 %.4f (√5 = %.4f), d_04 %.4f\n", d[4][0], d[4][2], std::sqrt(5.0), d[0][4]);
  EXPECT_FLOAT_EQ(d[4][0], float(std::sqrt(5.0)));
  EXPECT_FLOAT_EQ(d[4][2], float(std::sqrt(5.0)));
}

// Layer 1's isotropic distance (docs/model.md): in uniform full clay the distance from a tool
// of one cell is the Euclidean distance from that cell, in every direction, where the
// 26-neighbour path length alone is up to 15 % longer (direction (3, 2, 1)); and a piece and
// a tool symmetric about a plane give a field symmetric about it, bit for bit.
TEST(PseudoDistance, UniformClayGivesTheEuclideanDistanceFromTheSeed) {
  GridSpec g;
  g.size = {21, 21, 21};
  State s = make_state(g);
  std::fill(s.density.begin(), s.density.end(), 1.0f);
  Tool t;
  t.shape.kind = ShapeKind::Sphere;
  t.shape.radius = 0.4;
  t.path = {key(0, {10.5, 10.5, 10.5}), key(1, {11.0, 10.5, 10.5})};
  std::vector<Tool> tools = {t};
  Workspace w;
  ready(s, w);
  pseudo_distances(Params{}, grabbers_of(tools), s, w);
  double worst = 0.0, worst_path = 0.0;
  for (int k = 0; k < 21; ++k)
    for (int j = 0; j < 21; ++j)
      for (int i = 0; i < 21; ++i) {
        const glm::dvec3 v = glm::abs(glm::dvec3(i - 10, j - 10, k - 10));
        const double euclid = glm::length(v);
        if (euclid == 0.0) continue;
        const double a = std::max({v.x, v.y, v.z}), c = std::min({v.x, v.y, v.z}), b = v.x + v.y + v.z - a - c;
        worst_path = std::max(worst_path, ((a - b) + std::sqrt(2.0) * (b - c) + std::sqrt(3.0) * c) / euclid - 1.0);
        worst = std::max(worst, std::abs(double(w.layer1.distance(1, 0, g.index(i, j, k))) / euclid - 1.0));
      }
  std::printf("distance / Euclidean − 1: at most %.2g (the path length alone: %.3f)\n", worst, worst_path);
  EXPECT_LT(worst, 1e-6);
  EXPECT_GT(worst_path, 0.1);  // what the scaling removes
}

TEST(PseudoDistance, MirroredPieceAndToolGiveAMirroredField) {
  GridSpec g;
  g.size = {21, 17, 15};
  State s = make_state(g);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.3f, 1.0f);
  for (int k = 0; k < g.size.z; ++k)  // a random piece symmetric about x = 10.5, cell 10's centre (cells i and 20 − i)
    for (int j = 0; j < g.size.y; ++j)
      for (int i = 0; i <= 10; ++i) s.density[g.index(i, j, k)] = s.density[g.index(20 - i, j, k)] = u(rng);
  Tool t;  // a box across the plane, off its centre in y and z
  t.shape.kind = ShapeKind::Box;
  t.shape.half = {3.0, 1.2, 1.6};
  t.path = {key(0, {10.5, 5.3, 4.1}), key(1, {10.5, 6.0, 4.1})};
  std::vector<Tool> tools = {t};
  Workspace w;
  ready(s, w);
  pseudo_distances(Params{}, grabbers_of(tools), s, w);
  std::size_t differ = 0, finite = 0;
  for (int k = 0; k < g.size.z; ++k)
    for (int j = 0; j < g.size.y; ++j)
      for (int i = 0; i < 21; ++i) {
        const float a = w.layer1.distance(1, 0, g.index(i, j, k)), b = w.layer1.distance(1, 0, g.index(20 - i, j, k));
        differ += std::memcmp(&a, &b, sizeof a) != 0;
        finite += std::isfinite(a);
      }
  EXPECT_EQ(differ, 0u);
  EXPECT_GT(finite, g.cells() / 2);
}

}  // namespace
}  // namespace vclay::test
