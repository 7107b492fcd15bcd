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
  SurfaceMesh current = m;
  const std::size_t target = std::size_t(double(m.triangle_count()) * std::clamp(ratio, 0.0, 1.0));
  // passes of at most 30 % each, every result checked; a pass that breaks the mesh is retried
  // milder, and the last good mesh is kept when even that fails
  std::vector<std::uint32_t> out;
  double step = 0.7;
  while (current.triangle_count() > target && step < 0.99) {
    ++rep.attempts;
    const std::size_t want = std::max(target, std::size_t(double(current.triangle_count()) * step)) * 3;
    out.resize(current.indices.size());
    // the error bound is left open (1 = the mesh's extent): the ratio asked for decides; a
    // closed mesh has no border, locking it only guards meshes with holes
    const std::size_t n = meshopt_simplify(out.data(), current.indices.data(), current.indices.size(), &current.positions[0].x,
                                           current.vertex_count(), sizeof(glm::vec3), want, 1.0f, meshopt_SimplifyLockBorder);
    SurfaceMesh next = compact(current, std::vector<std::uint32_t>(out.begin(), out.begin() + std::ptrdiff_t(n)));
    const bool reduced = next.triangle_count() > 0 && next.triangle_count() < current.triangle_count();
    if (reduced && mesh_topology(next.indices, next.vertex_count()).closed_manifold()) {
      current = std::move(next);
      step = 0.7;
    } else {
      step = 0.5 * (step + 1.0);  // milder
    }
  }
  rep.ratio = m.triangle_count() ? double(current.triangle_count()) / double(m.triangle_count()) : 1.0;
  rep.closed = mesh_topology(current.indices, current.vertex_count()).closed_manifold();
  if (report) *report = rep;
  return current;
}

}  // namespace vclay
