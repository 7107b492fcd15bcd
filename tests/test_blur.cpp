// Layer 2's blur (src/sim/blur.cpp): ρ̃ wherever the dilation reads it.
#include <gtest/gtest.h>
#include <cmath>
#include <random>

#include "sim/layer2.h"
#include "sim_support.h"

namespace vclay::test {
namespace {

// The dilation reads ρ̃ at a cell of an active block and at its 26 neighbours, so ρ̃ must be
// the blur of the current ρ on the active blocks and on every block next to them. Random clay,
// a third of the blocks awake, a blur computed once, then the clay changed and blurred again
// (what lies in the blocks outside must not be an old or half-done pass): compared with a
// plain full-grid Gaussian of σ = 1 written here. (The blur used to be finished on the active
// blocks only: their neighbours kept the x pass of the same blur, off by up to 0.3.)
TEST(Blur, IsTheGaussianOfTheClayWhereverTheDilationReadsIt) {
  GridSpec g;
  g.size = {40, 32, 24};
  State s = make_state(g);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (float& r : s.density) r = u(rng) < 0.3f ? 0.0f : u(rng);
  Params p;
  Workspace w;
  ready(s, w);
  blur_density(p, s, w);
  for (float& r : s.density) r = u(rng) < 0.3f ? 0.0f : u(rng);
  w.blocks.active.flag.assign(g.block_count(), 0);
  for (std::size_t b = 0; b < g.block_count(); ++b) w.blocks.active.flag[b] = u(rng) < 0.33f;
  rebuild_active(g, w);
  blur_density(p, s, w);

  // the oracle: separable Gaussian, taps cut at the grid's faces (σ = 1, radius 2)
  const int R = int(std::ceil(2.0 * p.dilation_sigma));
  std::vector<double> ker(std::size_t(2 * R + 1));
  double tot = 0.0;
  for (int r = -R; r <= R; ++r) tot += ker[std::size_t(r + R)] = std::exp(-0.5 * r * r / (p.dilation_sigma * p.dilation_sigma));
  for (double& v : ker) v /= tot;
  std::vector<double> a(s.density.begin(), s.density.end()), b(a.size());
  for (int axis = 0; axis < 3; ++axis) {
    for (int k = 0; k < g.size.z; ++k)
      for (int j = 0; j < g.size.y; ++j)
        for (int i = 0; i < g.size.x; ++i) {
          double acc = 0.0;
          for (int o = -R; o <= R; ++o) {
            int x[3] = {i, j, k};
            x[axis] += o;
            if (g.inside(x[0], x[1], x[2])) acc += ker[std::size_t(o + R)] * a[g.index(x[0], x[1], x[2])];
          }
          b[g.index(i, j, k)] = acc;
        }
    std::swap(a, b);
  }
  // every cell of an active block and of the blocks next to one
  std::vector<std::uint8_t> read(g.block_count(), 0);
  const glm::ivec3 nb = g.blocks();
  for (std::uint32_t blk : w.blocks.active.list) {
    const int x = int(blk % std::size_t(nb.x)), y = int(blk / std::size_t(nb.x) % std::size_t(nb.y)), z = int(blk / std::size_t(nb.x * nb.y));
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          if (x + dx >= 0 && y + dy >= 0 && z + dz >= 0 && x + dx < nb.x && y + dy < nb.y && z + dz < nb.z)
            read[std::size_t(x + dx) + std::size_t(nb.x) * (std::size_t(y + dy) + std::size_t(nb.y) * std::size_t(z + dz))] = 1;
  }
  double worst = 0.0;
  std::size_t checked = 0, outside_active = 0;
  for (std::size_t blk = 0; blk < g.block_count(); ++blk) {
    if (!read[blk]) continue;
    const BlockRange r = block_range(g, blk);
    for (int k = r.lo.z; k < r.hi.z; ++k)
      for (int j = r.lo.y; j < r.hi.y; ++j)
        for (int i = r.lo.x; i < r.hi.x; ++i) {
          const std::size_t c = g.index(i, j, k);
          worst = std::max(worst, std::abs(double(w.blur.density[c]) - a[c]));
          ++checked;
          outside_active += !w.blocks.active.flag[blk];
        }
  }
  EXPECT_GT(outside_active, 1000u);  // the test reaches the blocks beyond the active ones
  EXPECT_GT(checked, g.cells() / 2);
  // float storage of each pass: a few ulps of values ≤ 1
  EXPECT_LT(worst, 1e-6) << "over " << checked << " cells";
}

}  // namespace
}  // namespace vclay::test
