// vclay/import.h — meshes (OBJ, PLY, STL, glTF/GLB) into clay (docs/import.md).
//
// read_mesh reads a file through assimp and checks everything in it (finite coordinates,
// indices in range, at least one triangle, bounded sizes); mesh_to_clay voxelises it with
// OpenVDB's mesh-to-volume conversion: each cell's density is the fraction of it inside the
// surface, clamp(½ − d/h, 0, 1) of the signed distance d from its centre, and vertex colours
// go into the colour channel. Mesh files are untrusted: every problem is an InputError
// naming the file and what is wrong.
#pragma once
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>
#include <glm/vec3.hpp>

#include "vclay/scene.h"
#include "vclay/state.h"

namespace vclay {

// A triangle mesh as read from a file, in its own units.
struct ImportedMesh {
  std::string path;                     // the file it came from (for messages)
  std::vector<glm::vec3> positions;     // mesh units; identical positions merged into one vertex
  std::vector<glm::vec3> colours;       // r, g, b ∈ [0,1] per vertex; empty when the file has none
  std::vector<glm::uvec3> triangles;    // vertex indices, each < positions.size()
  std::size_t boundary_edges = 0;       // edges with one triangle only: 0 for a closed mesh
  glm::dvec3 lo{0.0}, hi{0.0};          // bounding box of the positions (mesh units)

  double longest_side() const;
};

// Bounds on what read_mesh accepts (memory stays bounded on hostile files).
inline constexpr std::size_t kMaxMeshFileBytes = std::size_t(1) << 30;  // 1 GiB
inline constexpr std::size_t kMaxMeshTriangles = 20'000'000;
inline constexpr double kMaxMeshCoordinate = 1e15;                      // |x|, mesh units

// Reads every triangle of every mesh in the file (quads and polygons triangulated, node
// transforms applied, points and lines ignored), with per-vertex colours when the file has
// them (OBJ `v x y z r g b`, PLY red/green/blue, glTF COLOR_0).
Result<ImportedMesh> read_mesh(const std::string& path);

// How `vclay import` sizes the grid (docs/import.md, "Grid fitting"): exactly one of `grid`
// and `cell`, or `size` alone, or `cell` with `size`.
struct ImportFit {
  std::optional<int> grid;     // the longest side spans grid − 8 cells of edge 1
  std::optional<double> cell;  // cell edge H: mesh units kept (unless `size`)
  std::optional<double> size;  // the longest side becomes `size` world units (cell 1 unless `cell`)
};

// Where a mesh goes in the world: world = scale·(p − mesh centre) + centre, the mesh centre
// being the middle of its bounding box.
struct Placement {
  double scale = 1.0;          // world units per mesh unit
  glm::dvec3 centre{0.0};      // world position of the mesh's bounding-box centre
};

struct FittedGrid {
  GridSpec grid;
  Placement placement;
};

inline constexpr int kImportMargin = 4;  // empty cells around the mesh's bounding box, each side

// The grid of an import: the mesh's bounding box (scaled) plus kImportMargin cells on every
// side, the mesh centred in it. Errors (bad combinations, grids over 512 cells per axis or
// 2^27 cells) name the option; nothing is allocated.
Result<FittedGrid> fit_grid(const ImportedMesh& mesh, const ImportFit& fit);

// How mesh_to_clay decided what is inside.
enum class InsideTest {
  FloodFill,    // closed mesh: OpenVDB's sign (cells not reachable from outside)
  RayVote,      // open mesh: OpenVDB's sign, or at least 4 of 6 axis rays crossing the surface an odd number of times
};

struct ClayReport {
  InsideTest inside = InsideTest::FloodFill;
  std::size_t coloured_cells = 0;   // clay cells whose colour came from the mesh
};

// Progress of mesh_to_clay: called with the fraction done (0 to 1, never decreasing), from
// whichever thread gets there (never two at once); returning true cancels the conversion.
using ImportProgress = std::function<bool(double fraction)>;

// The clay of `mesh` placed by `placement` on `grid`: density = coverage by the solid,
// colour interpolated from the nearest triangle's vertices when the mesh has colours (the
// default clay tone otherwise), other properties at their defaults; mass accounting started.
// An error when the mesh, placed, is too large to voxelise (over 1024 cells across) or gives
// no clay at all (it encloses no volume inside the grid). `progress`, when given, is told how
// far the conversion is, during OpenVDB's distance computation too, and may cancel it: the
// result is then the error "cancelled", within a fraction of a second.
Result<State> mesh_to_clay(const ImportedMesh& mesh, const GridSpec& grid, const Placement& placement,
                           const std::vector<Channel>& extra_channels = {}, ClayReport* report = nullptr,
                           const ImportProgress& progress = {});

}  // namespace vclay
