// `vclay mesh IN.vdb -o OUT.(ply|obj|stl|glb) [--simplify RATIO] [--stats]`: the surface of a
// document as a mesh file, and with --stats its size, extraction time and roughness
// (docs/surface.md, "Commands").
#include <chrono>
#include <cstdio>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "vclay/document.h"
#include "vclay/mesh_export.h"
#include "vclay/surface.h"

namespace vclay::cli {
namespace {

struct MeshOptions {
  std::string in, out;
  std::optional<double> simplify;
  bool stats = false;
  std::string method = "cubes";
};

int mesh(const MeshOptions& o) {
  const std::optional<MeshFormat> format = mesh_format_of(o.out);
  if (!format) {
    print_error(o.out + ": unknown mesh format (expected .ply, .obj, .stl or .glb)");
    return kExitBadInput;
  }
  Result<State> loaded = load_document(o.in);
  if (const InputError* e = std::get_if<InputError>(&loaded)) {
    print_error(e->text());
    return kExitBadInput;
  }
  const State& state = std::get<State>(loaded);
  SurfaceOptions options;
  options.method = o.method == "tetrahedra" ? SurfaceMethod::MarchingTetrahedra : SurfaceMethod::MarchingCubes;

  const auto t0 = std::chrono::steady_clock::now();
  SurfaceMesh m = extract_surface(state, options);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  // the clay's roughness: always of its marching-cubes surface before any simplification, so
  // the figure does not depend on --method or --simplify
  std::optional<double> rough;
  if (o.stats) rough = options.method == SurfaceMethod::MarchingCubes ? roughness(m) : surface_roughness(state);

  if (o.simplify) {
    SimplifyReport rep;
    m = simplify_surface(m, *o.simplify, &rep);
    if (rep.ratio > *o.simplify * 1.5 + 0.01)
      std::fprintf(stderr, "vclay: warning: simplification kept %.3g of the triangles (asked %.3g) to keep the mesh closed\n",
                   rep.ratio, *o.simplify);
  }
  if (std::string error = write_mesh(m, o.out, *format); !error.empty()) {
    print_error(error);
    return kExitFailure;
  }
  if (o.stats) {
    nlohmann::ordered_json line = {{"vertices", m.vertex_count()}, {"triangles", m.triangle_count()}, {"ms", ms},
                                   {"roughness_deg", *rough}};
    std::printf("%s\n", line.dump().c_str());
  }
  return kExitOk;
}

}  // namespace

void add_mesh_command(CLI::App& app) {
  auto o = std::make_shared<MeshOptions>();
  CLI::App* sub = add_command(app, "mesh", "Extract the clay's surface (the ½ iso-surface) from a document into a mesh file",
                              [o] { return mesh(*o); });
  sub->add_option("document", o->in, "document (OpenVDB, as vclay run --save writes)")->required()->type_name("IN.vdb");
  sub->add_option("-o,--output", o->out, "mesh file; the extension picks the format")->required()->type_name("OUT.(ply|obj|stl|glb)");
  sub->add_option("--simplify", o->simplify, "keep about RATIO of the triangles (meshoptimizer), the mesh staying closed")
      ->type_name("RATIO")->check(CLI::Range(0.0, 1.0));
  sub->add_flag("--stats", o->stats, R"(print {"vertices": V, "triangles": T, "ms": X, "roughness_deg": R}, X the extraction time, R the roughness of the marching-cubes surface)");
  sub->add_option("--method", o->method, "cubes (default) or tetrahedra")->check(CLI::IsMember({"cubes", "tetrahedra"}));
}

}  // namespace vclay::cli
