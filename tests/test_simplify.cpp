// Simplification (src/surface/simplify.cpp): simplified surfaces of example scenes and of
// seeded random fields stay closed, 2-manifold, oriented and free of self-intersections —
// by vclay's own checks and by Open3D's (its manifold tests and its self-intersection test,
// less the coplanar pairs that test reports apart: kOpen3D) — and the self-intersection check
// agrees with Open3D's on meshes that do intersect.
#include <cstdlib>
#include <sstream>
#include <nlohmann/json.hpp>

#include "surface_support.h"
#include "temp_dir.h"
#include "vclay/mesh_export.h"

namespace vclay {
namespace {

// Open3D's self-intersection test reports some pairs of coplanar triangles that do not meet
// (isl-org/Open3D#6462, open): a flat face where the clay meets the grid's floor gives one. The
// script tests each pair it reports that lies in one plane by separating axes (touching counts
// as meeting, as in Open3D), drops the pairs that are apart, and reports how many it dropped;
// watertight is then Open3D's definition (edge- and vertex-manifold, no boundary, no
// self-intersection) with that answer.
const char* kOpen3D = R"(
import json, sys
import numpy as np
import open3d as o3d
o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)

def coplanar_apart(a, b):
    n = np.cross(a[1] - a[0], a[2] - a[0])
    size = np.linalg.norm(n)
    if size == 0.0 or np.max(np.abs((b - a[0]) @ n)) > 1e-9 * size * max(1.0, np.max(np.abs(a))):
        return False
    axis = int(np.argmax(np.abs(n)))
    a2, b2 = np.delete(a, axis, 1), np.delete(b, axis, 1)
    for t in (a2, b2):
        for i in range(3):
            e = t[(i + 1) % 3] - t[i]
            d = np.array([-e[1], e[0]])
            pa, pb = a2 @ d, b2 @ d
            if pa.max() < pb.min() or pb.max() < pa.min():
                return True
    return False

for path in sys.argv[1:]:
    m = o3d.io.read_triangle_mesh(path)
    v, t = np.asarray(m.vertices), np.asarray(m.triangles)
    pairs = np.asarray(m.get_self_intersecting_triangles())
    dropped = sum(1 for i, j in pairs if coplanar_apart(v[t[i]], v[t[j]]))
    crossing = len(pairs) > dropped
    edge, vertex = bool(m.is_edge_manifold(allow_boundary_edges=False)), bool(m.is_vertex_manifold())
    print(json.dumps({"file": path, "triangles": len(m.triangles), "edge_manifold": edge, "vertex_manifold": vertex,
                      "orientable": bool(m.is_orientable()), "self_intersecting": crossing,
                      "coplanar_pairs_apart": dropped, "watertight": edge and vertex and not crossing}), flush=True)
)";

bool open3d_available() {
  static const bool ok = test::python_has("open3d");
  return ok;
}

// Open3D's verdicts on each PLY file, one JSON object per file.
std::vector<nlohmann::json> open3d_verdicts(const test::TempDir& dir, const std::vector<std::string>& files) {
  test::write_text(dir / "o3d.py", kOpen3D);
  std::string cmd = "/usr/bin/python3 '" + (dir / "o3d.py") + "'";
  for (const std::string& f : files) cmd += " '" + f + "'";
  cmd += " >'" + (dir / "o3d.jsonl") + "' 2>'" + (dir / "o3d.err") + "'";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << test::read_text(dir / "o3d.err");
  std::vector<nlohmann::json> out;
  std::istringstream in(test::read_text(dir / "o3d.jsonl"));
  for (std::string line; std::getline(in, line);) out.push_back(nlohmann::json::parse(line));
  EXPECT_EQ(out.size(), files.size());
  return out;
}

