#include "app/pick.h"

#include <algorithm>
#include <cmath>

#include "vclay/measure.h"

namespace vclay::app {

std::optional<Hit> pick_surface(const State& s, const Ray& ray) {
  const double h = s.grid.cell;
  const glm::dvec3 lo(0.0), hi = glm::dvec3(s.grid.size) * h;
  // Slab test against the grid's box.
  double t0 = 0.0, t1 = 1e300;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(ray.dir[a]) < 1e-12) {
      if (ray.origin[a] < lo[a] || ray.origin[a] > hi[a]) return std::nullopt;
      continue;
    }
    double ta = (lo[a] - ray.origin[a]) / ray.dir[a], tb = (hi[a] - ray.origin[a]) / ray.dir[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (t0 > t1) return std::nullopt;
  const double dt = 0.25 * h;
  double prev_t = t0;
  double prev_rho = sample_density(s, ray.origin + t0 * ray.dir);
  if (prev_rho >= 0.5) return Hit{ray.origin + t0 * ray.dir, t0, -ray.dir};
  for (double t = t0 + dt; t <= t1 + dt; t += dt) {
    const double rho = sample_density(s, ray.origin + t * ray.dir);
    if (rho >= 0.5) {
      double a = prev_t, b = t;
      for (int i = 0; i < 30 && b - a > 1e-4 * h; ++i) {
        const double m = 0.5 * (a + b);
        (sample_density(s, ray.origin + m * ray.dir) >= 0.5 ? b : a) = m;
      }
      Hit hit;
      hit.t = b;
      hit.point = ray.origin + b * ray.dir;
      const double e = 0.5 * h;
      glm::dvec3 g;
      for (int k = 0; k < 3; ++k) {
        glm::dvec3 d(0.0);
        d[k] = e;
        g[k] = sample_density(s, hit.point + d) - sample_density(s, hit.point - d);
      }
      hit.normal = glm::length(g) > 1e-12 ? -glm::normalize(g) : -ray.dir;
      return hit;
    }
    prev_t = t;
    prev_rho = rho;
  }
  return std::nullopt;
}

std::optional<glm::dvec3> ray_plane(const Ray& ray, const glm::dvec3& point, const glm::dvec3& normal) {
  const double d = glm::dot(ray.dir, normal);
  if (std::abs(d) < 1e-9) return std::nullopt;
  const double t = glm::dot(point - ray.origin, normal) / d;
  if (t < 0.0) return std::nullopt;
  return ray.origin + t * ray.dir;
}

}  // namespace vclay::app
