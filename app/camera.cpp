#include "app/camera.h"

#include <algorithm>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>

namespace vclay::app {
namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;
}

glm::dvec3 Camera::forward() const {
  const double y = yaw * kDeg, p = pitch * kDeg;
  return -glm::dvec3(std::cos(p) * std::cos(y), std::cos(p) * std::sin(y), std::sin(p));
}
glm::dvec3 Camera::eye() const { return target - distance * forward(); }
glm::dvec3 Camera::right() const { return glm::normalize(glm::cross(forward(), glm::dvec3(0, 0, 1))); }
glm::dvec3 Camera::up() const { return glm::cross(right(), forward()); }

glm::mat4 Camera::view() const { return glm::mat4(glm::lookAt(eye(), target, up())); }

glm::mat4 Camera::projection(double aspect) const {
  const double n = std::max(0.05, distance * 0.02), f = distance * 20.0 + 100.0;
  return glm::mat4(glm::perspective(fov * kDeg, aspect, n, f));
}

void Camera::orbit(double dx, double dy) {
  yaw -= dx * 0.4;
  yaw = std::remainder(yaw, 360.0);
  pitch = std::clamp(pitch + dy * 0.4, -89.0, 89.0);
}

void Camera::pan(double dx, double dy, double height) {
  const double world_per_px = 2.0 * distance * std::tan(fov * kDeg / 2.0) / std::max(1.0, height);
  target += (-dx * right() + dy * up()) * world_per_px;
}

void Camera::zoom(double wheel) { distance = std::clamp(distance * std::pow(0.9, wheel), 0.5, 1e5); }

void Camera::frame(const glm::dvec3& lo, const glm::dvec3& hi, double left, double width, double height) {
  target = 0.5 * (lo + hi);
  const double radius = std::max(0.5 * glm::length(hi - lo), 1.0);
  const double t = std::tan(fov * kDeg / 2.0);
  double half = fov * kDeg / 2.0;  // the half-angle the box must fit: the vertical one …
  const bool panel = left > 0.0 && width > left && height > 0.0;
  if (panel) half = std::min(half, std::atan(t * (width - left) / height));  // … or the visible width's
  distance = radius / std::sin(half) * 0.92;
  // the box's centre at the visible part's centre, left / 2 pixels right of the viewport's:
  // the target moves as far left at its distance (2 d tan(fov / 2) / height a pixel)
  if (panel) target -= right() * (0.5 * left * 2.0 * distance * t / height);
}

Ray Camera::ray(double x, double y, double width, double height) const {
  const double t = std::tan(fov * kDeg / 2.0);
  const double aspect = width / std::max(1.0, height);
  const double u = (2.0 * (x + 0.5) / std::max(1.0, width) - 1.0) * t * aspect;
  const double v = (1.0 - 2.0 * (y + 0.5) / std::max(1.0, height)) * t;
  return {eye(), glm::normalize(forward() + u * right() + v * up())};
}

}  // namespace vclay::app
