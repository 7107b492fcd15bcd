// `vclay bench` registers here: `scenes` (cli/bench_scenes.cpp) and `surface`.
// `vclay bench surface`: vclay's full extraction against OpenVDB's tools::volumeToMesh
// (including the conversion of vclay's dense grid into a FloatGrid) on the same field, a
// sphere and a torus, at 128³ and 256³; then an incremental remesh after a local press against
// a full extraction. One JSON line per measurement (docs/surface.md, "Benchmark").
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Dense.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <tbb/global_control.h>

#include "bench_scenes.h"
#include "commands.h"
#include "vclay/surface.h"

namespace vclay::cli {
namespace {

struct BenchOptions {
  std::string what;
  std::vector<int> sizes{128, 256};
  int repeat = 5;
  int threads = 0;
  std::string method = "cubes";
};

using Clock = std::chrono::steady_clock;

// the median time (ms) of `repeat` runs of fn
template <class Fn>
double median_ms(int repeat, Fn&& fn) {
  std::vector<double> t;
  for (int r = 0; r < repeat; ++r) {
    const auto t0 = Clock::now();
    fn();
    t.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

// A sphere and a torus side by side in an n³ grid, densities clamp(½ − sdf/h, 0, 1).
State sphere_and_torus(int n) {
  State s = make_state(GridSpec{glm::ivec3(n), 1.0});
  const glm::dvec3 sc(0.3 * n, 0.5 * n, 0.5 * n), tc(0.68 * n, 0.5 * n, 0.5 * n);
  const double sr = 0.2 * n, major = 0.17 * n, minor = 0.07 * n;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const glm::dvec3 p = s.grid.centre(i, j, k);
        const double ds = glm::length(p - sc) - sr;
        const glm::dvec3 q = p - tc;
        const double dt = std::hypot(std::hypot(q.x, q.y) - major, q.z) - minor;
        s.density[s.grid.index(i, j, k)] = float(std::clamp(0.5 - std::min(ds, dt), 0.0, 1.0));
      }

  return s;
}

// A sphere tool of radius r pressed into the clay at c: ρ ≤ 1 − coverage. Returns the blocks changed.
std::vector<std::uint32_t> press(State& s, glm::dvec3 c, double r) {
  const GridSpec& g = s.grid;
  std::vector<std::uint8_t> changed(g.block_count(), 0);
  const glm::ivec3 nb = g.blocks();
  for (int k = int(c.z - r - 2); k <= int(c.z + r + 2); ++k)
    for (int j = int(c.y - r - 2); j <= int(c.y + r + 2); ++j)
      for (int i = int(c.x - r - 2); i <= int(c.x + r + 2); ++i) {
        if (!g.inside(i, j, k)) continue;
        const double cov = std::clamp(0.5 - (glm::length(g.centre(i, j, k) - c) - r) / g.cell, 0.0, 1.0);
        float& rho = s.density[g.index(i, j, k)];
        const float next = std::min(rho, float(1.0 - cov));
        if (next == rho) continue;
        rho = next;
        changed[std::size_t(i / kBlock + nb.x * (j / kBlock + nb.y * (k / kBlock)))] = 1;
      }

  std::vector<std::uint32_t> list;
  for (std::size_t b = 0; b < changed.size(); ++b)
    if (changed[b]) list.push_back(std::uint32_t(b));
  return list;
}

int bench_surface(const BenchOptions& o) {
  std::optional<tbb::global_control> threads;
  if (o.threads > 0) threads.emplace(tbb::global_control::max_allowed_parallelism, o.threads);
  openvdb::initialize();
  SurfaceOptions options;
  options.method = o.method == "tetrahedra" ? SurfaceMethod::MarchingTetrahedra : SurfaceMethod::MarchingCubes;
  for (int n : o.sizes) {
    State s = sphere_and_torus(n);
    SurfaceMesh mesh;
    const double ours = median_ms(o.repeat, [&] { mesh = extract_surface(s, options); });

    openvdb::FloatGrid::Ptr grid;
    const double convert = median_ms(o.repeat, [&] {
      grid = openvdb::FloatGrid::create(0.0f);
      openvdb::tools::Dense<const float, openvdb::tools::LayoutXYZ> dense(
          openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(n - 1)), s.density.data());
      openvdb::tools::copyFromDense(dense, *grid, 0.0f);
    });
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> tris;
    std::vector<openvdb::Vec4I> quads;
    const double theirs = median_ms(o.repeat, [&] {
      points.clear();
      tris.clear();
      quads.clear();
      openvdb::tools::volumeToMesh(*grid, points, tris, quads, 0.5);
    });
    nlohmann::ordered_json line = {{"bench", "surface"},
                                   {"size", n},
                                   {"vclay", {{"ms", ours}, {"vertices", mesh.vertex_count()}, {"triangles", mesh.triangle_count()}}},
                                   {"openvdb", {{"convert_ms", convert}, {"mesh_ms", theirs}, {"total_ms", convert + theirs},
                                                {"points", points.size()}, {"triangles", tris.size() + 2 * quads.size()}}},
                                   {"ratio", (convert + theirs) / ours},
                                   {"ratio_mesh_only", theirs / ours}};
    std::printf("%s\n", line.dump().c_str());
    std::fflush(stdout);

    // incremental: a sphere of radius n/32 pressing into the top of the ball, half a cell
    // deeper each frame; two meshers follow it, one finding the changes by hashing, one told
    // the changed blocks (as the engine knows them)
    State edited = s;
    Mesher hashed(options), listed(options);
    hashed.update(edited);
    listed.update(edited);
    const glm::dvec3 top(0.3 * n, 0.5 * n, 0.5 * n + 0.2 * n + n / 32.0);
    std::vector<double> th, tl;
    std::size_t blocks = 0;
    for (int r = 0; r < std::max(o.repeat, 3); ++r) {
      const std::vector<std::uint32_t> changed = press(edited, top - glm::dvec3(0, 0, 0.5 * (r + 1)), n / 32.0);
      auto t0 = Clock::now();
      hashed.update(edited);
      th.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      t0 = Clock::now();
      listed.update(edited, changed);
      tl.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      blocks = listed.last_remeshed_blocks();
    }
    const SurfaceMesh full = extract_surface(edited, options);
    if (!(hashed.mesh() == full) || !(listed.mesh() == full)) {
      print_error("incremental and full extraction differ");
      return kExitFailure;
    }
    std::sort(th.begin(), th.end());
    std::sort(tl.begin(), tl.end());
    const double h = th[th.size() / 2], l = tl[tl.size() / 2];
    nlohmann::ordered_json inc = {{"bench", "surface_incremental"}, {"size", n}, {"remeshed_blocks", blocks},
                                  {"full_ms", ours}, {"hashed_ms", h}, {"listed_ms", l},
                                  {"hashed_fraction", h / ours}, {"listed_fraction", l / ours}};
    std::printf("%s\n", inc.dump().c_str());
    std::fflush(stdout);
  }
  return kExitOk;
}

}  // namespace

void add_bench_command(CLI::App& app) {
  auto o = std::make_shared<BenchOptions>();
  auto so = std::make_shared<SceneBenchOptions>();
  so->dir = VCLAY_BENCH_SCENES;
  CLI::App* sub = add_command(
      app, "bench",
      "Benchmarks: `scenes` (default: the standard scenes of bench/scenes, frames per second and stage times) "
      "or `surface` (extraction against OpenVDB's volumeToMesh, incremental remesh)",
      [o, so] {
        if (o->what == "surface") return bench_surface(*o);
        so->threads = o->threads;
        return bench_scenes(*so);
      });
  o->what = "scenes";
  sub->add_option("what", o->what, "what to measure: scenes (default) or surface")->check(CLI::IsMember({"scenes", "surface"}));
  sub->add_option("--threads", o->threads, "worker threads (default: all cores)")->check(CLI::PositiveNumber);
  // scenes
  sub->add_option("--scene", so->scene, "scenes: run only this one (a name in the scene directory)");
  sub->add_option("--dir", so->dir, "scenes: the scene directory")->check(CLI::ExistingDirectory);
  sub->add_option("--json", so->json_path, "scenes: also write the results as JSON to FILE")->type_name("FILE");
  sub->add_option("--frames", so->frames, "scenes: frames measured per scene after the warm-up (default 0: the rest of the scene)")
      ->check(CLI::Range(0, 100000));
  sub->add_option("--budget", so->budget_s, "scenes: seconds of measured frames per scene before measuring stops (default 40; 0: no limit)")
      ->check(CLI::Range(0.0, 1e6));
  sub->add_option("--warmup", so->warmup, "scenes: frames run before measuring")->check(CLI::Range(0, 100000));
  sub->add_option("--settle", so->settle_limit, "scenes: most steps to let the initial clay come to rest (untimed)")
      ->check(CLI::Range(0, 100000));
  sub->add_flag("--reference", so->reference,
                "scenes: also time the reference engine (every stage over the whole grid) and print the speed-up");
  sub->add_flag("--child-reference", so->child_reference, "internal: the child runs the reference engine")->group("");
  sub->add_option("--child", so->child, "internal: run --scene here and write its result to FILE")->group("");
  // surface
  sub->add_option("--sizes", o->sizes, "surface: grid sizes (cells per axis)")->type_name("N ...")->check(CLI::Range(16, 1024));
  sub->add_option("--repeat", o->repeat, "surface: runs per measurement (the median is reported)")->check(CLI::Range(1, 1000));
  sub->add_option("--method", o->method, "surface: cubes (default) or tetrahedra")->check(CLI::IsMember({"cubes", "tetrahedra"}));
}

}  // namespace vclay::cli
