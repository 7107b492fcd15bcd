// Layer 3, surface tension (src/sim/tension.cpp), on tiny grids with exact values.
#include <gtest/gtest.h>

#include "sim_support.h"
#include "support.h"

namespace vclay::test {
namespace {

TEST(Tension, FogMovesIntoItsDenserNeighbourAndTheSurfaceBandStays) {
  GridSpec g;
  g.size = {5, 1, 1};
  State s = make_state(g);
  // cells 0, 1: fog (no neighbour ≥ ½); cell 4: the surface band of the clay in cell 3
  s.density = {0.2f, 0.4f, 0.0f, 0.8f, 0.1f};
  s.props[kColour][0] = 1.0f;
  s.props[kColour][1] = 0.0f;
  Workspace w;
  ready(s, w);
  Params p;  // τ = 1: a fog cell gives all it holds
  EXPECT_TRUE(surface_tension(p, s, w, TensionPass::NoTransport));
  EXPECT_FLOAT_EQ(s.density[0], 0.0f);
  EXPECT_FLOAT_EQ(s.density[1], 0.6f);
  EXPECT_FLOAT_EQ(s.props[kColour][1], 0.2f / 0.6f);  // eq. 4: (0.4·0 + 0.2·1) / 0.6
  EXPECT_FLOAT_EQ(s.density[3], 0.8f);
  EXPECT_FLOAT_EQ(s.density[4], 0.1f);  // the band keeps its fraction (MODEL.md §5)
}

}  // namespace
}  // namespace vclay::test
