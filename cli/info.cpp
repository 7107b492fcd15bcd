// `vclay info FILE.vdb [--json]`: what a document holds — grid, cell, step, mass accounting,
// channels, the scene's parameters and tools, the clay's bounding box and the roughness of its
// surface, an import's scale, whether it opens at rest.
#include <cstdio>
#include <memory>
#include <string>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "vclay/document.h"
#include "vclay/measure.h"
#include "vclay/surface.h"

namespace vclay::cli {
namespace {

struct InfoOptions {
  std::string in;
  bool json = false;
};

using ojson = nlohmann::ordered_json;

// Cells with ρ > 0: their index range, or nothing.
bool clay_cells_box(const State& s, glm::ivec3& lo, glm::ivec3& hi) {
  lo = s.grid.size;
  hi = glm::ivec3(-1);
  for (int k = 0; k < s.grid.size.z; ++k)
    for (int j = 0; j < s.grid.size.y; ++j)
      for (int i = 0; i < s.grid.size.x; ++i)
        if (s.density[s.grid.index(i, j, k)] > 0.0f) {
          lo = glm::min(lo, glm::ivec3(i, j, k));
          hi = glm::max(hi, glm::ivec3(i, j, k));
        }
  return hi.x >= 0;
}

ojson describe(const Document& d, const std::string& path) {
  const State& s = d.state;
  const double h = s.grid.cell, mass = total_mass(s);
  ojson j;
  j["file"] = path;
  j["grid"] = {s.grid.size.x, s.grid.size.y, s.grid.size.z};
  j["cells"] = s.grid.cells();
  j["cell"] = h;
  j["step"] = s.step;
  j["mass"] = {{"initial", s.initial_mass}, {"added", s.added}, {"removed", s.removed}, {"current", mass}};
  j["volume"] = mass * h * h * h;
  ojson channels = ojson::array();
  for (const Channel& c : s.channels) channels.push_back({{"name", c.name}, {"components", c.components}});
  j["channels"] = channels;
  glm::ivec3 lo, hi;
  if (clay_cells_box(s, lo, hi))
    j["bbox"] = {{"min", {lo.x * h, lo.y * h, lo.z * h}}, {"max", {(hi.x + 1) * h, (hi.y + 1) * h, (hi.z + 1) * h}},
                 {"cells_min", {lo.x, lo.y, lo.z}}, {"cells_max", {hi.x, hi.y, hi.z}}};
  else
    j["bbox"] = nullptr;
  // of the ½ surface by marching cubes, degrees (docs/surface.md, "Roughness"); 0 without clay
  j["roughness_deg"] = surface_roughness(s);
  // voids closed inside the clay (ρ < ½ regions that do not reach the grid's faces)
  j["pieces"] = piece_count(s);
  j["bubbles"] = bubble_count(s);
  if (d.extras.params) {
    Scene scene;
    scene.grid = s.grid;
    scene.params = *d.extras.params;
    scene.extra_channels.assign(s.channels.begin() + 2, s.channels.end());
    scene.tools = d.extras.tools;
    const ojson setup = ojson::parse(scene_setup_json(scene));
    j["params"] = setup["params"];
    j["tools"] = setup["tools"];
  } else {
    j["params"] = nullptr;
    j["tools"] = nullptr;
  }
  j["import_scale"] = d.extras.import_scale ? ojson(*d.extras.import_scale) : ojson(nullptr);
  // saved at rest, and the clay and setup still match the digest stored with it: the
  // document opens at rest (docs/scene-format.md, `vclay_at_rest`)
  j["at_rest"] = d.at_rest;
  return j;
}

void print_text(const ojson& j) {
  auto num = [](const ojson& v) { return v.dump(); };
  std::printf("file:      %s\n", j["file"].get<std::string>().c_str());
  std::printf("grid:      %s × %s × %s cells (%s), cell %s\n", num(j["grid"][0]).c_str(), num(j["grid"][1]).c_str(),
              num(j["grid"][2]).c_str(), num(j["cells"]).c_str(), num(j["cell"]).c_str());
  std::printf("step:      %s\n", num(j["step"]).c_str());
  const ojson& m = j["mass"];
  std::printf("mass:      %.9g (initial %.9g, added %.9g, removed %.9g); volume %.9g\n", m["current"].get<double>(),
              m["initial"].get<double>(), m["added"].get<double>(), m["removed"].get<double>(), j["volume"].get<double>());
  std::string channels;
  for (const ojson& c : j["channels"])
    channels += (channels.empty() ? "" : ", ") + c["name"].get<std::string>() + " (" + num(c["components"]) + ")";
  std::printf("channels:  %s\n", channels.c_str());
  if (j["bbox"].is_null()) std::printf("clay:      none\n");
  else std::printf("clay box:  %s – %s (world units)\n", num(j["bbox"]["min"]).c_str(), num(j["bbox"]["max"]).c_str());
  if (!j["bbox"].is_null()) {
    std::printf("roughness: %.2f° (the ½ surface, marching cubes)\n", j["roughness_deg"].get<double>());
    std::printf("pieces:    %s (ρ ≥ ½, 26-connected); bubbles inside: %s\n", num(j["pieces"]).c_str(), num(j["bubbles"]).c_str());
  }
  if (j["tools"].is_null()) {
    std::printf("scene:     no parameters or tools stored\n");
  } else {
    std::printf("tools:     %zu\n", j["tools"].size());
    for (const ojson& t : j["tools"])
      std::printf("  %s: %s, %s, %zu key%s\n", t["name"].get<std::string>().c_str(), t["shape"].get<std::string>().c_str(),
                  t["action"].get<std::string>().c_str(), t["path"].size(), t["path"].size() == 1 ? "" : "s");
    std::printf("params:    %s\n", j["params"].dump().c_str());
  }
  if (!j["import_scale"].is_null()) std::printf("import:    scale %s world units per mesh unit\n", num(j["import_scale"]).c_str());
  std::printf("rest:      %s\n", j["at_rest"].get<bool>() ? "saved at rest: opens at rest (no settling steps)" : "not at rest");
}

int info(const InfoOptions& o) {
  Result<Document> loaded = load_document_full(o.in);
  if (const InputError* e = std::get_if<InputError>(&loaded)) {
    print_error(e->text());
    return kExitBadInput;
  }
  const ojson j = describe(std::get<Document>(loaded), o.in);
  if (o.json) std::printf("%s\n", j.dump().c_str());
  else print_text(j);
  return kExitOk;
}

}  // namespace

void add_info_command(CLI::App& app) {
  auto o = std::make_shared<InfoOptions>();
  CLI::App* sub = add_command(app, "info", "Describe a document: grid, cell, step, mass, channels, tools, bounding box, roughness",
                              [o] { return info(*o); });
  sub->add_option("document", o->in, "document (OpenVDB)")->required()->type_name("FILE.vdb");
  sub->add_flag("--json", o->json, "print one JSON object instead of text");
}

}  // namespace vclay::cli
