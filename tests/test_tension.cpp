// Layer 3, surface tension (src/sim/tension.cpp), on tiny grids with exact values.
#include <gtest/gtest.h>

#include "sim_support.h"
#include "support.h"

namespace vclay::test {
namespace {

TEST(Tension, TensionMovesFogIntoItsDenserNeighbour) {
  GridSpec g;
  g.size = {3, 1, 1};
  State s = make_state(g);
  s.density = {0.0f, 0.8f, 0.2f};
  s.props[kColour][1] = 1.0f;
  s.props[kColour][2] = 0.0f;
  Workspace w;
  ready(s, w);
  Params p;
  EXPECT_TRUE(surface_tension(p, s, w, false));
  EXPECT_FLOAT_EQ(s.density[1], 1.0f);
  EXPECT_FLOAT_EQ(s.density[2], 0.0f);
  EXPECT_FLOAT_EQ(s.props[kColour][1], 0.8f);  // eq. 4: (0.8·1 + 0.2·0) / 1
}

}  // namespace
}  // namespace vclay::test
