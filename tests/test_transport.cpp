// Layer 1's transport (src/sim/transport.cpp): donor cell, properties by eq. 4, the whole-cell front.
#include <gtest/gtest.h>

#include "sim_support.h"
#include "support.h"

namespace vclay::test {
namespace {

TEST(Transport, TransportIsDonorCellAndCarriesProperties) {
  State s = row({1.0f, 1.0f, 0.0f, 0.0f}, {1.0f, 0.0f, 0.0f, 0.0f});
  Workspace w;
  ready(s, w);
  w.prepare_layer1(s);  // layer 1's buffers, as a moving grabber would allocate them
  w.layer1.disp[0] = w.layer1.disp[1] = glm::vec3(0.25f, 0.0f, 0.0f);
  EXPECT_TRUE(transport(Params{}, s, w));
  // faces: 0→1 carries ρ0·0.25, 1→2 (an empty cell) ρ1·δ1 = 0.25
  EXPECT_FLOAT_EQ(s.density[0], 0.75f);
  EXPECT_FLOAT_EQ(s.density[1], 1.0f);
  EXPECT_FLOAT_EQ(s.density[2], 0.25f);
  EXPECT_FLOAT_EQ(s.density[3], 0.0f);
  EXPECT_FLOAT_EQ(s.props[kColour][1], 0.25f);  // eq. 4: (0.75·0 + 0.25·1) / 1
  EXPECT_FLOAT_EQ(s.props[kColour][2], 0.0f);
}

TEST(Transport, TheFrontAdvancesInWholeCells) {
  // a partly filled cell passes nothing into an empty one: it fills first
  State s = row({1.0f, 0.4f, 0.0f});
  Workspace w;
  ready(s, w);
  w.prepare_layer1(s);
  w.layer1.disp[0] = w.layer1.disp[1] = glm::vec3(0.25f, 0.0f, 0.0f);
  transport(Params{}, s, w);
  EXPECT_FLOAT_EQ(s.density[0], 0.75f);
  EXPECT_FLOAT_EQ(s.density[1], 0.65f);
  EXPECT_FLOAT_EQ(s.density[2], 0.0f);
}

// Layer 1 moves clay by the screw's velocity, which has no divergence: full clay turned by a
// grabbing tool stays full. (The chord M(x) − x would have squeezed every cell by 2(1 − cos θ):
// 1.2e-3 for this 2° turn, all of it excess for layer 2.)
TEST(Transport, FullClayTurnedByAGrabbingToolStaysFull) {
  GridSpec g;
  g.size = {24, 24, 24};
  State s = make_state(g);
  for (int k = 4; k < 20; ++k)
    for (int j = 4; j < 20; ++j)
      for (int i = 4; i < 20; ++i) s.density[g.index(i, j, k)] = 1.0f;
  Tool t;
  t.shape.kind = ShapeKind::Box;
  t.shape.half = {1.0, 1.0, 1.0};
  t.path = {key(0, {12.0, 12.0, 12.0}), key(1, {12.0, 12.0, 12.0})};
  t.path[1].pose.rot = {0.0, 0.0, 2.0};
  std::vector<Tool> tools = {t};
  const SubStep sub = grabbers_of(tools);
  Workspace w;
  ready(s, w);
  pseudo_distances(Params{}, sub, s, w);
  displacement_field(Params{}, sub, s, w);
  EXPECT_NEAR(w.layer1.disp[g.index(19, 12, 12)].y, 7.5 * glm::radians(2.0), 1e-6);  // the lever arm of the corner cell's row
  ASSERT_TRUE(transport(Params{}, s, w));
  double worst = 0.0;
  for (int k = 6; k < 18; ++k)
    for (int j = 6; j < 18; ++j)
      for (int i = 6; i < 18; ++i) worst = std::max(worst, std::abs(double(s.density[g.index(i, j, k)]) - 1.0));
  EXPECT_LT(worst, 1e-5);
}

}  // namespace
}  // namespace vclay::test
