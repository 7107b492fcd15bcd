#include "app/clay_file.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "vclay/document.h"
#include "vclay/step.h"

namespace vclay::app {

Result<ClayFile> load_clay_file(const std::string& path, int steps) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  ClayFile f;
  if (ext == ".vdb") {
    Result<Document> loaded = load_document_full(path);
    if (const InputError* e = std::get_if<InputError>(&loaded)) return *e;
    Document& d = std::get<Document>(loaded);
    f.state = std::move(d.state);
    if (d.extras.params) {  // saved with its parameters and tools (the base, pins)
      f.params = *d.extras.params;
      f.tools = std::move(d.extras.tools);
      f.params_saved = true;
    }
    return f;
  }
  if (ext != ".json") return InputError{path, "file", "expected a document (.vdb) or a scene (.json)"};
  Result<Scene> loaded = load_scene(path);
  if (const InputError* e = std::get_if<InputError>(&loaded)) return *e;
  const Scene& scene = std::get<Scene>(loaded);
  f.state = build_state(scene);
  f.params = scene.params;
  f.tools = scene.tools;
  f.is_scene = true;
  f.params_saved = true;
  for (int n = 0; n < steps; ++n) step(f.params, f.tools, f.state);
  return f;
}

void clay_bounds(const State& s, glm::dvec3& lo, glm::dvec3& hi) {
  const double h = s.grid.cell;
  glm::ivec3 a(s.grid.size), b(-1);
  for (int k = 0; k < s.grid.size.z; ++k)
    for (int j = 0; j < s.grid.size.y; ++j)
      for (int i = 0; i < s.grid.size.x; ++i)
        if (s.density[s.grid.index(i, j, k)] >= 0.5f) {
          a = glm::min(a, glm::ivec3(i, j, k));
          b = glm::max(b, glm::ivec3(i, j, k));
        }
  if (b.x < 0) {
    lo = glm::dvec3(0.0);
    hi = glm::dvec3(s.grid.size) * h;
    return;
  }
  lo = glm::dvec3(a) * h;
  hi = (glm::dvec3(b) + 1.0) * h;
}

}  // namespace vclay::app

namespace vclay::app {

std::string new_piece_json(int n, double cell) {
  if (n < 16 || n > 512 || !(cell > 0.0) || !std::isfinite(cell)) return "";
  const double f = n / 48.0;
  const int nz = int(std::ceil(n * 44.0 / 48.0));
  const double r = 11.0 * f, half = 18.0 * f, base = 3.0, mid = 0.5 * n;
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "{\"grid\": {\"size\": [%d, %d, %d], \"cell\": %.17g},\n"
                " \"clay\": [{\"shape\": \"sphere\", \"center\": [%.17g, %.17g, %.17g], \"radius\": %.17g}],\n"
                " \"tools\": [{\"name\": \"base\", \"shape\": \"box\", \"half\": [%.17g, %.17g, %.17g],"
                " \"path\": [{\"step\": 0, \"pos\": [%.17g, %.17g, %.17g]}]}]}\n",
                n, n, nz, cell, mid * cell, mid * cell, (2 * base + r) * cell, r * cell, half * cell, half * cell,
                base * cell, mid * cell, mid * cell, base * cell);
  return buf;
}

}  // namespace vclay::app
