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
  bool at_rest = false;       // the clay is settled under params and tools (Start::AtRest)
};

// Loads `path`; `steps` > 0 runs a scene that many steps first (ignored for documents).
// A problem with the file (missing, unreadable, invalid, neither extension) gives an InputError.
Result<ClayFile> load_clay_file(const std::string& path, int steps = 0);

// The state's surface bounding box, or its grid's box when it holds no clay.
void clay_bounds(const State& s, glm::dvec3& lo, glm::dvec3& hi);

}  // namespace vclay::app
