// Mesh files (src/io/mesh_export.cpp) checked by a trusted reader, Open3D: every exported
// surface is watertight, edge- and vertex-manifold and orientable, and re-reads with the same
// counts and colours; simplification keeps meshes closed; the `vclay mesh` command and
// `vclay run --mesh`.
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <sys/wait.h>
#include <nlohmann/json.hpp>

#include "surface_support.h"
#include "run_vclay.h"
#include "temp_dir.h"
#include "vclay/document.h"
#include "vclay/mesh_export.h"

namespace vclay {
namespace {

// For each (mesh file, reference colours, flags) prints one JSON line: Open3D's counts and
// verdicts, and the largest difference between the colours it read and the reference.
const char* kChecker = R"(
import json, sys
import numpy as np
import open3d as o3d
o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
for path, ref, self_test in zip(sys.argv[1::3], sys.argv[2::3], sys.argv[3::3]):
    m = o3d.io.read_triangle_mesh(path)
    out = {"file": path, "vertices": len(m.vertices), "triangles": len(m.triangles)}
    if path.endswith(".stl"):
        m.merge_close_vertices(1e-7)
        m.remove_duplicated_vertices()
        out["merged_vertices"] = len(m.vertices)
    out["edge_manifold"] = bool(m.is_edge_manifold(allow_boundary_edges=False))
    out["vertex_manifold"] = bool(m.is_vertex_manifold())
    out["orientable"] = bool(m.is_orientable())
    if self_test == "1":
        out["self_intersecting"] = bool(m.is_self_intersecting())
        out["watertight"] = bool(m.is_watertight())
    if ref != "-":
        # readers may reorder vertices (Open3D's OBJ reader does), and a parser that rounds in
        # the last bit can swap two vertices that a sort by position would order: each vertex
        # read is compared with the reference vertex nearest to it
        want = np.fromfile(ref, dtype=np.float32).reshape(-1, 6).astype(np.float64)
        got = np.hstack([np.asarray(m.vertices), np.asarray(m.vertex_colors)])
        if got.shape == want.shape:
            cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(want[:, :3]))
            tree = o3d.geometry.KDTreeFlann(cloud)
            nearest = np.array([tree.search_knn_vector_3d(v, 1)[1][0] for v in got[:, :3]])
            out["matched_once"] = bool(len(np.unique(nearest)) == len(nearest))
            out["position_error"] = float(np.abs(got[:, :3] - want[nearest, :3]).max())
            out["colour_error"] = float(np.abs(got[:, 3:] - want[nearest, 3:]).max())
        else:
            out["position_error"] = out["colour_error"] = 1e9
            out["matched_once"] = False
    print(json.dumps(out), flush=True)
)";

bool open3d_available() {
  static const bool ok = test::python_has("open3d");
  return ok;
}

struct Check {
  std::string file;
  std::string colours;  // reference colours (raw float32 r g b per vertex), or "-"
  bool self_test = true;
};

// Runs the checker over `checks`; one JSON object per check.
std::vector<nlohmann::json> open3d_check(const test::TempDir& dir, const std::vector<Check>& checks) {
  test::write_text(dir / "check.py", kChecker);
  std::string cmd = "/usr/bin/python3 '" + (dir / "check.py") + "'";
  for (const Check& c : checks) cmd += " '" + c.file + "' '" + c.colours + "' " + (c.self_test ? "1" : "0");
  cmd += " >'" + (dir / "open3d.jsonl") + "' 2>'" + (dir / "open3d.err") + "'";
  const int rc = std::system(cmd.c_str());
  EXPECT_EQ(rc, 0) << test::read_text(dir / "open3d.err");
  std::vector<nlohmann::json> out;
  std::istringstream in(test::read_text(dir / "open3d.jsonl"));
  for (std::string line; std::getline(in, line);) out.push_back(nlohmann::json::parse(line));
  EXPECT_EQ(out.size(), checks.size());
  return out;
}

// positions and colours (as 8-bit for PLY) of the vertices, raw float32 x y z r g b
std::string write_colours(const test::TempDir& dir, const std::string& name, const SurfaceMesh& m, bool bytes) {
  std::vector<float> v;
  for (std::size_t i = 0; i < m.vertex_count(); ++i) {
    for (int q = 0; q < 3; ++q) v.push_back(m.positions[i][q]);
    for (int q = 0; q < 3; ++q) {
      const float c = m.colours[i][q];
      v.push_back(bytes ? std::round(std::clamp(c, 0.0f, 1.0f) * 255.0f) / 255.0f : c);
    }
  }
  std::ofstream(dir / name, std::ios::binary).write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * 4));
  return dir / name;
}

