// Material tools (src/sim/material_tools.cpp): add, remove, paint, one engine step on a tiny grid.
#include <gtest/gtest.h>

#include "sim_support.h"
#include "support.h"

namespace vclay::test {
namespace {

// One material tool on a 3×3×3 grid whose centre cell alone holds clay, one step.
State material_step(Action action, double rate, std::vector<PropertyValue> props, float rho0) {
  GridSpec g;
  g.size = {3, 3, 3};
  State s = make_state(g);
  s.density[g.index(1, 1, 1)] = rho0;
  reset_accounting(s);
  Tool t = sphere(0.5, {key(0, {1.5, 1.5, 1.5})});  // covers the centre cell fully, nothing else
  t.action = action;
  t.rate = rate;
  t.properties = std::move(props);
  Engine e(std::move(s), Params{}, {t});
  e.step();
  return e.release();
}

TEST(MaterialTools, AddMixesByEquation4AndIsAccounted) {
  State s = material_step(Action::Add, 0.25, {{kColour, 1.0f}}, 0.5f);
  const std::size_t c = s.grid.index(1, 1, 1);
  EXPECT_FLOAT_EQ(s.density[c], 0.75f);
  EXPECT_FLOAT_EQ(s.props[kColour][c], float((0.5 * kClayColour[0] + 0.25 * 1.0) / 0.75));
  EXPECT_DOUBLE_EQ(s.added, 0.25);
  EXPECT_NEAR(total_mass(s), s.initial_mass + s.added, 1e-6);
}

TEST(MaterialTools, RemoveCarvesAtMostWhatIsThere) {
  State s = material_step(Action::Remove, 0.75, {}, 0.5f);
  EXPECT_FLOAT_EQ(s.density[s.grid.index(1, 1, 1)], 0.0f);
  EXPECT_DOUBLE_EQ(s.removed, 0.5);
}

TEST(MaterialTools, PaintChangesColourNotDensity) {
  State s = material_step(Action::Paint, 0.5, {{kColour + 1, 1.0f}}, 1.0f);
  const std::size_t c = s.grid.index(1, 1, 1);
  EXPECT_FLOAT_EQ(s.density[c], 1.0f);
  EXPECT_FLOAT_EQ(s.props[kColour + 1][c], float(kClayColour[1] + 0.5 * (1.0 - kClayColour[1])));
  EXPECT_FLOAT_EQ(s.props[kColour][c], kClayColour[0]);  // red not named: untouched
  EXPECT_FLOAT_EQ(s.props[kColour + 1][s.grid.index(0, 1, 1)], kClayColour[1]);  // outside the tool
}

}  // namespace
}  // namespace vclay::test
