// app/sculpt.h — the sculpting session without any window: the clay and its tools, strokes
// made of commands (begin / move / end, with a ray from the cursor), undo and redo, and the
// mapping from input events (mouse, keys, wheel, with timestamps) to the camera and commands.
// The window (app/sculpt_app.cpp) and the replay of recorded events drive the same code, so
// replays are deterministic: simulation ticks follow the events' timestamps.
#pragma once
#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "app/camera.h"
#include "vclay/params.h"
#include "vclay/state.h"
#include "vclay/tool.h"

namespace vclay::app {

enum class ToolKind { Grab, Press, Paint, Add, Carve };
const char* tool_name(ToolKind k);
std::optional<ToolKind> tool_from_name(const std::string& name);

struct ToolSettings {
  ToolKind kind = ToolKind::Grab;
  ShapeKind shape = ShapeKind::Sphere;
  double size = 5.0;      // radius (half extent for boxes), in cells
  double strength = 0.5;  // 0–1: press speed, paint/add/carve rate
  glm::vec3 colour{0.22f, 0.42f, 0.85f};  // paint colour
  bool operator==(const ToolSettings&) const = default;
};

// A request from the user to the simulation, applied between steps.
struct Command {
  enum Type { Hover, Begin, Move, End, Undo, Redo } type = Hover;
  Ray ray;                  // Hover, Begin, Move: the ray under the cursor
  glm::dvec3 view{0, 0, -1};  // Begin: the view direction (unit)
  ToolSettings settings;    // Begin
};

// The default piece: a ball of clay resting on a static base (docs/app.md).
std::string default_scene_json();

// The clay, its fixed tools (a scene's static tools: bases, holders) and the stroke in progress.
class Sculpt {
 public:
  Sculpt(State state, Params params, std::vector<Tool> fixed_tools);

  void apply(const Command& c);
  // One engine step with the fixed tools and the stroke's tool moving to its latest target.
  void step();
  // Something to do: a stroke is held, or the clay still moves after one (bounded settling).
  bool busy() const;

  const State& state() const { return state_; }
  State& state_for_edit() { return state_; }
  const std::vector<Tool>& fixed_tools() const { return fixed_; }
  // The stroke's tool as it is now, or where the cursor would place it (hover).
  std::optional<Tool> stroke_tool() const;
  std::optional<Tool> hover_tool() const { return hover_; }
  bool stroking() const { return stroke_.has_value(); }

  std::size_t undo_depth() const { return undo_.size(); }
  std::size_t redo_depth() const { return redo_.size(); }
  std::size_t undo_bytes() const;
  void set_undo_cap(std::size_t bytes) { undo_cap_ = bytes; }
  bool dirty() const { return dirty_; }
  void mark_saved() { dirty_ = false; }
  // Bumped whenever the clay changes outside step() (undo, redo): the mesher must look again.
  std::uint64_t edits() const { return edits_; }

 private:
  struct Stroke {
    ToolSettings settings;
    Tool tool;
    Pose pose;               // the pose at the current step
    Pose target;             // where the cursor wants it by the next step
    glm::dvec3 anchor{0.0};  // on the plane the tool follows (through the first contact)
    glm::dvec3 view{0.0};    // the view direction at the start
    double push = 0.0;       // Press: how far it has been pushed along the view
    Ray last_ray;
  };
  Tool make_tool(const ToolSettings& s, const Pose& pose) const;
  std::optional<Pose> place(const ToolSettings& s, const Ray& ray, const glm::dvec3& view, glm::dvec3* anchor) const;
  void end_stroke();

  State state_;
  Params params_;
  std::vector<Tool> fixed_;
  std::optional<Stroke> stroke_;
  std::optional<Tool> hover_;
  int settle_left_ = 0;
  std::deque<State> undo_, redo_;
  std::size_t undo_cap_ = std::size_t(1) << 30;
  bool dirty_ = false;
  std::uint64_t edits_ = 0;
};

// ---- input events ----

// Codes as GLFW numbers them (the recorded files use them).
namespace key {
inline constexpr int Z = 90, S = 83, Q = 81, F = 70, M = 77, LeftBracket = 91, RightBracket = 93, One = 49;
}
namespace mods {
inline constexpr int Shift = 1, Ctrl = 2, Alt = 4;
}
namespace button {
inline constexpr int Left = 0, Right = 1, Middle = 2;
}

struct InputEvent {
  enum Type { Move, Button, Wheel, Key, Set } type = Move;
  double t = 0.0;          // seconds since the start
  double x = 0, y = 0;     // Move, Button: cursor in window pixels (top-left origin); Wheel: offsets
  int code = 0;            // Button: button; Key: key
  int action = 0;          // Button, Key: 1 press, 0 release, 2 repeat
  int mods = 0;            // Button, Key: modifier bits
  ToolSettings settings;   // Set: the side panel's new settings
};

// One JSON object per line; the first line of a file is the header
// {"vclay_events": 1, "width": W, "height": H, "rate": STEPS_PER_SECOND}.
std::string event_to_json(const InputEvent& e);
std::optional<InputEvent> event_from_json(const std::string& line, std::string* error);
struct EventFile {
  int width = 1280, height = 800;
  double rate = 30.0;
  std::vector<InputEvent> events;
};
std::optional<EventFile> read_events(const std::string& path, std::string* error);
std::string events_header(int width, int height, double rate);

// What an event asks of the application beyond the camera and the simulation.
struct Requests {
  bool save = false, quit = false, frame = false, toggle_look = false;
};

// Turns input events into camera motion and commands (Blender-like navigation).
class Controller {
 public:
  Camera camera;
  ToolSettings settings;

  // `send` receives commands for the simulation; `viewport` is the window size in pixels.
  Requests handle(const InputEvent& e, double width, double height, const std::function<void(const Command&)>& send);
  bool tool_held() const { return stroke_; }

 private:
  double x_ = 0, y_ = 0;
  bool stroke_ = false, orbit_ = false, pan_ = false;
};

}  // namespace vclay::app
