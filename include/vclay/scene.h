// vclay/scene.h — scene files (JSON): the grid, parameters, initial clay and tools
// (docs/scene-format.md). Scene input is untrusted: every problem is reported, never assumed.
#pragma once
#include <optional>
#include <string>
#include <variant>
#include <vector>
#include "vclay/params.h"
#include "vclay/state.h"
#include "vclay/tool.h"

namespace vclay {

// One entry of the scene's "clay" list: a shape blended over the earlier entries.
struct ClayEntry {
  Tool shape;                          // the shape and its pose (action unused)
  std::vector<PropertyValue> values;   // properties it sets (colour, fluidity, extras)
};

struct Scene {
  std::string path;                    // the file it came from ("" when built in code)
  GridSpec grid;
  Params params;
  std::vector<Channel> extra_channels; // channels beyond fluidity and colour
  std::vector<ClayEntry> clay;
  std::vector<Tool> tools;
  int steps = 0;                       // steps a run takes by default
};

// An error in an input file: which file, where in it (a JSON path such as
// `tools[2].path[1].pos`, or a line and column), and what was expected.
struct InputError {
  std::string file;
  std::string where;
  std::string message;
  std::string text() const;  // "FILE: WHERE: MESSAGE"
};

template <class T>
using Result = std::variant<T, InputError>;

Result<Scene> load_scene(const std::string& path);
Result<Scene> parse_scene(const std::string& json_text, const std::string& path_for_messages);

// The scene's setup as scene-format JSON: grid, params (every field), channels, tools and
// steps — not the clay (a document keeps that as grids). parse_scene reads it back to equal
// values, bit for bit.
std::string scene_setup_json(const Scene& scene);

// The state a scene starts from: its clay entries blended in order, mass accounting started.
State build_state(const Scene& scene);

}  // namespace vclay
