// vclay/surface.h — the clay's surface: the iso-surface ρ = ½ of the cell densities
// (MODEL.md §5) as a closed, 2-manifold, outward-oriented indexed triangle mesh, extracted in
// parallel over the grid's 8³ blocks, and re-extracted incrementally while the clay changes.
// Algorithm and guarantees: docs/surface.md.
//
// The density is sampled at the cell centres h·(i+½, j+½, k+½), which are the corners of the
// dual grid; the grid is padded with one layer of empty cells so the mesh is closed. Every
// vertex lies on one edge of the dual grid (a cube edge, or for marching tetrahedra a face or
// body diagonal), and is shared by every triangle around that edge.
#pragma once
#include <cstddef>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>
#include <glm/vec3.hpp>

#include "vclay/state.h"

namespace vclay {

enum class SurfaceMethod {
  MarchingCubes,       // one polygon per boundary loop of a dual cube, ambiguous faces separate ρ ≥ ½ corners
  MarchingTetrahedra,  // six tetrahedra per dual cube along its 0–7 diagonal (as enclosed_volume)
};

struct SurfaceOptions {
  SurfaceMethod method = SurfaceMethod::MarchingCubes;
};

// An indexed triangle mesh in world units. All per-vertex arrays have the same length.
struct SurfaceMesh {
  std::vector<glm::vec3> positions;   // world units
  std::vector<glm::vec3> normals;     // unit, outward: −∇ρ (central differences, trilinear)
  std::vector<glm::vec3> colours;     // r, g, b ∈ [0,1], ρ-weighted along the vertex's edge
  std::vector<float> fluidity;        // f ∈ [0,1], ρ-weighted along the vertex's edge
  std::vector<std::uint32_t> indices; // 3 per triangle, counter-clockwise seen from outside

  std::size_t vertex_count() const { return positions.size(); }
  std::size_t triangle_count() const { return indices.size() / 3; }
  bool operator==(const SurfaceMesh&) const = default;
};

// The whole surface of `s`. Deterministic: the same mesh (same vertex and triangle order) for
// any number of threads.
SurfaceMesh extract_surface(const State& s, const SurfaceOptions& options = {});

// Keeps the surface of a changing state: per-block meshes, re-extracted only where the cells
// a block reads (its own, and one layer around it) changed. After every update, mesh() equals
// extract_surface(s) exactly.
class Mesher {
 public:
  explicit Mesher(const SurfaceOptions& options = {});
  ~Mesher();
  Mesher(Mesher&&) noexcept;
  Mesher& operator=(Mesher&&) noexcept;

  // Finds the blocks whose density, fluidity or colour changed since the last update (a hash
  // per block over its cells with ρ > 0), re-extracts the blocks that read them, reassembles.
  // A state on another grid starts over.
  const SurfaceMesh& update(const State& s);
  // The same, trusting the caller's list of changed blocks (grid block indices); blocks not
  // listed are assumed unchanged since the last update.
  const SurfaceMesh& update(const State& s, const std::vector<std::uint32_t>& changed_blocks);

  const SurfaceMesh& mesh() const;
  std::size_t last_remeshed_blocks() const;  // blocks re-extracted by the last update

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---- checks on meshes (used after simplification, and by the tests) ----

struct MeshTopology {
  std::size_t boundary_edges = 0;       // edges used by one triangle
  std::size_t nonmanifold_edges = 0;    // edges used by more than two triangles
  std::size_t misoriented_edges = 0;    // edges whose two triangles traverse it the same way
  std::size_t nonmanifold_vertices = 0; // vertices whose triangles form more than one fan
  std::size_t degenerate_triangles = 0; // triangles with a repeated vertex index
  std::size_t unused_vertices = 0;      // vertices no triangle uses
  // closed, 2-manifold (edges and vertices) and consistently oriented
  bool closed_manifold() const {
    return boundary_edges == 0 && nonmanifold_edges == 0 && misoriented_edges == 0 && nonmanifold_vertices == 0 &&
           degenerate_triangles == 0;
  }
};
MeshTopology mesh_topology(const std::vector<std::uint32_t>& indices, std::size_t vertex_count);

// Signed volume enclosed by a closed mesh (divergence theorem), world units³; positive when
// the triangles face outward.
double mesh_volume(const SurfaceMesh& m);

// Euler characteristic V − E + F of the triangles (2 per closed genus-0 piece).
long euler_characteristic(const SurfaceMesh& m);

// Pairs (t, u), t < u, of triangles that share no vertex and yet meet (touching counts):
// Open3D's is_self_intersecting criterion, at most `max_pairs` of them. Near-linear (a
// uniform grid of cells two mean edges wide); src/surface/simplify.cpp.
std::vector<std::pair<std::uint32_t, std::uint32_t>> self_intersections(const SurfaceMesh& m, std::size_t max_pairs = SIZE_MAX);

// ---- roughness (src/surface/roughness.cpp; docs/surface.md, "Roughness") ----

// The mean over the mesh's vertices of the angle, in degrees, between a vertex's
// area-weighted normal n (the sum of its triangles' un-normalised cross products, not the
// mesh's gradient normals) and the sum of the unit n of the vertices within two edge rings
// of it, itself included. Low (a few degrees) for smooth shapes, high for lumps, ripples and
// staircases. Vertices whose n is zero are left out (neither measured nor summed); 0 for a
// mesh with no vertex measured. Deterministic, serial, linear in the mesh's size.
double roughness(const SurfaceMesh& m);
// The roughness of the ½ iso-surface of `s` by marching cubes: roughness(extract_surface(s)).
double surface_roughness(const State& s);

// ---- simplification (meshoptimizer) ----

struct SimplifyReport {
  double ratio = 1.0;   // triangles kept / triangles given
  bool closed = true;   // the result is closed, manifold and oriented (mesh_topology)
  bool self_intersecting = false;  // two triangles of the result meet (self_intersections)
  int attempts = 0;     // simplification passes tried
};

// Reduces `m` toward `ratio` × its triangles (0 ≤ ratio ≤ 1) by edge collapses that keep the
// attributes of the surviving vertices, in passes of at most 30 %, each checked with
// mesh_topology and self_intersections: a pass that would open the mesh, make it
// non-manifold or make two triangles meet is retried milder, and the reduction stops at the
// last good mesh (report.ratio says how far it got). A mesh free of self-intersections stays so.
SurfaceMesh simplify_surface(const SurfaceMesh& m, double ratio, SimplifyReport* report = nullptr);

}  // namespace vclay
