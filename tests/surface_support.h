// Test support for the surface and export tests: small states, and the states of example scenes.
#pragma once
#include <random>
#include <string>
#include <gtest/gtest.h>

#include "support.h"
#include "vclay/state.h"
#include "vclay/surface.h"

namespace vclay::test {

// A state of `size` cells with density set by fn(i, j, k) and colour by position.
template <class Fn>
State field_state(glm::ivec3 size, double cell, Fn&& fn) {
  State s = make_state(GridSpec{size, cell});
  for (int k = 0; k < size.z; ++k)
    for (int j = 0; j < size.y; ++j)
      for (int i = 0; i < size.x; ++i) {
        std::size_t c = s.grid.index(i, j, k);
        s.density[c] = float(fn(i, j, k));
        s.props[kColour][c] = float(i) / float(size.x);
        s.props[kColour + 1][c] = float(j) / float(size.y);
        s.props[kFluidity][c] = float(k) / float(size.z);
      }
  return s;
}

// Uniform random densities in [0, 1] (the hardest case: every ambiguity occurs).
inline State noise_state(glm::ivec3 size, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  return field_state(size, 1.0, [&](int, int, int) { return u(rng); });
}

// A few random balls blended together, with soft edges (a smooth, clay-like field).
inline State blobs_state(glm::ivec3 size, unsigned seed, int balls) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<glm::dvec4> b;
  for (int q = 0; q < balls; ++q)
    b.push_back({2 + u(rng) * (size.x - 4), 2 + u(rng) * (size.y - 4), 2 + u(rng) * (size.z - 4), 1.5 + u(rng) * 4});
  return field_state(size, 1.0, [&](int i, int j, int k) {
    double r = 0.0;
    for (const glm::dvec4& s : b) {
      double d = glm::length(glm::dvec3(i + 0.5, j + 0.5, k + 0.5) - glm::dvec3(s)) - s.w;
      r = std::max(r, std::clamp(0.5 - d, 0.0, 1.0));
    }
    return r;
  });
}

// Expects the mesh closed, 2-manifold at edges and vertices, and consistently oriented.
inline void expect_closed_manifold(const SurfaceMesh& m, const std::string& what) {
  MeshTopology t = mesh_topology(m.indices, m.vertex_count());
  EXPECT_TRUE(t.closed_manifold()) << what << ": boundary " << t.boundary_edges << ", non-manifold edges "
                                   << t.nonmanifold_edges << ", misoriented " << t.misoriented_edges
                                   << ", non-manifold vertices " << t.nonmanifold_vertices << ", degenerate "
                                   << t.degenerate_triangles;
  EXPECT_EQ(t.unused_vertices, 0u) << what;
  EXPECT_EQ(m.normals.size(), m.vertex_count());
  EXPECT_EQ(m.colours.size(), m.vertex_count());
  EXPECT_EQ(m.fluidity.size(), m.vertex_count());
}

// A scene's state after `steps` steps (cached per process: several tests mesh it).
State scene_state(const std::string& name, int steps);

}  // namespace vclay::test
