// Simplification of a surface mesh by meshoptimizer's edge collapses (surface.h), checked
// afterwards: a collapse sequence can pinch a thin part into a non-manifold edge, which the
// check catches and a milder reduction avoids.
#include <algorithm>
#include <meshoptimizer.h>

#include "vclay/surface.h"

namespace vclay {

namespace {

// the vertices `indices` uses, in their original order, with indices renumbered
SurfaceMesh compact(const SurfaceMesh& m, const std::vector<std::uint32_t>& indices) {
  std::vector<std::uint32_t> remap(m.vertex_count(), ~0u);
  for (std::uint32_t v : indices) remap[v] = 0;
  SurfaceMesh out;
  for (std::size_t v = 0; v < m.vertex_count(); ++v) {
    if (remap[v] != 0) continue;
    remap[v] = std::uint32_t(out.positions.size());
    out.positions.push_back(m.positions[v]);
    out.normals.push_back(m.normals[v]);
    out.colours.push_back(m.colours[v]);
    out.fluidity.push_back(m.fluidity[v]);
  }
  out.indices.reserve(indices.size());
  for (std::uint32_t v : indices) out.indices.push_back(remap[v]);
  return out;
}

}  // namespace

SurfaceMesh simplify_surface(const SurfaceMesh& m, double ratio, SimplifyReport* report) {
  SimplifyReport rep;
  SurfaceMesh result = m;
  if (ratio < 1.0 && m.triangle_count() > 0) {
    std::vector<std::uint32_t> out(m.indices.size());
    double r = std::max(ratio, 0.0);
    for (int attempt = 0; attempt < 6; ++attempt, r = 0.5 * (r + 1.0)) {
      ++rep.attempts;
      const std::size_t target = std::size_t(double(m.triangle_count()) * r) * 3;
      // the error bound is left open (1 = the mesh's extent): the ratio asked for decides;
      // a closed mesh has no border, locking it only guards meshes with holes
      const std::size_t n = meshopt_simplify(out.data(), m.indices.data(), m.indices.size(), &m.positions[0].x,
                                             m.vertex_count(), sizeof(glm::vec3), target, 1.0f, meshopt_SimplifyLockBorder);
      SurfaceMesh s = compact(m, std::vector<std::uint32_t>(out.begin(), out.begin() + std::ptrdiff_t(n)));
      if (s.triangle_count() > 0 && mesh_topology(s.indices, s.vertex_count()).closed_manifold()) {
        rep.ratio = double(s.triangle_count()) / double(m.triangle_count());
        result = std::move(s);
        break;
      }
    }
  }
  rep.closed = mesh_topology(result.indices, result.vertex_count()).closed_manifold();
  if (report) *report = rep;
  return result;
}

}  // namespace vclay
