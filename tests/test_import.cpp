// Mesh import (src/io/import.cpp, cli/import.cpp, cli/info.cpp): spot becomes clay of its own
// volume, open meshes still fill, vertex colours reach the colour channel, every format gives
// the same clay, bad files and absurd grids are errors naming the file, `vclay info` reports
// what the document holds.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>
#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "support.h"
#include <nlohmann/json.hpp>

#include "run_vclay.h"
#include "temp_dir.h"
#include "vclay/document.h"
#include "vclay/import.h"
#include "vclay/measure.h"
#include "vclay/mesh_export.h"

namespace vclay {
namespace {

// the project's test meshes, ../shared beside the checkout (as in CI)
const std::string kMeshes = std::string(VCLAY_SOURCE_DIR) + "/../shared/data/meshes";

bool have(const std::string& path) { return std::filesystem::exists(path); }

template <class T>
T ok(Result<T> r) {
  if (const InputError* e = std::get_if<InputError>(&r)) {
    ADD_FAILURE() << e->text();
    return T{};
  }
  return std::move(std::get<T>(r));
}
template <class T>
InputError error_of(const Result<T>& r) {
  if (const InputError* e = std::get_if<InputError>(&r)) return *e;
  return InputError{"", "", "accepted"};
}

// The mesh's own volume by the divergence theorem: Σ a·(b × c) / 6 over its triangles.
double signed_volume(const ImportedMesh& m) {
  double v = 0.0;
  for (const glm::uvec3& t : m.triangles)
    v += glm::dot(glm::dvec3(m.positions[t.x]), glm::cross(glm::dvec3(m.positions[t.y]), glm::dvec3(m.positions[t.z])));
  return v / 6.0;
}

double clay_volume(const State& s) { return total_mass(s) * s.grid.cell * s.grid.cell * s.grid.cell; }

// "128 cells across": the longest side spans 128 cells, so --grid 136 (128 + the two margins).
TEST(ImportMesh, SpotAt128CellsKeepsItsVolume) {
  const std::string path = kMeshes + "/spot.obj";
  if (!have(path)) VCLAY_MISSING(path << " missing");
  ImportedMesh m = ok(read_mesh(path));
  EXPECT_EQ(m.triangles.size(), 23062u);
  EXPECT_EQ(m.boundary_edges, 0u);  // closed
  FittedGrid f = ok(fit_grid(m, ImportFit{136, {}, {}}));
  EXPECT_EQ(std::max({f.grid.size.x, f.grid.size.y, f.grid.size.z}), 136);
  EXPECT_EQ(f.grid.cell, 1.0);
  EXPECT_DOUBLE_EQ(f.placement.scale, 128.0 / m.longest_side());
  ClayReport report;
  State s = ok(mesh_to_clay(m, f.grid, f.placement, {}, &report));
  EXPECT_EQ(report.inside, InsideTest::FloodFill);
  const double want = signed_volume(m) * std::pow(f.placement.scale, 3);
  EXPECT_GT(want, 1e5);
  EXPECT_NEAR(clay_volume(s), want, 0.02 * want);
  // the margin: 4 empty cells (up to rounding of the surface's half cell) on every side
  for (int k = 0; k < s.grid.size.z; ++k)
    for (int j = 0; j < s.grid.size.y; ++j)
      for (int i = 0; i < s.grid.size.x; ++i) {
        const bool margin = std::min({i, j, k}) < 3 || i >= s.grid.size.x - 3 || j >= s.grid.size.y - 3 || k >= s.grid.size.z - 3;
        if (margin) {
          ASSERT_EQ(s.density[s.grid.index(i, j, k)], 0.0f) << i << "," << j << "," << k;
        }
      }
  EXPECT_EQ(s.initial_mass, total_mass(s));
  EXPECT_EQ(s.step, 0);
}

// The other meshes of the data folder (closed): clay volume within 2 % at 64 cells across.
TEST(ImportMesh, SphereTorusLowSpotVolumes) {
  for (const char* name : {"sphere.obj", "torus.obj", "spot_low_resolution.obj"}) {
    const std::string path = kMeshes + "/" + name;
    if (!have(path)) VCLAY_MISSING(path << " missing");
    ImportedMesh m = ok(read_mesh(path));
    EXPECT_EQ(m.boundary_edges, 0u) << name;
    FittedGrid f = ok(fit_grid(m, ImportFit{64, {}, {}}));
    State s = ok(mesh_to_clay(m, f.grid, f.placement));
    const double want = signed_volume(m) * std::pow(f.placement.scale, 3);
    EXPECT_NEAR(clay_volume(s), want, 0.02 * want) << name;
  }
}

// cube_no_bottom.obj is open (its bottom face missing): the ray vote still fills it.
TEST(ImportMesh, OpenCubeFills) {
  const std::string path = kMeshes + "/cube_no_bottom.obj";
  if (!have(path)) VCLAY_MISSING(path << " missing");
  ImportedMesh m = ok(read_mesh(path));
  EXPECT_GT(m.boundary_edges, 0u);
  EXPECT_EQ(m.longest_side(), 2.0);
  FittedGrid f = ok(fit_grid(m, ImportFit{40, {}, {}}));
  EXPECT_EQ(f.grid.size, glm::ivec3(40));
  ClayReport report;
  State s = ok(mesh_to_clay(m, f.grid, f.placement, {}, &report));
  EXPECT_EQ(report.inside, InsideTest::RayVote);
  EXPECT_NEAR(clay_volume(s), 32.0 * 32 * 32, 0.02 * 32 * 32 * 32);
  // solid: every cell of the cube's interior is full
  for (int k = 5; k < 35; ++k)
    for (int j = 5; j < 35; ++j)
      for (int i = 5; i < 35; ++i) ASSERT_EQ(s.density[s.grid.index(i, j, k)], 1.0f) << i << "," << j << "," << k;
}

// mesh_to_clay reports its progress, during OpenVDB's distance computation too, and stops
// there when cancelled; reporting changes nothing in the clay.
TEST(ImportMesh, ProgressAndCancel) {
  const std::string path = kMeshes + "/spot.obj";
  if (!have(path)) VCLAY_MISSING(path << " missing");
  ImportedMesh m = ok(read_mesh(path));
  FittedGrid f = ok(fit_grid(m, ImportFit{72, {}, {}}));
  std::vector<double> seen;
  State with = ok(mesh_to_clay(m, f.grid, f.placement, {}, nullptr, [&](double x) {
    seen.push_back(x);
    return false;
  }));
  ASSERT_GE(seen.size(), 10u);
  EXPECT_EQ(seen.front(), 0.0);
  EXPECT_EQ(seen.back(), 1.0);
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  const auto inside_openvdb = std::count_if(seen.begin(), seen.end(), [](double x) { return x > 0.0 && x < 0.6; });
  EXPECT_GE(inside_openvdb, 3) << "progress while OpenVDB computes the distance";
  State without = ok(mesh_to_clay(m, f.grid, f.placement));
  EXPECT_EQ(with.density, without.density);

  // cancelled a fifth of the way: the error comes from inside the distance computation
  int calls = 0, after_cancel = 0;
  bool cancelled = false;
  Result<State> r = mesh_to_clay(m, f.grid, f.placement, {}, nullptr, [&](double x) {
    ++calls;
    if (cancelled) ++after_cancel;
    cancelled = cancelled || x >= 0.2;
    EXPECT_LE(x, 0.6);
    return cancelled;
  });
  ASSERT_TRUE(std::holds_alternative<InputError>(r));
  EXPECT_EQ(std::get<InputError>(r).message, "cancelled");
  EXPECT_TRUE(cancelled);
  EXPECT_EQ(after_cancel, 0);
  EXPECT_GE(calls, 2);
}

// A lone triangle encloses nothing: an error, not an empty grid.
TEST(ImportMesh, SheetIsAnError) {
  test::TempDir dir;
  test::write_text(dir / "flat.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  ImportedMesh m = ok(read_mesh(dir / "flat.obj"));
  FittedGrid f = ok(fit_grid(m, ImportFit{20, {}, {}}));
  InputError e = error_of(mesh_to_clay(m, f.grid, f.placement));
  EXPECT_EQ(e.file, dir / "flat.obj");
  EXPECT_NE(e.message.find("the mesh gives no clay"), std::string::npos) << e.text();
}

// A cube [−1, 1]³ as a surface mesh: 8 corners coloured by their z (red below, blue above).
SurfaceMesh cube_mesh() {
  SurfaceMesh m;
  for (int v = 0; v < 8; ++v) {
    glm::vec3 p(v & 1 ? 1 : -1, v & 2 ? 1 : -1, v & 4 ? 1 : -1);
    m.positions.push_back(p);
    m.normals.push_back(glm::normalize(p));
    m.colours.push_back(p.z > 0 ? glm::vec3(0, 0, 1) : glm::vec3(1, 0, 0));
    m.fluidity.push_back(0.0f);
  }
  // two counter-clockwise triangles per face, seen from outside
  const unsigned quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) m.indices.insert(m.indices.end(), {q[0], q[1], q[2], q[0], q[2], q[3]});
  return m;
}

TEST(ImportMesh, EveryFormatGivesTheSameClay) {
  test::TempDir dir;
  const SurfaceMesh cube = cube_mesh();
  double first_mass = 0.0;
  for (const char* ext : {"obj", "ply", "stl", "glb"}) {
    SCOPED_TRACE(ext);
    const std::string path = dir / (std::string("cube.") + ext);
    ASSERT_EQ(write_mesh(cube, path, *mesh_format_of(path)), "");
    ImportedMesh m = ok(read_mesh(path));
    EXPECT_EQ(m.positions.size(), 8u);  // STL's unshared corners are merged
    EXPECT_EQ(m.triangles.size(), 12u);
    EXPECT_EQ(m.boundary_edges, 0u);
    EXPECT_EQ(m.lo, glm::dvec3(-1));
    EXPECT_EQ(m.hi, glm::dvec3(1));
    EXPECT_EQ(m.colours.empty(), std::string(ext) == "stl");  // STL has no colours
    FittedGrid f = ok(fit_grid(m, ImportFit{28, {}, {}}));
    EXPECT_EQ(f.grid.size, glm::ivec3(28));
    State s = ok(mesh_to_clay(m, f.grid, f.placement));
    const double mass = total_mass(s);
    EXPECT_NEAR(mass, 20.0 * 20 * 20, 1e-3 * 8000);
    if (first_mass == 0.0) first_mass = mass;
    EXPECT_NEAR(mass, first_mass, 1e-6 * first_mass);
  }
}

// OBJ `v x y z r g b` and PLY red/green/blue: the clay's colour follows the vertices'.
TEST(ImportMesh, VertexColoursReachTheClay) {
  test::TempDir dir;
  std::string obj, ply = "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
                         "property uchar red\nproperty uchar green\nproperty uchar blue\nelement face 12\n"
                         "property list uchar int vertex_indices\nend_header\n";
  const SurfaceMesh cube = cube_mesh();
  for (int v = 0; v < 8; ++v) {
    const glm::vec3 p = cube.positions[v], c = cube.colours[v];
    obj += "v " + std::to_string(p.x) + " " + std::to_string(p.y) + " " + std::to_string(p.z) + " " + std::to_string(c.r) + " " +
           std::to_string(c.g) + " " + std::to_string(c.b) + "\n";
    ply += std::to_string(p.x) + " " + std::to_string(p.y) + " " + std::to_string(p.z) + " " + std::to_string(int(c.r * 255)) + " " +
           std::to_string(int(c.g * 255)) + " " + std::to_string(int(c.b * 255)) + "\n";
  }
  for (std::size_t t = 0; t < cube.indices.size(); t += 3) {
    obj += "f " + std::to_string(cube.indices[t] + 1) + " " + std::to_string(cube.indices[t + 1] + 1) + " " +
           std::to_string(cube.indices[t + 2] + 1) + "\n";
    ply += "3 " + std::to_string(cube.indices[t]) + " " + std::to_string(cube.indices[t + 1]) + " " + std::to_string(cube.indices[t + 2]) + "\n";
  }
  test::write_text(dir / "cube.obj", obj);
  test::write_text(dir / "cube.ply", ply);
  for (const char* name : {"cube.obj", "cube.ply"}) {
    SCOPED_TRACE(name);
    ImportedMesh m = ok(read_mesh(dir / name));
    ASSERT_EQ(m.colours.size(), 8u);
    FittedGrid f = ok(fit_grid(m, ImportFit{24, {}, {}}));  // the cube spans cells 4…19
    ClayReport report;
    State s = ok(mesh_to_clay(m, f.grid, f.placement, {}, &report));
    EXPECT_GT(report.coloured_cells, 1000u);
    auto colour = [&](int i, int j, int k) {
      const std::size_t c = s.grid.index(i, j, k);
      return glm::vec3(s.props[kColour][c], s.props[kColour + 1][c], s.props[kColour + 2][c]);
    };
    // bottom layer red, top layer blue, the middle (z = 12 of 4…20) half and half
    EXPECT_NEAR(glm::length(colour(12, 12, 4) - glm::vec3(1, 0, 0)), 0.0f, 0.08f);
    EXPECT_NEAR(glm::length(colour(12, 12, 19) - glm::vec3(0, 0, 1)), 0.0f, 0.08f);
    EXPECT_NEAR(colour(4, 12, 12).r, colour(4, 12, 12).b, 0.1f);
    EXPECT_NEAR(colour(4, 12, 12).r + colour(4, 12, 12).b, 1.0f, 0.02f);
    // the deep interior takes the colour of the nearest surface: never the default clay tone
    EXPECT_NEAR(colour(12, 12, 6).r, 1.0f, 0.1f);
    EXPECT_NEAR(colour(12, 12, 17).b, 1.0f, 0.1f);
    // empty cells keep the default
    EXPECT_EQ(colour(1, 1, 1), glm::vec3(kClayColour[0], kClayColour[1], kClayColour[2]));
  }
}

// ---- bad input ----

TEST(ImportErrors, BadFilesNameTheFile) {
  test::TempDir dir;
  const SurfaceMesh cube = cube_mesh();
  ASSERT_EQ(write_mesh(cube, dir / "good.stl", MeshFormat::Stl), "");
  ASSERT_EQ(write_mesh(cube, dir / "good.ply", MeshFormat::Ply), "");
  const std::string stl = test::read_text(dir / "good.stl"), ply = test::read_text(dir / "good.ply");
  test::write_text(dir / "short.stl", stl.substr(0, stl.size() - 30));
  test::write_text(dir / "tiny.stl", stl.substr(0, 50));
  test::write_text(dir / "short.ply", ply.substr(0, ply.size() - 40));
  std::string huge = ply;  // a header that declares 4 billion vertices
  huge.replace(huge.find("element vertex 8"), 16, "element vertex 4000000000");
  test::write_text(dir / "huge.ply", huge);
  // a mangled ASCII header (found by fuzz_mesh) on which assimp allocated over 2 GB
  test::write_text(dir / "mangled.ply", "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproper\xaey uch0 1 0\n"
                                        "end_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n");
  // faces of no vertices under a face list the loader declared polygons (found by fuzz_mesh):
  // assimp's triangulation aborted on it
  test::write_text(dir / "noverts.ply", "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                                        "property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
                                        "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n0 0\n3 0 1 3\n3 0 3 2\n");
  // glTF whose declared sizes exceed their data (a GLB chunk claiming 4 GB found by fuzz_mesh
  // made assimp allocate it)
  std::string glb("glTF\x02\0\0\0\0\0\0\0\x08\0\0\0JSON{}      ", 28);
  glb[8] = char(glb.size());
  test::write_text(dir / "ok-header.glb", glb);
  glb[8] = char(200);
  test::write_text(dir / "length.glb", glb);
  glb[8] = char(glb.size());
  glb[12] = '\xff', glb[15] = '\x7f';
  test::write_text(dir / "chunk.glb", glb);
  test::write_text(dir / "buffer.gltf", R"({"asset": {"version": "2.0"}, "buffers": [{"byteLength": 4000000000,
                                            "uri": "data:application/octet-stream;base64,AAAAAAAA"}]})");
  test::write_text(dir / "accessor.gltf", R"({"asset": {"version": "2.0"}, "buffers": [{"byteLength": 6, "uri": "data:;base64,AAAAAAAA"}],
    "bufferViews": [{"buffer": 0, "byteLength": 6}], "accessors": [{"bufferView": 0, "componentType": 5121, "count": 100000000, "type": "SCALAR"}]})");
  test::write_text(dir / "badtype.ply", "ply\nformat ascii 1.0\nelement vertex 4\nproperty flo x\nend_header\n");
  const std::string tet = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n";
  test::write_text(dir / "range.obj", tet + "f 1 2 3\nf 1 2 4\nf 1 3 9\nf 2 3 4\n");
  test::write_text(dir / "nan.obj", "v 0 0 0\nv 1 0 0\nv 0 1 nan\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n");
  test::write_text(dir / "inf.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 -inf\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n");
  test::write_text(dir / "points.obj", tet);
  test::write_text(dir / "empty.obj", "");
  test::write_text(dir / "text.glb", "this is not a glTF file at all, only text");
  struct Bad {
    const char* file;
    const char* fragment;
  };
  const Bad cases[] = {
      {"short.stl", "truncated or corrupt binary STL: the header declares 12 triangles (684 bytes) but the file has 654 bytes"},
      {"tiny.stl", "truncated binary STL: 50 bytes"},
      {"short.ply", "cannot read as a mesh"},
      {"huge.ply", "truncated PLY: the header declares elements needing at least"},
      {"mangled.ply", "PLY header line 5: expected format, comment, obj_info, element, property or end_header"},
      {"noverts.ply", "mesh 0, face 1: no vertices (expected at least 1)"},
      {"ok-header.glb", "cannot read as a mesh"},
      {"length.glb", "truncated or corrupt GLB: the header declares 200 bytes but the file has 28"},
      {"chunk.glb", "truncated GLB: the JSON chunk declares 2130706687 bytes, the file has 8 after its header"},
      {"buffer.gltf", "glTF buffer 0 declares 4000000000 bytes but its data holds 8"},
      {"accessor.gltf", "glTF accessor 0: 100000000 elements need 100000000 bytes, its bufferView has 6"},
      {"badtype.ply", "PLY header line 4: expected 'property TYPE NAME' with a known type"},
      {"range.obj", "out of range"},
      {"nan.obj", "a vertex has a non-finite coordinate (nan)"},
      {"inf.obj", "a vertex has a non-finite coordinate (-inf)"},
      {"points.obj", "cannot read as a mesh"},
      {"empty.obj", "empty file"},
      {"text.glb", "not a GLB file: expected the magic 'glTF' at byte 0"},
      {"missing.obj", "no such file"},
  };
  for (const Bad& b : cases) {
    InputError e = error_of(read_mesh(dir / b.file));
    EXPECT_EQ(e.file, dir / b.file);
    EXPECT_NE(e.message.find(b.fragment), std::string::npos) << b.file << ": " << e.text();
  }
}