// The meshes the trusted reader checks: random fields and example scenes, all ≤ 50k triangles.
std::vector<std::pair<std::string, SurfaceMesh>> sample_meshes() {
  std::vector<std::pair<std::string, SurfaceMesh>> m;
  m.emplace_back("noise", extract_surface(test::noise_state({12, 10, 9}, 5)));
  m.emplace_back("blobs", extract_surface(test::blobs_state({30, 26, 22}, 9, 6)));
  m.emplace_back("blobs_tetrahedra", extract_surface(test::blobs_state({24, 20, 18}, 4, 4), {SurfaceMethod::MarchingTetrahedra}));
  m.emplace_back("press", extract_surface(test::scene_state("press", 60)));
  m.emplace_back("twist", extract_surface(test::scene_state("twist", 30)));
  return m;
}

TEST(ExportOpen3D, EveryFormatReadsBackWatertightWithItsCountsAndColours) {
  if (!open3d_available()) VCLAY_MISSING("Open3D (python3-open3d) is not installed");
  test::TempDir dir;
  std::vector<Check> checks;
  std::vector<const SurfaceMesh*> meshes;
  std::vector<MeshFormat> formats;
  const auto samples = sample_meshes();
  for (const auto& [name, mesh] : samples) {
    ASSERT_LE(mesh.triangle_count(), 50000u) << name;
    ASSERT_GT(mesh.triangle_count(), 0u) << name;
    for (MeshFormat f : {MeshFormat::Ply, MeshFormat::Obj, MeshFormat::Glb, MeshFormat::Stl}) {
      const char* ext[] = {"ply", "obj", "stl", "glb"};
      const std::string path = dir / (name + "." + ext[int(f)]);
      ASSERT_EQ(write_mesh(mesh, path, f), "") << path;
      std::string ref = "-";
      if (f != MeshFormat::Stl) ref = write_colours(dir, name + "." + ext[int(f)] + ".ref", mesh, f == MeshFormat::Ply);
      checks.push_back({path, ref, true});
      meshes.push_back(&mesh);
      formats.push_back(f);
    }
  }
  std::vector<nlohmann::json> r = open3d_check(dir, checks);
  for (std::size_t q = 0; q < r.size(); ++q) {
    const nlohmann::json& o = r[q];
    SCOPED_TRACE(o.dump());
    EXPECT_EQ(o["triangles"], meshes[q]->triangle_count());
    if (formats[q] == MeshFormat::Stl) {
      EXPECT_GT(o["vertices"], meshes[q]->vertex_count());  // STL shares no vertices
      EXPECT_EQ(o["merged_vertices"], meshes[q]->vertex_count());
    } else {
      EXPECT_EQ(o["vertices"], meshes[q]->vertex_count());
      EXPECT_TRUE(o["matched_once"]);  // every vertex read is a different one of the mesh's
      EXPECT_LE(o["position_error"].get<double>(), 1e-5);  // Open3D's OBJ parser rounds in the last bit
      EXPECT_LE(o["colour_error"].get<double>(), 1e-6);
    }
    EXPECT_TRUE(o["watertight"]);
    EXPECT_TRUE(o["edge_manifold"]);
    EXPECT_TRUE(o["vertex_manifold"]);
    EXPECT_TRUE(o["orientable"]);
    EXPECT_FALSE(o["self_intersecting"]);
  }
}

TEST(ExportSimplify, KeepsTheMeshClosedAndManifold) {
  const bool open3d = open3d_available();
  test::TempDir dir;
  std::vector<Check> checks;
  for (const auto& [name, mesh] : sample_meshes()) {
    if (name == "noise") continue;  // nothing to simplify in noise
    SimplifyReport rep;
    SurfaceMesh s = simplify_surface(mesh, 0.3, &rep);
    SCOPED_TRACE(name + ": kept " + std::to_string(rep.ratio) + " in " + std::to_string(rep.attempts) + " attempts");
    EXPECT_TRUE(rep.closed);
    test::expect_closed_manifold(s, name);
    // meshoptimizer's collapses pinch the denser tetrahedra meshes of small blobs into
    // non-manifold edges early: there the reduction stops sooner (docs/surface.md)
    EXPECT_LT(rep.ratio, name == "blobs_tetrahedra" ? 0.95 : 0.7);
    EXPECT_EQ(double(s.triangle_count()) / double(mesh.triangle_count()), rep.ratio);
    EXPECT_NEAR(mesh_volume(s), mesh_volume(mesh), 0.05 * mesh_volume(mesh));
    EXPECT_EQ(euler_characteristic(s), euler_characteristic(mesh));  // the same topology
    const std::string path = dir / (name + ".ply");
    ASSERT_EQ(write_mesh(s, path, MeshFormat::Ply), "");
    checks.push_back({path, "-", false});  // edge collapses may leave vertices touching other triangles
  }
  if (!open3d) VCLAY_MISSING("Open3D (python3-open3d) is not installed: the simplified meshes were not checked by it");
  for (const nlohmann::json& o : open3d_check(dir, checks)) {
    SCOPED_TRACE(o.dump());
    EXPECT_TRUE(o["edge_manifold"]);
    EXPECT_TRUE(o["vertex_manifold"]);
    EXPECT_TRUE(o["orientable"]);
  }
}

