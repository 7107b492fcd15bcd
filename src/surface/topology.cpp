// Checks on triangle meshes (surface.h): closedness, manifoldness, orientation, volume.
#include <algorithm>
#include <tbb/parallel_sort.h>

#include "vclay/surface.h"

namespace vclay {

MeshTopology mesh_topology(const std::vector<std::uint32_t>& indices, std::size_t vertex_count) {
  MeshTopology t;
  const std::size_t tris = indices.size() / 3;
  // directed half-edges (from, to), sorted by their undirected edge
  struct Half { std::uint32_t lo, hi; bool forward; };
  std::vector<Half> half;
  half.reserve(indices.size());
  std::vector<std::uint8_t> used(vertex_count, 0);
  for (std::size_t f = 0; f < tris; ++f) {
    const std::uint32_t* v = &indices[3 * f];
    if (v[0] == v[1] || v[1] == v[2] || v[0] == v[2]) { ++t.degenerate_triangles; continue; }
    for (int e = 0; e < 3; ++e) {
      std::uint32_t a = v[e], b = v[(e + 1) % 3];
      half.push_back({std::min(a, b), std::max(a, b), a < b});
      used[a] = 1;
    }
  }
  auto key = [](const Half& h) { return (std::uint64_t(h.lo) << 32) | h.hi; };
  tbb::parallel_sort(half.begin(), half.end(), [&](const Half& a, const Half& b) { return key(a) < key(b); });
  for (std::size_t i = 0; i < half.size();) {
    std::size_t j = i;
    while (j < half.size() && key(half[j]) == key(half[i])) ++j;
    if (j - i == 1) ++t.boundary_edges;
    else if (j - i > 2) ++t.nonmanifold_edges;
    else if (half[i].forward == half[i + 1].forward) ++t.misoriented_edges;
    i = j;
  }
  for (std::uint8_t u : used) t.unused_vertices += !u;

  // vertex stars: the triangles around a vertex, linked through shared edges, form one fan
  std::vector<std::uint32_t> count(vertex_count + 1, 0);
  for (std::size_t f = 0; f < tris; ++f)
    for (int e = 0; e < 3; ++e) ++count[indices[3 * f + std::size_t(e)] + 1];
  for (std::size_t v = 0; v < vertex_count; ++v) count[v + 1] += count[v];
  std::vector<std::uint32_t> star(count[vertex_count]);
  std::vector<std::uint32_t> fill(count.begin(), count.end() - 1);
  for (std::size_t f = 0; f < tris; ++f)
    for (int e = 0; e < 3; ++e) star[fill[indices[3 * f + std::size_t(e)]]++] = std::uint32_t(f);
  std::vector<std::uint32_t> parent;
  for (std::size_t v = 0; v < vertex_count; ++v) {
    const std::uint32_t b = count[v], n = count[v + 1] - b;
    if (n == 0) continue;
    // union-find over the star's triangles: two are joined when they share an edge at v
    parent.resize(n);
    for (std::uint32_t q = 0; q < n; ++q) parent[q] = q;
    auto find = [&](std::uint32_t q) {
      while (parent[q] != q) q = parent[q] = parent[parent[q]];
      return q;
    };
    auto others = [&](std::uint32_t f, std::uint32_t out[2]) {
      int k = 0;
      for (int e = 0; e < 3; ++e)
        if (indices[3 * f + std::size_t(e)] != v && k < 2) out[k++] = indices[3 * f + std::size_t(e)];
    };
    for (std::uint32_t p = 0; p < n; ++p)
      for (std::uint32_t q = p + 1; q < n; ++q) {
        std::uint32_t a[2], c[2];
        others(star[b + p], a);
        others(star[b + q], c);
        if (a[0] == c[0] || a[0] == c[1] || a[1] == c[0] || a[1] == c[1]) parent[find(p)] = find(q);
      }
    std::uint32_t roots = 0;
    for (std::uint32_t q = 0; q < n; ++q) roots += find(q) == q;
    t.nonmanifold_vertices += roots > 1;
  }
  return t;
}

double mesh_volume(const SurfaceMesh& m) {
  double v = 0.0;
  for (std::size_t f = 0; f + 2 < m.indices.size(); f += 3) {
    const glm::dvec3 a(m.positions[m.indices[f]]), b(m.positions[m.indices[f + 1]]), c(m.positions[m.indices[f + 2]]);
    v += a.x * (b.y * c.z - b.z * c.y) - a.y * (b.x * c.z - b.z * c.x) + a.z * (b.x * c.y - b.y * c.x);
  }
  return v / 6.0;
}

long euler_characteristic(const SurfaceMesh& m) {
  std::vector<std::uint64_t> edges;
  edges.reserve(m.indices.size());
  for (std::size_t f = 0; f + 2 < m.indices.size(); f += 3)
    for (int e = 0; e < 3; ++e) {
      std::uint64_t a = m.indices[f + std::size_t(e)], b = m.indices[f + std::size_t((e + 1) % 3)];
      edges.push_back(std::min(a, b) << 32 | std::max(a, b));
    }
  tbb::parallel_sort(edges.begin(), edges.end());
  const long e = long(std::unique(edges.begin(), edges.end()) - edges.begin());
  return long(m.vertex_count()) - e + long(m.triangle_count());
}

}  // namespace vclay
