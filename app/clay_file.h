// app/clay_file.h — the clay a FILE argument names: a document (.vdb) or a scene (.json,
// its clay built and optionally stepped), for `vclay render` and `vclay sculpt`.
#pragma once
#include <string>
#include <vector>

#include "vclay/params.h"
#include "vclay/scene.h"
#include "vclay/state.h"
#include "vclay/tool.h"

namespace vclay::app {

struct ClayFile {
  State state;
  Params params;            // the scene's or the document's (defaults when it keeps none)
  std::vector<Tool> tools;  // the scene's or the document's tools (base, pins)
  bool is_scene = false;
  bool params_saved = false;  // a document that kept its parameters and tools (or a scene)
};

// Loads `path`; `steps` > 0 runs a scene that many steps first (ignored for documents).
// A problem with the file (missing, unreadable, invalid, neither extension) gives an InputError.
Result<ClayFile> load_clay_file(const std::string& path, int steps = 0);

// The state's surface bounding box, or its grid's box when it holds no clay.
void clay_bounds(const State& s, glm::dvec3& lo, glm::dvec3& hi);

}  // namespace vclay::app

namespace vclay::app {

// A new piece (File > New piece…): a ball of clay resting on a static base, like the default
// piece (48 cells → the default's proportions), on an n × n × ⌈0.92·n⌉ grid of cells of edge
// `cell`. `n` in [16, 512], `cell` > 0; else an empty string.
std::string new_piece_json(int n, double cell);

}  // namespace vclay::app
