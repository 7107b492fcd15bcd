// The surface (src/surface): exact meshes of tiny grids, closedness, manifoldness and
// orientation on random fields and example scenes, volume, incremental == full, determinism.
#include <algorithm>
#include <map>
#include <mutex>
#include <tbb/global_control.h>
#include <tbb/task_arena.h>
#include <glm/geometric.hpp>

#include "surface_support.h"
#include "vclay/measure.h"

namespace vclay {

namespace test {

State scene_state(const std::string& name, int steps) {
  static std::mutex mutex;
  static std::map<std::pair<std::string, int>, State> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto key = std::make_pair(name, steps);
  auto it = cache.find(key);
  if (it == cache.end()) {
    Scene sc = scene_file(name);
    Engine e(build_state(sc), sc.params, sc.tools);
    for (int n = 0; n < steps; ++n) e.step();
    it = cache.emplace(key, e.release()).first;
  }
  return it->second;
}

}  // namespace test

namespace {

const SurfaceMethod kMethods[] = {SurfaceMethod::MarchingCubes, SurfaceMethod::MarchingTetrahedra};
const char* name(SurfaceMethod m) { return m == SurfaceMethod::MarchingCubes ? "cubes" : "tetrahedra"; }

State box_state(glm::ivec3 size, glm::ivec3 lo, glm::ivec3 hi, double cell = 1.0) {
  return test::field_state(size, cell, [&](int i, int j, int k) {
    return i >= lo.x && j >= lo.y && k >= lo.z && i < hi.x && j < hi.y && k < hi.z ? 1.0 : 0.0;
  });
}

TEST(SurfaceTiny, SingleFullCell) {
  State s = box_state({1, 1, 1}, {0, 0, 0}, {1, 1, 1}, 2.0);
  SurfaceMesh cubes = extract_surface(s, {SurfaceMethod::MarchingCubes});
  EXPECT_EQ(cubes.triangle_count(), 8u);  // an octahedron
  EXPECT_EQ(cubes.vertex_count(), 6u);
  for (std::size_t v = 0; v < cubes.vertex_count(); ++v) {
    // halfway to each neighbour's centre: 1 cell (2 world units) from the centre (1,1,1)
    glm::dvec3 p(cubes.positions[v]);
    EXPECT_NEAR(glm::length(p - glm::dvec3(1.0)), 1.0, 1e-6);
    EXPECT_NEAR(glm::dot(glm::dvec3(cubes.normals[v]), glm::normalize(p - glm::dvec3(1.0))), 1.0, 1e-6);  // outward
  }
  EXPECT_NEAR(mesh_volume(cubes), 4.0 / 3.0, 1e-5);  // an octahedron of radius 1
  SurfaceMesh tets = extract_surface(s, {SurfaceMethod::MarchingTetrahedra});
  EXPECT_EQ(tets.triangle_count(), 24u);  // 6 triangles in the cubes at the 0–7 diagonal's ends, 2 in the others
  EXPECT_EQ(tets.vertex_count(), 14u);    // 6 axis, 6 face-diagonal and 2 body-diagonal edges leave the cell
  EXPECT_NEAR(mesh_volume(tets), enclosed_volume(s), 1e-3 * enclosed_volume(s));
  for (const SurfaceMesh* m : {&cubes, &tets}) test::expect_closed_manifold(*m, "single cell");
}

TEST(SurfaceTiny, TwoByTwoByTwo) {
  State s = box_state({2, 2, 2}, {0, 0, 0}, {2, 2, 2});
  SurfaceMesh m = extract_surface(s);
  // 8 corner cubes × 1 + 12 edge cubes × 2 + 6 face cubes × 2
  EXPECT_EQ(m.triangle_count(), 44u);
  EXPECT_EQ(m.vertex_count(), 24u);
  test::expect_closed_manifold(m, "2x2x2");
  EXPECT_EQ(euler_characteristic(m), 2);
}

TEST(SurfaceTiny, FilledBox) {
  // a 5×4×3 box in a 12×10×9 grid crossing block boundaries: one vertex per boundary face of
  // the box's cells, and a sphere's 2V − 4 triangles
  const glm::ivec3 lo(3, 4, 6), hi(8, 8, 9);
  State s = box_state({12, 10, 9}, lo, hi, 0.5);
  const glm::ivec3 d = hi - lo;
  const std::size_t faces = 2u * std::size_t(d.x * d.y + d.y * d.z + d.z * d.x);
  SurfaceMesh m = extract_surface(s);
  EXPECT_EQ(m.vertex_count(), faces);
  EXPECT_EQ(m.triangle_count(), 2 * faces - 4);
  test::expect_closed_manifold(m, "box");
  // the box's faces lie exactly on the cells' boundary
  glm::vec3 mn(1e9f), mx(-1e9f);
  for (const glm::vec3& p : m.positions) { mn = glm::min(mn, p); mx = glm::max(mx, p); }
  EXPECT_EQ(mn, glm::vec3(lo) * 0.5f);
  EXPECT_EQ(mx, glm::vec3(hi) * 0.5f);
  SurfaceMesh t = extract_surface(s, {SurfaceMethod::MarchingTetrahedra});
  test::expect_closed_manifold(t, "box, tetrahedra");
  EXPECT_EQ(euler_characteristic(t), 2);
  EXPECT_NEAR(mesh_volume(t), enclosed_volume(s), 1e-3 * enclosed_volume(s));
}

// bubble_count (vclay/measure.h): voids closed inside the clay, not the air around it. A
// filled box with two hollow cells inside, apart, has two; one hollow on the grid's face none;
// two hollows touching at an edge only are two (6-connected).
TEST(SurfaceTiny, BubblesAreTheVoidsClosedInsideTheClay) {
  State s = box_state({12, 12, 12}, {1, 1, 1}, {11, 11, 11});
  EXPECT_EQ(bubble_count(s), 0);
  s.density[s.grid.index(4, 4, 4)] = 0.0f;
  s.density[s.grid.index(7, 7, 7)] = 0.2f;
  EXPECT_EQ(bubble_count(s), 2);
  s.density[s.grid.index(5, 5, 4)] = 0.0f;  // an edge from (4, 4, 4): a third bubble
  EXPECT_EQ(bubble_count(s), 3);
  s.density[s.grid.index(5, 4, 4)] = 0.0f;  // a face between them: one
  EXPECT_EQ(bubble_count(s), 2);
  State open = box_state({12, 12, 12}, {0, 0, 0}, {12, 12, 12});
  open.density[open.grid.index(0, 5, 5)] = 0.0f;  // on the grid's face: the outside
  EXPECT_EQ(bubble_count(open), 0);
  EXPECT_EQ(piece_count(s), 1);
}

// Issue 16, "Shading without lattice artefacts": the vertex normals of a smooth ball made by
// coverage follow the sphere, not the cell lattice. With plain central differences of ρ they
// leaned up to 14.9° off the radius (mean 7.1°: the rings a fresh ball showed); with the
// Sobel gradient 2.7° (mean 1.4°).
TEST(SurfaceNormals, ASmoothBallsNormalsFollowTheSphere) {
  const glm::dvec3 c(32.0);
  const State s = test::field_state({64, 64, 64}, 1.0, [&](int i, int j, int k) {
    return std::clamp(0.5 - (glm::length(glm::dvec3(i, j, k) + 0.5 - c) - 20.0), 0.0, 1.0);
  });
  const SurfaceMesh m = extract_surface(s);
  double sum = 0.0, worst = 0.0;
  for (std::size_t v = 0; v < m.vertex_count(); ++v) {
    const glm::dvec3 radial = glm::normalize(glm::dvec3(m.positions[v]) - c), n = glm::normalize(glm::dvec3(m.normals[v]));
    const double angle = glm::degrees(std::acos(std::clamp(glm::dot(radial, n), -1.0, 1.0)));
    sum += angle;
    worst = std::max(worst, angle);
  }
  const double mean = sum / double(m.vertex_count());
  std::printf("normals of a ball of radius 20 against its radii: mean %.2f°, largest %.2f° (%zu vertices)\n", mean, worst, m.vertex_count());
  EXPECT_LE(mean, 2.0);
  EXPECT_LE(worst, 4.0);
}

TEST(SurfaceTiny, EmptyAndFullGrids) {
  State empty = box_state({9, 9, 9}, {0, 0, 0}, {0, 0, 0});
  EXPECT_EQ(extract_surface(empty).triangle_count(), 0u);
  State full = box_state({9, 17, 3}, {0, 0, 0}, {9, 17, 3});
  SurfaceMesh m = extract_surface(full);  // padding closes the grid's own box
  EXPECT_EQ(m.vertex_count(), 2u * (9 * 17 + 17 * 3 + 3 * 9));
  test::expect_closed_manifold(m, "full grid");
}

TEST(SurfaceTopology, EveryCubeCaseIsClosedManifoldAndOriented) {
  // a 2×2×2 grid whose one interior dual cube takes each of the 256 cases in turn
  for (SurfaceMethod method : kMethods)
    for (int c = 0; c < 256; ++c) {
      State s = test::field_state({2, 2, 2}, 1.0, [&](int i, int j, int k) { return (c >> (i + 2 * j + 4 * k)) & 1 ? 0.9 : 0.1; });
      SurfaceMesh m = extract_surface(s, {method});
      test::expect_closed_manifold(m, std::string(name(method)) + " case " + std::to_string(c));
      if (c == 0) EXPECT_EQ(m.triangle_count(), 0u);
      else EXPECT_GT(mesh_volume(m), 0.0) << c;
    }
}

TEST(SurfaceTopology, RandomFieldsAreClosedManifoldAndOriented) {
  for (SurfaceMethod method : kMethods)
    for (unsigned seed = 1; seed <= 6; ++seed) {
      SCOPED_TRACE(std::string(name(method)) + " seed " + std::to_string(seed));
      for (const State& s : {test::noise_state({13, 17, 11}, seed), test::blobs_state({30, 26, 21}, seed, 6)}) {
        SurfaceMesh m = extract_surface(s, {method});
        ASSERT_GT(m.triangle_count(), 0u);
        test::expect_closed_manifold(m, name(method));
        EXPECT_GT(mesh_volume(m), 0.0);  // faces outward
        for (const glm::vec3& n : m.normals) ASSERT_NEAR(glm::length(n), 1.0f, 1e-5f);
        for (std::size_t v = 0; v < m.vertex_count(); ++v) {
          ASSERT_GE(m.fluidity[v], 0.0f);
          ASSERT_LE(m.fluidity[v], 1.0f);
        }
        if (method == SurfaceMethod::MarchingTetrahedra) {
          // the same piecewise-linear surface as enclosed_volume (up to the ½ ± kGap push)
          EXPECT_NEAR(mesh_volume(m), enclosed_volume(s), 2e-3 * enclosed_volume(s));
        }
      }
    }
}

TEST(SurfaceTopology, NormalsPointOutOfABall) {
  const glm::dvec3 c(10.3, 9.7, 10.1);
  State s = test::field_state({20, 20, 20}, 1.0, [&](int i, int j, int k) {
    return std::clamp(0.5 - (glm::length(glm::dvec3(i + 0.5, j + 0.5, k + 0.5) - c) - 6.0), 0.0, 1.0);
  });
  SurfaceMesh m = extract_surface(s);
  for (std::size_t v = 0; v < m.vertex_count(); ++v) {
    glm::dvec3 radial = glm::normalize(glm::dvec3(m.positions[v]) - c);
    EXPECT_GT(glm::dot(radial, glm::dvec3(m.normals[v])), 0.95) << v;
    EXPECT_NEAR(glm::length(glm::dvec3(m.positions[v]) - c), 6.0, 0.1) << v;
  }
  const double ball = 4.0 / 3.0 * M_PI * 216.0;
  EXPECT_NEAR(mesh_volume(m), ball, 0.02 * ball);  // the chords of a 6-cell radius cut 1.6 %
}

TEST(SurfaceScenes, ClosedManifoldWithVolumeOfTheClay) {
  struct Case { const char* scene; int steps; };
  for (const Case& c : {Case{"press", 60}, Case{"twist", 30}, Case{"bend", 30}, Case{"cut", 30}}) {
    SCOPED_TRACE(c.scene);
    State s = test::scene_state(c.scene, c.steps);
    const double h3 = s.grid.cell * s.grid.cell * s.grid.cell;
    for (SurfaceMethod method : kMethods) {
      SurfaceMesh m = extract_surface(s, {method});
      SCOPED_TRACE(std::string(name(method)) + ": " + std::to_string(m.triangle_count()) + " triangles");
      EXPECT_LE(m.triangle_count(), 200000u);
      test::expect_closed_manifold(m, c.scene);
      const double vol = mesh_volume(m), ev = enclosed_volume(s), mass = total_mass(s) * h3;
      EXPECT_NEAR(vol, ev, (method == SurfaceMethod::MarchingTetrahedra ? 1e-3 : 0.01) * ev);
      EXPECT_NEAR(vol, mass, 0.03 * mass);
    }
  }
}

TEST(SurfaceIncremental, EqualsFullExtractionAfterLocalEdits) {
  for (SurfaceMethod method : kMethods) {
    SCOPED_TRACE(name(method));
    State s = test::blobs_state({40, 33, 27}, 7, 8);
    Mesher mesher({method});
    EXPECT_EQ(mesher.update(s), extract_surface(s, {method}));
    EXPECT_EQ(mesher.last_remeshed_blocks(), s.grid.block_count());
    std::mt19937 rng(11);
    for (int edit = 0; edit < 12; ++edit) {
      // a small ball added or carved at a random place (sometimes on a block corner), a
      // recolouring, or nothing
      std::uniform_int_distribution<int> ui(0, s.grid.size.x - 1), uj(0, s.grid.size.y - 1), uk(0, s.grid.size.z - 1);
      glm::ivec3 c(ui(rng), uj(rng), uk(rng));
      if (edit == 3) c = {8, 16, 24};
      const int kind = edit % 4;
      for (int k = c.z - 2; k <= c.z + 2; ++k)
        for (int j = c.y - 2; j <= c.y + 2; ++j)
          for (int i = c.x - 2; i <= c.x + 2; ++i) {
            if (!s.grid.inside(i, j, k) || glm::length(glm::dvec3(i - c.x, j - c.y, k - c.z)) > 2.0) continue;
            std::size_t q = s.grid.index(i, j, k);
            if (kind == 0) s.density[q] = 1.0f;
            else if (kind == 1) s.density[q] = 0.0f;
            else if (kind == 2) s.props[kColour][q] = 0.1f;
          }
      const SurfaceMesh& inc = mesher.update(s);
      SurfaceMesh full = extract_surface(s, {method});
      EXPECT_EQ(inc, full) << "edit " << edit;
      if (kind == 3) EXPECT_EQ(mesher.last_remeshed_blocks(), 0u);
      else EXPECT_LE(mesher.last_remeshed_blocks(), 27u);
    }
    // an explicit list of changed blocks
    const std::uint32_t b = 5;
    BlockRange r = block_range(s.grid, b);
    s.density[s.grid.index(r.lo.x, r.lo.y, r.lo.z)] = 0.75f;
    EXPECT_EQ(mesher.update(s, {b}), extract_surface(s, {method}));
    // and an empty one: the mesh stands, nothing is remeshed
    EXPECT_EQ(mesher.update(s, std::vector<std::uint32_t>{}), extract_surface(s, {method}));
    EXPECT_EQ(mesher.last_remeshed_blocks(), 0u);
  }
}

TEST(SurfaceIncremental, FollowsAScene) {
  Scene sc = test::scene_file("press");
  Engine e(build_state(sc), sc.params, sc.tools);
  const State& s = e.clay();
  Mesher mesher;
  for (int n = 0; n < 24; ++n) {
    e.step();
    if (n % 4 != 3) continue;
    EXPECT_EQ(mesher.update(s), extract_surface(s)) << "step " << s.step;
  }
}

TEST(SurfaceDeterminism, SameMeshForOneAndTwoThreads) {
  State s = test::blobs_state({64, 48, 40}, 3, 14);
  for (SurfaceMethod method : kMethods) {
    SurfaceMesh one, two;
    tbb::task_arena(1).execute([&] { one = extract_surface(s, {method}); });
    tbb::task_arena(2).execute([&] { two = extract_surface(s, {method}); });
    EXPECT_GT(one.triangle_count(), 1000u);
    EXPECT_EQ(one, two) << name(method);
  }
}

}  // namespace
}  // namespace vclay
