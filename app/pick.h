// app/pick.h — where a ray meets the clay: the first point along it where the density,
// interpolated trilinearly (vclay::sample_density), reaches ½ — the surface the renderer shows.
#pragma once
#include <optional>

#include "app/camera.h"
#include "vclay/state.h"

namespace vclay::app {

struct Hit {
  glm::dvec3 point{0.0};   // on the ρ = ½ surface (within 1e-3 cell)
  double t = 0.0;          // distance along the ray
  glm::dvec3 normal{0.0};  // outward (−∇ρ), unit
};

// Marches the ray through the grid's box in steps of a quarter cell, then bisects.
std::optional<Hit> pick_surface(const State& s, const Ray& ray);

// The point of the ray at the plane through `point` facing `normal` (nothing when parallel
// or behind the origin).
std::optional<glm::dvec3> ray_plane(const Ray& ray, const glm::dvec3& point, const glm::dvec3& normal);

}  // namespace vclay::app
