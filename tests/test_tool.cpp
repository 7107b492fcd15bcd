// Tools (src/core/tool.cpp): coverage of every shape, and the screw of a rigid motion (eq. 7).
#include <gtest/gtest.h>

#include "sim_support.h"
#include "support.h"

namespace vclay::test {
namespace {

TEST(Tool, CoverageIsFractionalAtTheBorder) {
  Tool t = sphere(2.0, {key(0, {0, 0, 0})});
  Pose p = pose_at(t, 0);
  EXPECT_DOUBLE_EQ(coverage(t, p, {0, 0, 0}, 1.0), 1.0);
  EXPECT_DOUBLE_EQ(coverage(t, p, {2.0, 0, 0}, 1.0), 0.5);
  EXPECT_DOUBLE_EQ(coverage(t, p, {2.25, 0, 0}, 1.0), 0.25);
  EXPECT_DOUBLE_EQ(coverage(t, p, {3.0, 0, 0}, 1.0), 0.0);
}

// A tool's motion is performed by its screw: the flow of v(x) = ω × x + v₀ over one step
// carries every point onto its image R·x + t (integrated here by RK4 in 2000 steps).
TEST(Tool, TheScrewOfAToolMotionFlowsOntoIt) {
  Pose a, b;
  a.pos = {3.0, -2.0, 5.0};
  a.rot = {10.0, 20.0, -15.0};
  b.pos = {4.5, -1.0, 4.0};
  b.rot = {-25.0, 40.0, 10.0};
  const RigidMotion m = motion_between(a, b);
  EXPECT_GT(glm::length(m.omega), 0.5);  // a turn of over 30°
  for (glm::dvec3 x0 : {glm::dvec3(0.0), glm::dvec3(7.0, 1.0, -3.0), glm::dvec3(-4.0, 9.0, 2.0)}) {
    glm::dvec3 x = x0;
    const int n = 2000;
    const double h = 1.0 / n;
    for (int i = 0; i < n; ++i) {
      glm::dvec3 k1 = m.velocity(x), k2 = m.velocity(x + 0.5 * h * k1), k3 = m.velocity(x + 0.5 * h * k2),
                 k4 = m.velocity(x + h * k3);
      x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    EXPECT_LT(glm::length(x - m.apply(x0)), 1e-9) << x0.x << " " << x0.y << " " << x0.z;
  }
  // a translation is its own screw, exactly
  Pose c = a;
  c.pos += glm::dvec3(0.25, -0.5, 0.125);
  const RigidMotion t = motion_between(a, c);
  EXPECT_EQ(t.omega, glm::dvec3(0.0));
  EXPECT_EQ(t.v0, glm::dvec3(0.25, -0.5, 0.125));
}

TEST(Tool, CoverageOfEveryShape) {
  auto at = [](Tool t, glm::dvec3 rot, glm::dvec3 x) {
    t.path = {key(0, {0, 0, 0})};
    t.path[0].pose.rot = rot;
    return coverage(t, pose_at(t, 0), x, 1.0);
  };
  Tool box;
  box.shape.kind = ShapeKind::Box;
  box.shape.half = {3, 1, 1};
  EXPECT_DOUBLE_EQ(at(box, {0, 0, 0}, {2.75, 0, 0}), 0.75);
  EXPECT_DOUBLE_EQ(at(box, {0, 0, 90}, {0, 2.75, 0}), 0.75);  // turned 90° about z: long along y
  EXPECT_NEAR(at(box, {0, 0, 90}, {2.75, 0, 0}), 0.0, 1e-12);
  Tool capsule;
  capsule.shape.kind = ShapeKind::Capsule;
  capsule.shape.radius = 1;
  capsule.shape.half_length = 2;
  EXPECT_DOUBLE_EQ(at(capsule, {0, 0, 0}, {3.0, 0, 0}), 0.5);    // the cap's tip
  EXPECT_DOUBLE_EQ(at(capsule, {0, 0, 0}, {1.0, 1.25, 0}), 0.25);
  Tool cylinder = capsule;
  cylinder.shape.kind = ShapeKind::Cylinder;
  EXPECT_DOUBLE_EQ(at(cylinder, {0, 0, 0}, {2.25, 0, 0}), 0.25);  // flat end at x = 2
  EXPECT_DOUBLE_EQ(at(cylinder, {0, 0, 0}, {0, 0, 1.0}), 0.5);
}

}  // namespace
}  // namespace vclay::test
