// `vclay import MESH -o OUT.vdb (--grid N | --cell H) [--size S]`: a mesh file (OBJ, PLY, STL,
// glTF/GLB) as clay in a document (docs/import.md).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>

#include "commands.h"
#include "vclay/document.h"
#include "vclay/import.h"
#include "vclay/measure.h"

namespace vclay::cli {
namespace {

struct ImportOptions {
  std::string in, out;
  ImportFit fit;
};

int import_mesh(const ImportOptions& o) {
  // the fit's own mistakes first: they need no file
  if (o.fit.grid && o.fit.size) {
    print_error("--grid and --size cannot be combined (--grid sets the scale itself)");
    return kExitBadInput;
  }
  Result<ImportedMesh> mesh = read_mesh(o.in);
  if (const InputError* e = std::get_if<InputError>(&mesh)) {
    print_error(e->text());
    return kExitBadInput;
  }
  const ImportedMesh& m = std::get<ImportedMesh>(mesh);
  Result<FittedGrid> fitted = fit_grid(m, o.fit);
  if (const InputError* e = std::get_if<InputError>(&fitted)) {
    print_error(e->text());
    return kExitBadInput;
  }
  const FittedGrid& f = std::get<FittedGrid>(fitted);
  ClayReport report;
  Result<State> clay = mesh_to_clay(m, f.grid, f.placement, {}, &report);
  if (const InputError* e = std::get_if<InputError>(&clay)) {
    print_error(e->text());
    return kExitBadInput;
  }
  const State& s = std::get<State>(clay);
  DocumentExtras extras;
  extras.import_scale = float(f.placement.scale);
  if (std::string error = save_document(s, o.out, extras); !error.empty()) {
    print_error(error);
    return kExitFailure;
  }
  const double mass = total_mass(s), h = s.grid.cell;
  std::printf("vclay: imported %s: grid %d×%d×%d (%zu cells), cell %g, scale %g, mass %.6g, volume %.6g, %s, %zu triangles%s\n",
              std::filesystem::path(o.in).filename().c_str(), s.grid.size.x, s.grid.size.y, s.grid.size.z, s.grid.cells(), h,
              f.placement.scale, mass, mass * h * h * h,
              report.inside == InsideTest::FloodFill ? "closed" : ("open (" + std::to_string(m.boundary_edges) + " boundary edges)").c_str(),
              m.triangles.size(), m.colours.empty() ? "" : ", vertex colours");
  return kExitOk;
}

}  // namespace

void add_import_command(CLI::App& app) {
  auto o = std::make_shared<ImportOptions>();
  CLI::App* sub = add_command(app, "import", "Turn a mesh (OBJ, PLY, STL, glTF/GLB) into clay in a document",
                              [o] { return import_mesh(*o); });
  sub->add_option("mesh", o->in, "mesh file (.obj, .ply, .stl, .gltf, .glb)")->required()->type_name("MESH");
  sub->add_option("-o,--output", o->out, "document to write (OpenVDB)")->required()->type_name("OUT.vdb");
  CLI::Option* grid = sub->add_option("--grid", o->fit.grid, "cells along the mesh's longest side plus 8 (cell edge 1)")->type_name("N");
  CLI::Option* cell = sub->add_option("--cell", o->fit.cell, "cell edge H in mesh units (world units with --size)")->type_name("H");
  sub->add_option("--size", o->fit.size, "scale the longest side to S world units")->type_name("S");
  grid->excludes(cell);
}

}  // namespace vclay::cli