TEST(ImportErrors, FitRefusesAbsurdGridsBeforeAllocating) {
  ImportedMesh m;
  m.path = "m.obj";
  m.lo = glm::dvec3(-1, -1, -1);
  m.hi = glm::dvec3(1, 0.5, 1);
  auto message = [&](const ImportFit& fit) { return error_of(fit_grid(m, fit)).text(); };
  // 2 / 0.0001 = 20000 cells per axis: about 150 TiB of grids
  EXPECT_NE(message({{}, 0.0001, {}}).find("m.obj: --cell: the grid would be 20008×15008×20008 cells"), std::string::npos)
      << message({{}, 0.0001, {}});
  EXPECT_NE(message({40, {}, 2.0}).find("--grid and --size cannot be combined"), std::string::npos);
  EXPECT_NE(message({40, 1.0, {}}).find("--grid and --cell cannot be combined"), std::string::npos);
  EXPECT_NE(message({}).find("one of --grid, --cell or --size is required"), std::string::npos);
  EXPECT_NE(message({8, {}, {}}).find("expected a grid of 9 to 512 cells, got 8"), std::string::npos);
  EXPECT_NE(message({600, {}, {}}).find("got 600"), std::string::npos);
  EXPECT_NE(message({{}, -1.0, {}}).find("expected a positive cell size"), std::string::npos);
  EXPECT_NE(message({{}, {}, 600.0}).find("--size: the grid would be 608×458×608"), std::string::npos);

  // the three fits: --cell keeps mesh units, --size scales, both together use the cell
  FittedGrid cell = ok(fit_grid(m, ImportFit{{}, 0.25, {}}));
  EXPECT_EQ(cell.grid.size, glm::ivec3(16, 14, 16));
  EXPECT_EQ(cell.grid.cell, 0.25);
  EXPECT_EQ(cell.placement.scale, 1.0);
  EXPECT_EQ(cell.placement.centre, glm::dvec3(2.0, 1.75, 2.0));
  FittedGrid size = ok(fit_grid(m, ImportFit{{}, {}, 30.0}));
  EXPECT_EQ(size.grid.size, glm::ivec3(38, 31, 38));
  EXPECT_EQ(size.grid.cell, 1.0);
  EXPECT_EQ(size.placement.scale, 15.0);
  FittedGrid both = ok(fit_grid(m, ImportFit{{}, 0.5, 30.0}));
  EXPECT_EQ(both.grid.size, glm::ivec3(68, 53, 68));
  EXPECT_EQ(both.placement.scale, 15.0);
}

