// Roughness of a triangle mesh (surface.h; docs/surface.md, "Roughness").
//
// Per vertex: n, the sum of its triangles' cross products (p1 − p0) × (p2 − p0), twice their
// area along their normal, so an area-weighted normal; u, n made unit (zero when n is zero).
// The vertices' edge neighbours are kept as a CSR adjacency (each row sorted, without
// repeats); a vertex's two-ring is walked with a stamp per vertex, so a vertex reached along
// several paths is summed once. s = Σ u over the two-ring, the vertex itself included; the
// vertex's roughness is the angle between n and s, atan2(|n × s|, n · s). Everything runs
// serially in vertex order, in double precision: the result depends on the mesh alone.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "vclay/surface.h"

namespace vclay {

double roughness(const SurfaceMesh& m) {
  const std::size_t nv = m.vertex_count(), nt = m.triangle_count();
  if (nv == 0 || nt == 0) return 0.0;
  const std::uint32_t* idx = m.indices.data();
  auto degenerate = [&](std::size_t t) {
    const std::uint32_t* v = idx + 3 * t;
    return v[0] == v[1] || v[1] == v[2] || v[0] == v[2];
  };

  // area-weighted normals, and each vertex's count of triangle corners (an upper bound of
  // twice its edges: every edge is met from each side)
  std::vector<glm::dvec3> normal(nv, glm::dvec3(0.0));
  std::vector<std::uint32_t> start(nv + 1, 0);
  for (std::size_t t = 0; t < nt; ++t) {
    if (degenerate(t)) continue;  // a repeated corner: no area, and no edge to itself
    const std::uint32_t* v = idx + 3 * t;
    const glm::dvec3 p0(m.positions[v[0]]), p1(m.positions[v[1]]), p2(m.positions[v[2]]);
    const glm::dvec3 c = glm::cross(p1 - p0, p2 - p0);
    for (int e = 0; e < 3; ++e) {
      normal[v[e]] += c;
      start[v[e] + 1] += 2;
    }
  }
  std::vector<glm::dvec3> unit(nv, glm::dvec3(0.0));
  for (std::size_t v = 0; v < nv; ++v) {
    const double len = glm::length(normal[v]);
    if (len > 0.0) unit[v] = normal[v] / len;
  }

  // CSR adjacency: both other corners of each triangle, then each row sorted and made unique
  for (std::size_t v = 0; v < nv; ++v) start[v + 1] += start[v];
  std::vector<std::uint32_t> adj(start[nv]);
  {
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t t = 0; t < nt; ++t) {
      if (degenerate(t)) continue;
      const std::uint32_t* v = idx + 3 * t;
      for (int e = 0; e < 3; ++e) {
        adj[fill[v[e]]++] = v[(e + 1) % 3];
        adj[fill[v[e]]++] = v[(e + 2) % 3];
      }
    }
  }
  std::uint32_t out = 0;
  for (std::size_t v = 0; v < nv; ++v) {
    const auto b = adj.begin() + start[v], e = adj.begin() + start[v + 1];
    std::sort(b, e);
    const auto last = std::unique(b, e);
    start[v] = out;  // rows move down in place: row v begins at or after where it is written
    for (auto it = b; it != last; ++it) adj[out++] = *it;
  }
  start[nv] = out;

  // the two-ring sums, each vertex's ring stamped with its index + 1
  std::vector<std::uint32_t> stamp(nv, 0);
  double sum = 0.0;
  std::size_t measured = 0;
  for (std::size_t v = 0; v < nv; ++v) {
    if (unit[v] == glm::dvec3(0.0)) continue;
    const std::uint32_t mark = std::uint32_t(v + 1);
    stamp[v] = mark;
    glm::dvec3 s = unit[v];
    for (std::uint32_t a = start[v]; a < start[v + 1]; ++a) {
      const std::uint32_t w = adj[a];
      if (stamp[w] != mark) {
        stamp[w] = mark;
        s += unit[w];
      }
      for (std::uint32_t b = start[w]; b < start[w + 1]; ++b) {
        const std::uint32_t x = adj[b];
        if (stamp[x] != mark) {
          stamp[x] = mark;
          s += unit[x];
        }
      }
    }
    const glm::dvec3& n = normal[v];
    sum += std::atan2(glm::length(glm::cross(n, s)), glm::dot(n, s));
    ++measured;
  }
  return measured ? sum / double(measured) * (180.0 / std::numbers::pi) : 0.0;
}

double surface_roughness(const State& s) {
  SurfaceOptions options;
  options.method = SurfaceMethod::MarchingCubes;
  return roughness(extract_surface(s, options));
}

}  // namespace vclay