// An axis-aligned box [lo, hi] as a closed mesh of 12 outward triangles.
SurfaceMesh box(glm::vec3 lo, glm::vec3 hi) {
  SurfaceMesh m;
  for (int v = 0; v < 8; ++v) {
    m.positions.push_back({v & 1 ? hi.x : lo.x, v & 2 ? hi.y : lo.y, v & 4 ? hi.z : lo.z});
    m.normals.push_back({0, 0, 1});
    m.colours.push_back({0.5f, 0.5f, 0.5f});
    m.fluidity.push_back(0.0f);
  }
  const std::uint32_t quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) m.indices.insert(m.indices.end(), {q[0], q[1], q[2], q[0], q[2], q[3]});
  return m;
}

SurfaceMesh join(SurfaceMesh a, const SurfaceMesh& b) {
  const std::uint32_t base = std::uint32_t(a.vertex_count());
  a.positions.insert(a.positions.end(), b.positions.begin(), b.positions.end());
  a.normals.insert(a.normals.end(), b.normals.begin(), b.normals.end());
  a.colours.insert(a.colours.end(), b.colours.begin(), b.colours.end());
  a.fluidity.insert(a.fluidity.end(), b.fluidity.begin(), b.fluidity.end());
  for (std::uint32_t i : b.indices) a.indices.push_back(base + i);
  return a;
}

TEST(SimplifyChecks, SelfIntersectionsOnSimpleShapes) {
  const SurfaceMesh one = box({0, 0, 0}, {1, 1, 1});
  EXPECT_TRUE(self_intersections(one).empty());  // neighbours share vertices
  EXPECT_TRUE(self_intersections(join(one, box({2, 0, 0}, {3, 1, 1}))).empty());
  EXPECT_TRUE(self_intersections(join(one, box({1.001f, 0, 0}, {2, 1, 1}))).empty());  // a gap of 1e-3
  // interpenetrating boxes: the faces that cross, and only pairs from different boxes
  const auto crossing = self_intersections(join(one, box({0.5f, 0.25f, 0.25f}, {1.5f, 0.75f, 0.75f})));
  EXPECT_GE(crossing.size(), 4u);
  for (const auto& [t, u] : crossing) {
    EXPECT_LT(t, 12u);
    EXPECT_GE(u, 12u);
  }
  // touching faces count (as in Open3D): a box resting on another
  EXPECT_FALSE(self_intersections(join(one, box({0.25f, 0.25f, 1}, {0.75f, 0.75f, 2}))).empty());
  EXPECT_EQ(self_intersections(join(one, box({0.5f, 0.25f, 0.25f}, {1.5f, 0.75f, 0.75f})), 1).size(), 1u);
}

TEST(SimplifyChecks, AgreesWithOpen3D) {
  if (!open3d_available()) VCLAY_MISSING("Open3D (python3-open3d) is not installed");
  test::TempDir dir;
  const SurfaceMesh one = box({0, 0, 0}, {1, 1, 1});
  const std::vector<SurfaceMesh> meshes = {
      one, join(one, box({1.001f, 0, 0}, {2, 1, 1})), join(one, box({0.5f, 0.25f, 0.25f}, {1.5f, 0.75f, 0.75f})),
      join(one, box({0.25f, 0.25f, 1}, {0.75f, 0.75f, 2})), extract_surface(test::blobs_state({20, 18, 16}, 3, 5))};
  std::vector<std::string> files;
  for (std::size_t q = 0; q < meshes.size(); ++q) {
    files.push_back(dir / ("m" + std::to_string(q) + ".ply"));
    ASSERT_EQ(write_mesh(meshes[q], files.back(), MeshFormat::Ply), "");
  }
  const std::vector<nlohmann::json> r = open3d_verdicts(dir, files);
  for (std::size_t q = 0; q < r.size(); ++q) {
    SCOPED_TRACE(r[q].dump());
    EXPECT_EQ(r[q]["self_intersecting"].get<bool>(), !self_intersections(meshes[q], 1).empty());
  }
}

