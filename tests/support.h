// Test support: scenes from scenes/, runs with per-step invariant checks, and shape metrics.
#pragma once
#include <cstdlib>
#include <string>
#include <vector>
#include <glm/vec3.hpp>

#include "vclay/measure.h"
#include "vclay/scene.h"
#include "vclay/engine.h"

// A test that needs something the README's install step provides (Xvfb, xdotool, Open3D,
// pyopenvdb, the application's libraries, the meshes in ../shared): without it the test is
// skipped on a developer's machine, but fails when CI is set, so a bare CI run cannot pass
// green with the test not run. `what` is streamed (`path << " missing"`).
#define VCLAY_MISSING(what)                                          \
  do {                                                               \
    if (std::getenv("CI")) {                                         \
      GTEST_FAIL() << "missing under CI (the install step provides it): " << what; \
    } else {                                                         \
      GTEST_SKIP() << what;                                          \
    }                                                                \
  } while (0)

namespace vclay::test {

std::string source_path(const std::string& relative);  // VCLAY_SOURCE_DIR/relative
// Whether Debian's /usr/bin/python3 imports `module` (open3d, pyopenvdb: the trusted readers).
bool python_has(const std::string& module);
Scene scene_file(const std::string& name);              // scenes/NAME.json, asserting it parses

// The worst values of MODEL.md §6's invariants seen during a run, each relative to the mass.
struct RunRecord {
  double worst_mass_error = 0.0;      // |Σρ − (initial + added − removed)| / that
  double worst_property_error = 0.0;  // property mass drift (scenes without paint)
  double worst_max_density = 0.0;     // outside deform tools, after layer 2 converged
  double worst_tool_mass = 0.0;       // clay above capacity in tool cells / mass, after convergence
  double worst_fog = 0.0;             // fog mass / mass
  int steps = 0;
};

// Run a scene to its end (or `steps`), checking the invariants after every step
// (fog and density every step; property mass every `every` steps).
State run_scene(const Scene& sc, RunRecord& rec, int steps = -1, int every = 10);

// Shape metrics.
glm::dvec3 slice_centroid(const State& s, int i);   // centroid (world) of the clay in x-slice i
int cells_at_least(const State& s, int i, float rho); // cells of x-slice i with ρ ≥ rho
// Angle (degrees) about the x axis through (y0, z0) of the colour contrast red − blue in slice i.
double stripe_angle(const State& s, int i, double y0, double z0);
// The angle (degrees about +z through (cx, cy)) of the red-minus-green contrast in the
// horizontal slice of cells k; and the paint it reads: red for cells i ≥ from_i, green below.
double stripe_angle_z(const State& s, int k, double cx, double cy);
// The angle (degrees, about +z) of the boundary between the two colours of paint_halves_x in slice
// k: the normal, toward the first colour, of the line fitted (total least squares) through the
// midpoints of the face-neighbour pairs of clay cells (ρ ≥ ½) whose colours differ; 0 for the
// painted boundary (the plane x = from_i). Unlike stripe_angle_z it reads the boundary alone, not
// the outline of the slice's clay, which in a slice of a few cells turns the dipole by itself.
double stripe_boundary_angle_z(const State& s, int k);
void paint_halves_x(State& s, int from_i);
// ½-crossing radii from `centre` along `n` directions (Fibonacci sphere), world units.
std::vector<double> crossing_radii(const State& s, const glm::dvec3& centre, int n);
// Top of the clay: the largest z (world) where ρ crosses ½ along the vertical through (x, y).
double surface_height(const State& s, double x, double y);

}  // namespace vclay::test
