// Layer 1's weights and displacement (src/sim/deform.cpp, eq. 2, 6 and 7).
#include <gtest/gtest.h>

#include "sim_support.h"
#include "support.h"

namespace vclay::test {
namespace {

TEST(Deform, TwoToolWeightsFollowEquation2) {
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
  Workspace w;
  ready(s, w);
  pseudo_distances(Params{}, sub, s, w);
  EXPECT_FLOAT_EQ(w.layer1.dist_between[0][1], 8.0f);
  displacement_field(Params{}, sub, s, w);
  for (int i = 1; i < 8; ++i) EXPECT_NEAR(w.layer1.disp[i].y, 0.4 * (1.0 - i / 8.0), 1e-6) << "cell " << i;
  EXPECT_NEAR(w.layer1.disp[0].y, 0.4, 1e-6);  // the tool's own cell follows it alone
  EXPECT_FLOAT_EQ(w.layer1.disp[8].y, 0.0f);
}

}  // namespace
}  // namespace vclay::test