// Surfaces ≤ 50k triangles: example scenes' states and seeded random fields.
std::vector<std::pair<std::string, SurfaceMesh>> surfaces() {
  std::vector<std::pair<std::string, SurfaceMesh>> m;
  m.emplace_back("press", extract_surface(test::scene_state("press", 60)));
  m.emplace_back("twist", extract_surface(test::scene_state("twist", 30)));
  m.emplace_back("bend", extract_surface(test::scene_state("bend", 40)));
  for (unsigned seed : {9u, 21u, 33u})
    m.emplace_back("blobs_" + std::to_string(seed), extract_surface(test::blobs_state({30, 26, 22}, seed, 6)));
  m.emplace_back("blobs_tetrahedra", extract_surface(test::blobs_state({24, 20, 18}, 4, 4), {SurfaceMethod::MarchingTetrahedra}));
  return m;
}

TEST(SimplifyClosed, WatertightManifoldOrientedAndFreeOfSelfIntersections) {
  test::TempDir dir;
  std::vector<std::string> files;
  std::vector<std::size_t> triangles;
  for (const auto& [name, mesh] : surfaces()) {
    ASSERT_LE(mesh.triangle_count(), 50000u) << name;
    ASSERT_TRUE(self_intersections(mesh, 1).empty()) << name << ": the extracted surface itself";
    for (double ratio : {0.5, 0.2}) {
      SimplifyReport rep;
      const SurfaceMesh s = simplify_surface(mesh, ratio, &rep);
      const std::string what = name + " at " + std::to_string(ratio) + ": kept " + std::to_string(rep.ratio) + " in " +
                               std::to_string(rep.attempts) + " passes";
      SCOPED_TRACE(what);
      std::printf("%s, volume %+.2f %%\n", what.c_str(), 100.0 * (mesh_volume(s) / mesh_volume(mesh) - 1.0));
      EXPECT_TRUE(rep.closed);
      EXPECT_FALSE(rep.self_intersecting);
      EXPECT_TRUE(self_intersections(s).empty());
      test::expect_closed_manifold(s, what);
      EXPECT_EQ(euler_characteristic(s), euler_characteristic(mesh));
      // within 5 % at 0.5, 8 % at 0.2; the bent bar, 8 cells thick, loses its corners at a
      // fifth of its triangles (measured −10.4 % before the band rule of issue 14, −0.02 %
      // since: docs/surface.md)
      const double dv = ratio == 0.5 ? 0.05 : name == "bend" ? 0.12 : 0.08;
      EXPECT_NEAR(mesh_volume(s), mesh_volume(mesh), dv * mesh_volume(mesh));
      EXPECT_EQ(double(s.triangle_count()) / double(mesh.triangle_count()), rep.ratio);
      // it still simplifies: under 3/4 of the triangles at 0.5, 1/2 at 0.2; the checks stop
      // the denser tetrahedra mesh sooner (measured 0.85: docs/surface.md)
      const double cap = name == "blobs_tetrahedra" ? 0.9 : ratio == 0.5 ? 0.75 : 0.5;
      EXPECT_LT(rep.ratio, cap);
      files.push_back(dir / (name + "_" + std::to_string(int(ratio * 10)) + ".ply"));
      ASSERT_EQ(write_mesh(s, files.back(), MeshFormat::Ply), "");
      triangles.push_back(s.triangle_count());
    }
  }
  if (!open3d_available()) VCLAY_MISSING("Open3D (python3-open3d) is not installed");
  const std::vector<nlohmann::json> r = open3d_verdicts(dir, files);
  for (std::size_t q = 0; q < r.size(); ++q) {
    SCOPED_TRACE(r[q].dump());
    EXPECT_EQ(r[q]["triangles"], triangles[q]);
    EXPECT_TRUE(r[q]["watertight"]);
    EXPECT_TRUE(r[q]["edge_manifold"]);
    EXPECT_TRUE(r[q]["vertex_manifold"]);
    EXPECT_TRUE(r[q]["orientable"]);
    EXPECT_FALSE(r[q]["self_intersecting"]);
  }
}

}  // namespace
}  // namespace vclay