// ---- the commands ----

TEST(ImportCli, ImportInfoAndScale) {
  const std::string spot = kMeshes + "/spot_low_resolution.obj";
  if (!have(spot)) VCLAY_MISSING(spot << " missing");
  test::TempDir dir;
  const std::string out = dir / "spot.vdb";
  test::Outcome r = test::vclay(dir, "import '" + spot + "' -o '" + out + "' --grid 48");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out.rfind("vclay: imported spot_low_resolution.obj: grid ", 0), 0u) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1);

  Document d = ok(load_document_full(out));
  ImportedMesh m = ok(read_mesh(spot));
  const float scale = float(40.0 / m.longest_side());
  ASSERT_TRUE(d.extras.import_scale.has_value());
  EXPECT_EQ(*d.extras.import_scale, scale);
  EXPECT_FALSE(d.extras.params.has_value());

  r = test::vclay(dir, "info '" + out + "' --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  const State& s = d.state;
  EXPECT_EQ(j["grid"], nlohmann::json({s.grid.size.x, s.grid.size.y, s.grid.size.z}));
  EXPECT_EQ(j["cells"], s.grid.cells());
  EXPECT_EQ(j["cell"], s.grid.cell);
  EXPECT_EQ(j["step"], 0);
  EXPECT_EQ(j["mass"]["current"].get<double>(), total_mass(s));
  EXPECT_EQ(j["mass"]["initial"].get<double>(), s.initial_mass);
  EXPECT_EQ(j["mass"]["added"].get<double>(), 0.0);
  EXPECT_EQ(j["volume"].get<double>(), total_mass(s));
  EXPECT_EQ(j["import_scale"].get<float>(), scale);
  EXPECT_EQ(j["channels"], nlohmann::json::parse(R"([{"name": "fluidity", "components": 1}, {"name": "colour", "components": 3}])"));
  EXPECT_TRUE(j["tools"].is_null());
  // the clay's box: the mesh (40 cells along its longest side) inside the 4-cell margins
  const std::vector<int> lo = j["bbox"]["cells_min"], hi = j["bbox"]["cells_max"];
  for (int a = 0; a < 3; ++a) {
    EXPECT_GE(lo[a], 3);
    EXPECT_LE(lo[a], 4);
    EXPECT_GE(hi[a], s.grid.size[a] - 5);
    EXPECT_LE(hi[a], s.grid.size[a] - 4);
    EXPECT_EQ(j["bbox"]["min"][a].get<double>(), lo[a] * s.grid.cell);
  }
  r = test::vclay(dir, "info '" + out + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("import:    scale "), std::string::npos) << r.out;
}