TEST(ExportFiles, FormatsByExtensionAndAtomicFailures) {
  EXPECT_EQ(mesh_format_of("a/b.PLY"), MeshFormat::Ply);
  EXPECT_EQ(mesh_format_of("x.obj"), MeshFormat::Obj);
  EXPECT_EQ(mesh_format_of("x.stl"), MeshFormat::Stl);
  EXPECT_EQ(mesh_format_of("x.glb"), MeshFormat::Glb);
  EXPECT_EQ(mesh_format_of("x.gltf"), std::nullopt);
  EXPECT_EQ(mesh_format_of("x"), std::nullopt);
  test::TempDir dir;
  SurfaceMesh m = extract_surface(test::blobs_state({12, 12, 12}, 1, 2));
  const std::string bad = dir / "missing/dir/x.ply";
  EXPECT_EQ(write_mesh(m, bad, MeshFormat::Ply).rfind("cannot write " + bad + ": ", 0), 0u);
  // a successful write replaces the file and leaves no temporary beside it
  test::write_text(dir / "x.stl", "old");
  EXPECT_EQ(write_mesh(m, dir / "x.stl", MeshFormat::Stl), "");
  EXPECT_EQ(std::filesystem::file_size(dir / "x.stl"), 84 + 50 * m.triangle_count());
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), std::filesystem::directory_iterator{}), 1);
  // binary PLY: the header announces the counts
  ASSERT_EQ(write_mesh(m, dir / "x.ply", MeshFormat::Ply), "");
  const std::string ply = test::read_text(dir / "x.ply");
  EXPECT_NE(ply.find("format binary_little_endian 1.0\n"), std::string::npos);
  EXPECT_NE(ply.find("element vertex " + std::to_string(m.vertex_count()) + "\n"), std::string::npos);
  EXPECT_NE(ply.find("element face " + std::to_string(m.triangle_count()) + "\n"), std::string::npos);
  const std::size_t header = ply.find("end_header\n") + 11;
  EXPECT_EQ(ply.size(), header + 27 * m.vertex_count() + 13 * m.triangle_count());
  // OBJ: v with colour, vn, f with normals
  ASSERT_EQ(write_mesh(m, dir / "x.obj", MeshFormat::Obj), "");
  std::istringstream obj(test::read_text(dir / "x.obj"));
  std::size_t v = 0, vn = 0, f = 0;
  for (std::string line; std::getline(obj, line);) {
    std::istringstream w(line);
    std::string tag;
    w >> tag;
    std::vector<std::string> rest{std::istream_iterator<std::string>(w), {}};
    if (tag == "v") { ++v; EXPECT_EQ(rest.size(), 6u) << line; }
    if (tag == "vn") { ++vn; EXPECT_EQ(rest.size(), 3u) << line; }
    if (tag == "f") { ++f; EXPECT_EQ(rest.size(), 3u) << line; EXPECT_NE(rest[0].find("//"), std::string::npos); }
  }
  EXPECT_EQ(v, m.vertex_count());
  EXPECT_EQ(vn, m.vertex_count());
  EXPECT_EQ(f, m.triangle_count());
}

using test::Outcome;
using test::vclay;

const char* kScene = R"({
  "grid": {"size": [20, 16, 16]},
  "clay": [{"shape": "sphere", "center": [10, 8, 8], "radius": 5, "colour": [0.2, 0.4, 0.6]}],
  "tools": [{"name": "finger", "shape": "sphere", "radius": 2, "grab": false,
             "path": [{"step": 0, "pos": [10, 8, 15]}, {"step": 4, "pos": [10, 8, 12]}]}],
  "steps": 4
})";

