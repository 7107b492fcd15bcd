// The sculpting application's GUI-free parts (app/): the orbit camera, picking the clay's
// surface along a ray, loading a FILE argument.
#include <cmath>
#include <gtest/gtest.h>

#include "app/camera.h"
#include "app/clay_file.h"
#include "app/pick.h"
#include "temp_dir.h"
#include "vclay/measure.h"
#include "vclay/scene.h"

namespace vclay {
namespace {

State ball(int n, double radius) {
  Scene sc;
  sc.grid.size = glm::ivec3(n);
  ClayEntry e;
  e.shape.shape.kind = ShapeKind::Sphere;
  e.shape.shape.radius = radius;
  e.shape.path = {Key{0, Pose{glm::dvec3(n / 2.0), glm::dvec3(0.0)}}};
  sc.clay.push_back(e);
  return build_state(sc);
}

TEST(AppCamera, RayThroughCentreLooksAtTarget) {
  app::Camera c;
  c.target = {10, 20, 5};
  c.yaw = 30;
  c.pitch = 40;
  c.distance = 50;
  const app::Ray r = c.ray(399.5, 299.5, 800, 600);
  EXPECT_NEAR(glm::length(r.origin - c.target), 50.0, 1e-9);
  EXPECT_NEAR(glm::dot(r.dir, glm::normalize(c.target - r.origin)), 1.0, 1e-9);
  // The right edge of the screen is toward camera-right, the top toward camera-up.
  EXPECT_GT(glm::dot(c.ray(799, 300, 800, 600).dir, c.right()), 0.1);
  EXPECT_GT(glm::dot(c.ray(400, 0, 800, 600).dir, c.up()), 0.1);
}

TEST(AppCamera, OrbitKeepsDistanceAndClampsPitch) {
  app::Camera c;
  const glm::dvec3 t = c.target;
  c.orbit(100, 1000);
  EXPECT_DOUBLE_EQ(c.pitch, 89.0);
  EXPECT_NEAR(glm::length(c.eye() - t), c.distance, 1e-9);
  c.zoom(1);
  EXPECT_LT(c.distance, 60.0);
}

TEST(AppCamera, PanMovesTargetWithCursor) {
  app::Camera c;
  const glm::dvec3 before = c.target;
  c.pan(100, 0, 600);
  EXPECT_LT(glm::dot(c.target - before, c.right()), 0.0);  // drag right: the scene follows the cursor
  EXPECT_NEAR(glm::dot(c.target - before, c.forward()), 0.0, 1e-9);
}

TEST(AppCamera, FrameAllSeesTheWholeBox) {
  app::Camera c;
  c.frame({0, 0, 0}, {40, 20, 10});
  EXPECT_NEAR(c.target.x, 20, 1e-12);
  // Every corner projects inside the viewport.
  for (int k = 0; k < 8; ++k) {
    const glm::dvec3 p((k & 1) * 40.0, (k >> 1 & 1) * 20.0, (k >> 2 & 1) * 10.0);
    const glm::dvec3 d = p - c.eye();
    const double z = glm::dot(d, c.forward());
    ASSERT_GT(z, 0.0);
    const double t = std::tan(c.fov * 3.14159265358979 / 360.0);
    EXPECT_LT(std::abs(glm::dot(d, c.up()) / z), t);
    EXPECT_LT(std::abs(glm::dot(d, c.right()) / z), t * 1.5);
  }
}

// Issue 16, item 8: Frame with the side panel over the view's left (250 of 1280 × 800 pixels)
// centres the box in the part of the view the panel leaves, and no corner falls under the panel.
TEST(AppCamera, FrameCentresTheBoxRightOfThePanel) {
  app::Camera c;
  const double W = 1280, H = 800, left = 250;
  const glm::dvec3 lo(0, 0, 0), hi(40, 40, 40), centre = 0.5 * (lo + hi);
  c.frame(lo, hi, left, W, H);
  // the pixel the box's centre projects to
  const double t = std::tan(c.fov * 3.14159265358979 / 360.0);
  auto pixel = [&](const glm::dvec3& p) {
    const glm::dvec3 d = p - c.eye();
    const double z = glm::dot(d, c.forward());
    return glm::dvec2(0.5 * W * (1.0 + glm::dot(d, c.right()) / z / (t * W / H)), 0.5 * H * (1.0 - glm::dot(d, c.up()) / z / t));
  };
  const glm::dvec2 at = pixel(centre);
  std::printf("framed right of the panel: the box's centre at pixel (%.1f, %.1f), the visible part's centre (%.1f, %.1f)\n", at.x, at.y,
              left + 0.5 * (W - left), 0.5 * H);
  EXPECT_NEAR(at.x, left + 0.5 * (W - left), 1.0);
  EXPECT_NEAR(at.y, 0.5 * H, 1.0);
  for (int k = 0; k < 8; ++k) {
    const glm::dvec2 q = pixel(glm::dvec3((k & 1) * 40.0, (k >> 1 & 1) * 40.0, (k >> 2 & 1) * 40.0));
    EXPECT_GT(q.x, left) << "corner " << k << " under the panel";
    EXPECT_LT(q.x, W);
  }
  // without a panel, as before: the centre at the viewport's centre; with it the camera stands
  // at least as far (the visible part is narrower), so the box fits as high as before
  app::Camera d;
  d.frame(lo, hi);
  EXPECT_NEAR(glm::length(d.target - centre), 0.0, 1e-12);
  EXPECT_GE(c.distance, d.distance);
}

TEST(AppPick, RayMeetsTheBallOnItsSurface) {
  const State s = ball(32, 8.0);
  const app::Ray r{{16, 16, 60}, {0, 0, -1}};
  const auto hit = app::pick_surface(s, r);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(sample_density(s, hit->point), 0.5, 1e-3);
  EXPECT_NEAR(hit->point.z, 24.0, 1.0);  // the top of the ball
  EXPECT_GT(hit->normal.z, 0.9);
  // A ray beside the ball, and one pointing away, miss.
  EXPECT_FALSE(app::pick_surface(s, app::Ray{{2, 2, 60}, {0, 0, -1}}));
  EXPECT_FALSE(app::pick_surface(s, app::Ray{{16, 16, 60}, {0, 0, 1}}));
}

TEST(AppPick, RayPlane) {
  const auto p = app::ray_plane(app::Ray{{0, 0, 10}, {0, 0, -1}}, {5, 5, 2}, {0, 0, 1});
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->z, 2.0, 1e-12);
  EXPECT_FALSE(app::ray_plane(app::Ray{{0, 0, 10}, {1, 0, 0}}, {5, 5, 2}, {0, 0, 1}));
}

TEST(AppClayFile, ScenesDocumentsAndErrors) {
  auto scene = app::load_clay_file(std::string(VCLAY_SOURCE_DIR) + "/scenes/press.json", 2);
  ASSERT_TRUE(std::holds_alternative<app::ClayFile>(scene));
  const app::ClayFile& f = std::get<app::ClayFile>(scene);
  EXPECT_TRUE(f.is_scene);
  EXPECT_EQ(f.state.step, 2);
  EXPECT_EQ(f.tools.size(), 2u);
  glm::dvec3 lo, hi;
  app::clay_bounds(f.state, lo, hi);
  EXPECT_NEAR(lo.x, 4.0, 1.01);
  EXPECT_NEAR(hi.x, 44.0, 1.01);
  auto bad = app::load_clay_file("no-such-file.json");
  ASSERT_TRUE(std::holds_alternative<InputError>(bad));
  auto wrong = app::load_clay_file("clay.txt");
  ASSERT_TRUE(std::holds_alternative<InputError>(wrong));
  EXPECT_NE(std::get<InputError>(wrong).text().find(".vdb"), std::string::npos);
}

}  // namespace
}  // namespace vclay