TEST(ImportCli, BadInputExitsTwo) {
  test::TempDir dir;
  test::write_text(dir / "range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 9\nf 2 3 4\n");
  test::write_text(dir / "tet.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
  const std::string out = "-o '" + (dir / "x.vdb") + "'";
  struct Case {
    std::string args, fragment;
  };
  const Case cases[] = {
      {"import '" + (dir / "range.obj") + "' " + out + " --grid 20", dir / "range.obj" + ": "},
      {"import '" + (dir / "tet.obj") + "' " + out + " --cell 0.0001", dir / "tet.obj" + ": --cell: the grid would be"},
      {"import '" + (dir / "tet.obj") + "' " + out + " --grid 20 --size 3", "--grid and --size cannot be combined"},
      {"import '" + (dir / "tet.obj") + "' " + out + " --grid 20 --cell 3", "--grid excludes --cell"},
      {"import '" + (dir / "tet.obj") + "' " + out, "one of --grid, --cell or --size is required"},
      {"import '" + (dir / "none.obj") + "' " + out + " --grid 20", dir / "none.obj" + ": no such file"},
      {"info '" + (dir / "tet.obj") + "'", dir / "tet.obj" + ": "},
  };
  for (const Case& c : cases) {
    test::Outcome r = test::vclay(dir, c.args);
    EXPECT_EQ(r.status, 2) << c.args;
    EXPECT_EQ(r.err.rfind("vclay: error: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(c.fragment), std::string::npos) << c.args << ": " << r.err;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "x.vdb"));
  // the tetrahedron itself imports
  test::Outcome r = test::vclay(dir, "import '" + (dir / "tet.obj") + "' " + out + " --size 12 --cell 0.5");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "x.vdb"));
}

}  // namespace
}  // namespace vclay
