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

// The pass on fog alone after layer 2 (nothing pours after it): a fog cloud converging on its
// densest cell fills that cell to 1 at most, the givers keep the rest, and mass and colour
// are kept (eq. 4 blends stay within the colours blended).
TEST(Tension, FogOnlyPassTakesNoMoreThanEachCellsRoom) {
  GridSpec g;
  g.size = {3, 3, 3};
  State s = make_state(g);
  for (std::size_t c = 0; c < g.cells(); ++c) {
    s.density[c] = 0.4f;
    s.props[kColour][c] = 0.2f;
  }
  const std::size_t centre = g.index(1, 1, 1);
  s.density[centre] = 0.45f;  // every other cell's only denser neighbour
  s.props[kColour][centre] = 0.9f;
  const double mass = total_mass(s);
  Workspace w;
  ready(s, w);
  Params p;
  EXPECT_TRUE(surface_tension(p, s, w, TensionPass::FogOnly));
  EXPECT_LE(s.density[centre], 1.0f + 1e-6f);
  EXPECT_GT(s.density[centre], 0.99f);  // it took all its room
  EXPECT_NEAR(total_mass(s), mass, 1e-5);
  for (std::size_t c = 0; c < g.cells(); ++c) {
    EXPECT_GE(s.density[c], 0.0f);
    EXPECT_GE(s.props[kColour][c], 0.2f - 1e-6f);
    EXPECT_LE(s.props[kColour][c], 0.9f + 1e-6f);
  }
}

}  // namespace
}  // namespace vclay::test