TEST(ExportCli, MeshCommandWritesEveryFormatAndStats) {
  test::TempDir dir;
  test::write_text(dir / "scene.json", kScene);
  Outcome r = vclay(dir, "run '" + (dir / "scene.json") + "' --save '" + (dir / "s.vdb") + "' --mesh '" + (dir / "final.ply") +
                             "' --mesh-every 2 --out '" + (dir / "frames") + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  const State s = std::get<State>(load_document(dir / "s.vdb"));
  const SurfaceMesh m = extract_surface(s);
  for (const char* frame : {"mesh_000000.ply", "mesh_000002.ply", "mesh_000004.ply"})
    EXPECT_TRUE(std::filesystem::exists(dir / (std::string("frames/") + frame))) << frame;
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir / "frames"), std::filesystem::directory_iterator{}), 3);
  // the run's final surface and the last frame are the document's surface
  const std::string final_ply = test::read_text(dir / "final.ply");
  EXPECT_EQ(final_ply, test::read_text(dir / "frames/mesh_000004.ply"));
  ASSERT_EQ(write_mesh(m, dir / "again.ply", MeshFormat::Ply), "");
  EXPECT_EQ(final_ply, test::read_text(dir / "again.ply"));

  for (const char* ext : {"ply", "obj", "stl", "glb"}) {
    const std::string out = dir / (std::string("m.") + ext);
    r = vclay(dir, "mesh '" + (dir / "s.vdb") + "' -o '" + out + "' --stats");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(r.err, "");
    nlohmann::json stats = nlohmann::json::parse(r.out);
    EXPECT_EQ(stats.size(), 4u);
    EXPECT_EQ(stats["vertices"], m.vertex_count());
    EXPECT_EQ(stats["triangles"], m.triangle_count());
    EXPECT_GE(stats["ms"].get<double>(), 0.0);
    EXPECT_EQ(stats["roughness_deg"].get<double>(), roughness(m));
    EXPECT_GT(std::filesystem::file_size(out), 84u);
  }
  EXPECT_EQ(test::read_text(dir / "m.ply"), final_ply);
  r = vclay(dir, "mesh '" + (dir / "s.vdb") + "' -o '" + (dir / "small.ply") + "' --simplify 0.5 --stats");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_LT(nlohmann::json::parse(r.out)["triangles"].get<std::size_t>(), m.triangle_count() * 3 / 4);
  // the roughness is the clay's (its marching-cubes surface), whatever is written
  EXPECT_EQ(nlohmann::json::parse(r.out)["roughness_deg"].get<double>(), roughness(m));
  r = vclay(dir, "mesh '" + (dir / "s.vdb") + "' -o '" + (dir / "tets.ply") + "' --method tetrahedra --stats");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["roughness_deg"].get<double>(), roughness(m));
  r = vclay(dir, "mesh '" + (dir / "s.vdb") + "' -o '" + (dir / "quiet.obj") + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out, "");
}

TEST(ExportCli, BenchSurfaceReportsBothTimesAndTheirRatio) {
  test::TempDir dir;
  Outcome r = vclay(dir, "bench surface --sizes 32 --repeat 1 --threads 1");
  ASSERT_EQ(r.status, 0) << r.err;
  std::istringstream in(r.out);
  std::vector<nlohmann::json> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(lines.size(), 2u) << r.out;
  EXPECT_EQ(lines[0]["size"], 32);
  // the same field gives OpenVDB's mesh the same size as vclay's
  EXPECT_EQ(lines[0]["vclay"]["vertices"], lines[0]["openvdb"]["points"]);
  EXPECT_EQ(lines[0]["vclay"]["triangles"], lines[0]["openvdb"]["triangles"]);
  EXPECT_GT(lines[0]["ratio"].get<double>(), 0.0);
  EXPECT_EQ(lines[1]["bench"], "surface_incremental");
  EXPECT_GT(lines[1]["remeshed_blocks"].get<int>(), 0);
}

TEST(ExportCli, BadUsageExitsTwo) {
  test::TempDir dir;
  test::write_text(dir / "scene.json", kScene);
  ASSERT_EQ(vclay(dir, "run '" + (dir / "scene.json") + "' --steps 0 --save '" + (dir / "s.vdb") + "'").status, 0);
  const std::string doc = "'" + (dir / "s.vdb") + "'";
  struct Usage { std::string args, fragment; };
  const Usage cases[] = {
      {"mesh " + doc, "--output is required"},
      {"mesh " + doc + " -o '" + (dir / "x.vtk") + "'", "unknown mesh format"},
      {"mesh '" + (dir / "none.vdb") + "' -o '" + (dir / "x.ply") + "'", "none.vdb"},
      {"mesh " + doc + " -o '" + (dir / "x.ply") + "' --simplify 2", "--simplify"},
      {"run '" + (dir / "scene.json") + "' --mesh-every 2", "--mesh-every requires --out"},
      {"run '" + (dir / "scene.json") + "' --mesh '" + (dir / "x.vtk") + "'", "unknown mesh format"},
  };
  for (const Usage& u : cases) {
    Outcome r = vclay(dir, u.args);
    EXPECT_EQ(r.status, 2) << u.args;
    EXPECT_NE(r.err.find(u.fragment), std::string::npos) << u.args << ": " << r.err;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "x.ply"));
  Outcome r = vclay(dir, "mesh " + doc + " -o '" + (dir / "no/such/dir/x.ply") + "'");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("cannot write"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace vclay
