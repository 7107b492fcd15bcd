#include "app/sculpt.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "app/pick.h"
#include "vclay/step.h"

namespace vclay::app {
namespace {

constexpr int kSettleSteps = 90;  // steps the clay may keep moving after a stroke ends

const char* kToolNames[] = {"grab", "press", "paint", "add", "carve"};
const char* kShapeNames[] = {"sphere", "box", "capsule", "cylinder"};

std::size_t state_bytes(const State& s) {
  std::size_t b = s.density.size() * sizeof(float);
  for (const auto& p : s.props) b += p.size() * sizeof(float);
  return b;
}

}  // namespace

const char* tool_name(ToolKind k) { return kToolNames[int(k)]; }

std::optional<ToolKind> tool_from_name(const std::string& name) {
  for (int i = 0; i < 5; ++i)
    if (name == kToolNames[i]) return ToolKind(i);
  return std::nullopt;
}

std::string default_scene_json() {
  return R"({
  "grid": {"size": [48, 48, 44], "cell": 1.0},
  "clay": [{"shape": "sphere", "center": [24, 24, 17], "radius": 11}],
  "tools": [{"name": "base", "shape": "box", "half": [18, 18, 3], "path": [{"step": 0, "pos": [24, 24, 3]}]}]
})";
}

Sculpt::Sculpt(State state, Params params, std::vector<Tool> fixed_tools)
    : state_(std::move(state)), params_(params) {
  // Keep the tools that never move (bases, holders); a scene's moving tools belong to its run.
  for (Tool& t : fixed_tools) {
    bool moves = false;
    for (const Key& k : t.path) moves |= k.pose.pos != t.path.front().pose.pos || k.pose.rot != t.path.front().pose.rot;
    if (!moves && t.is_deform()) {
      t.path.resize(1);
      t.active_from = 0;
      t.active_to = std::numeric_limits<int>::max();
      fixed_.push_back(std::move(t));
    }
  }
  refresh_occupied(state_);
}

std::size_t Sculpt::undo_bytes() const {
  std::size_t b = 0;
  for (const State& s : undo_) b += state_bytes(s);
  for (const State& s : redo_) b += state_bytes(s);
  return b;
}

Tool Sculpt::make_tool(const ToolSettings& s, const Pose& pose) const {
  Tool t;
  t.name = std::string("stroke-") + tool_name(s.kind);
  const double r = std::max(0.5, s.size) * state_.grid.cell;
  t.shape.kind = s.shape;
  t.shape.radius = r;
  t.shape.half = glm::dvec3(r);
  t.shape.half_length = s.shape == ShapeKind::Capsule || s.shape == ShapeKind::Cylinder ? r : 0.0;
  t.path = {Key{state_.step, pose}};
  const double k = std::clamp(s.strength, 0.0, 1.0);
  switch (s.kind) {
    case ToolKind::Grab: t.action = Action::Deform; t.grab = true; break;
    case ToolKind::Press: t.action = Action::Deform; t.grab = false; break;
    case ToolKind::Paint:
      t.action = Action::Paint;
      t.rate = 0.05 + 0.45 * k;
      for (int c = 0; c < 3; ++c) t.properties.push_back({kColour + c, s.colour[c]});
      break;
    case ToolKind::Add: t.action = Action::Add; t.rate = 0.02 + 0.18 * k; break;
    case ToolKind::Carve: t.action = Action::Remove; t.rate = 0.02 + 0.28 * k; break;
  }
  return t;
}

// Where a tool starts for a ray: Grab touches the surface from outside (overlapping it by
// half a cell, so it holds the clay), Press rests on it, the material tools sit on it.
std::optional<Pose> Sculpt::place(const ToolSettings& s, const Ray& ray, const glm::dvec3& view, glm::dvec3* anchor) const {
  const std::optional<Hit> hit = pick_surface(state_, ray);
  if (!hit) return std::nullopt;
  const double h = state_.grid.cell, r = std::max(0.5, s.size) * h;
  Pose p;
  switch (s.kind) {
    case ToolKind::Grab: p.pos = hit->point + hit->normal * std::max(0.0, r - 0.75 * h); break;
    case ToolKind::Press: p.pos = hit->point - view * (r + 0.25 * h); break;
    default: p.pos = hit->point; break;
  }
  // Boxes, capsules and cylinders turn to face the viewer (local x across the view).
  if (s.shape != ShapeKind::Sphere) {
    const glm::dvec3 up(0, 0, 1);
    glm::dvec3 x = glm::cross(view, up);
    if (glm::length(x) > 1e-6) {
      x = glm::normalize(x);
      const glm::dvec3 axis = glm::cross(glm::dvec3(1, 0, 0), x);
      const double angle = std::atan2(glm::length(axis), glm::dot(glm::dvec3(1, 0, 0), x)) * 180.0 / 3.14159265358979323846;
      if (glm::length(axis) > 1e-9) p.rot = glm::normalize(axis) * angle;
      else if (x.x < 0) p.rot = glm::dvec3(0, 0, 180);
    }
  }
  if (anchor) *anchor = p.pos;
  return p;
}

void Sculpt::apply(const Command& c) {
  switch (c.type) {
    case Command::Hover: {
      if (stroke_) return;
      hover_.reset();
      break;
    }
    case Command::Begin: {
      if (stroke_) end_stroke();
      hover_.reset();
      glm::dvec3 anchor;
      const std::optional<Pose> pose = place(c.settings, c.ray, c.view, &anchor);
      if (!pose) return;
      // The state before the stroke, for undo (oldest dropped beyond the memory cap).
      redo_.clear();
      undo_.push_back(state_);
      while (undo_.size() > 1 && undo_bytes() > undo_cap_) undo_.pop_front();
      Stroke s;
      s.settings = c.settings;
      s.pose = s.target = *pose;
      s.anchor = anchor;
      s.view = c.view;
      s.last_ray = c.ray;
      s.tool = make_tool(c.settings, *pose);
      stroke_ = std::move(s);
      dirty_ = true;
      return;
    }
    case Command::Move: {
      if (!stroke_) return;
      Stroke& s = *stroke_;
      s.last_ray = c.ray;
      if (s.settings.kind == ToolKind::Grab || s.settings.kind == ToolKind::Press) {
        // Follow the cursor on the plane facing the view through the first contact.
        if (auto p = ray_plane(c.ray, s.anchor, s.view)) {
          s.anchor = *p;
          s.target.pos = s.anchor + s.view * s.push;
        }
      } else if (auto p = place(s.settings, c.ray, s.view, nullptr)) {
        s.target.pos = p->pos;
        s.anchor = p->pos;
      }
      return;
    }
    case Command::End: end_stroke(); return;
    case Command::Undo:
    case Command::Redo: {
      if (stroke_) end_stroke();
      auto& from = c.type == Command::Undo ? undo_ : redo_;
      auto& to = c.type == Command::Undo ? redo_ : undo_;
      if (from.empty()) return;
      to.push_back(std::move(state_));
      state_ = std::move(from.back());
      from.pop_back();
      refresh_occupied(state_);
      settle_left_ = 0;
      dirty_ = true;
      ++edits_;
      return;
    }
  }
  // Hover: where the tool would go.
  glm::dvec3 anchor;
  if (auto pose = place(c.settings, c.ray, c.view, &anchor)) hover_ = make_tool(c.settings, *pose);
}

void Sculpt::end_stroke() {
  if (!stroke_) return;
  stroke_.reset();
  settle_left_ = kSettleSteps;
}

std::optional<Tool> Sculpt::stroke_tool() const {
  if (!stroke_) return std::nullopt;
  Tool t = stroke_->tool;
  t.path = {Key{state_.step, stroke_->pose}};
  return t;
}

bool Sculpt::busy() const { return stroke_.has_value() || settle_left_ > 0; }

void Sculpt::step() {
  std::vector<Tool> tools = fixed_;
  if (stroke_) {
    Stroke& s = *stroke_;
    if (s.settings.kind == ToolKind::Press) {
      // Pushed along the view while held, up to a tool's diameter past the first contact.
      const double r = std::max(0.5, s.settings.size) * state_.grid.cell;
      s.push = std::min(s.push + (0.1 + 0.6 * s.settings.strength) * state_.grid.cell, 2.0 * r);
      s.target.pos = s.anchor + s.view * s.push;
    }
    Tool t = s.tool;
    t.path = {Key{state_.step, s.pose}, Key{state_.step + 1, s.target}};
    t.active_from = state_.step;
    tools.push_back(std::move(t));
    s.pose = s.target;
  } else if (settle_left_ > 0) {
    --settle_left_;
  }
  vclay::step(params_, tools, state_);
  if (!stroke_ && state_.last.at_rest) settle_left_ = 0;
}

// ---- events ----

std::string event_to_json(const InputEvent& e) {
  nlohmann::ordered_json j;
  j["t"] = std::round(e.t * 1e6) / 1e6;
  switch (e.type) {
    case InputEvent::Move: j["type"] = "move"; j["x"] = e.x; j["y"] = e.y; break;
    case InputEvent::Button:
      j["type"] = "button"; j["x"] = e.x; j["y"] = e.y; j["button"] = e.code; j["action"] = e.action; j["mods"] = e.mods;
      break;
    case InputEvent::Wheel: j["type"] = "wheel"; j["x"] = e.x; j["y"] = e.y; break;
    case InputEvent::Key: j["type"] = "key"; j["key"] = e.code; j["action"] = e.action; j["mods"] = e.mods; break;
    case InputEvent::Set:
      j["type"] = "set";
      j["tool"] = tool_name(e.settings.kind);
      j["shape"] = kShapeNames[int(e.settings.shape)];
      j["size"] = e.settings.size;
      j["strength"] = e.settings.strength;
      j["colour"] = {e.settings.colour.r, e.settings.colour.g, e.settings.colour.b};
      break;
  }
  return j.dump();
}

std::optional<InputEvent> event_from_json(const std::string& line, std::string* error) {
  try {
    const nlohmann::json j = nlohmann::json::parse(line);
    InputEvent e;
    e.t = j.at("t").get<double>();
    // integer fields: whole numbers in int's range (a converted 1e30 would be undefined)
    auto integer = [&j](const char* key) {
      const nlohmann::json& v = j.at(key);
      if (!v.is_number_integer() || v.get<std::int64_t>() < INT_MIN || v.get<std::int64_t>() > INT_MAX)
        throw std::runtime_error(std::string("'") + key + "' is not an integer");
      return int(v.get<std::int64_t>());
    };
    const std::string type = j.at("type").get<std::string>();
    if (type == "move" || type == "button" || type == "wheel") {
      e.x = j.at("x").get<double>();
      e.y = j.at("y").get<double>();
    }
    if (type == "move") e.type = InputEvent::Move;
    else if (type == "button" || type == "key") {
      e.type = type == "button" ? InputEvent::Button : InputEvent::Key;
      e.code = integer(type == "button" ? "button" : "key");
      e.action = integer("action");
      e.mods = j.contains("mods") ? integer("mods") : 0;
    } else if (type == "wheel") e.type = InputEvent::Wheel;
    else if (type == "set") {
      e.type = InputEvent::Set;
      const auto kind = tool_from_name(j.value("tool", "grab"));
      if (!kind) throw std::runtime_error("unknown tool '" + j.value("tool", "") + "'");
      e.settings.kind = *kind;
      const std::string shape = j.value("shape", "sphere");
      int si = -1;
      for (int i = 0; i < 4; ++i)
        if (shape == kShapeNames[i]) si = i;
      if (si < 0) throw std::runtime_error("unknown shape '" + shape + "'");
      e.settings.shape = ShapeKind(si);
      e.settings.size = j.value("size", 5.0);
      e.settings.strength = j.value("strength", 0.5);
      if (j.contains("colour"))
        for (int c = 0; c < 3; ++c) e.settings.colour[c] = j["colour"].at(c).get<float>();
    } else
      throw std::runtime_error("unknown event type '" + type + "'");
    return e;
  } catch (const std::exception& ex) {
    if (error) *error = ex.what();
    return std::nullopt;
  }
}

std::string events_header(int width, int height, double rate) {
  nlohmann::ordered_json j = {{"vclay_events", 1}, {"width", width}, {"height", height}, {"rate", rate}};
  return j.dump();
}

std::optional<EventFile> read_events(const std::string& path, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    if (error) *error = path + ": cannot open";
    return std::nullopt;
  }
  EventFile f;
  std::string line;
  int n = 0;
  double last_t = 0.0;
  while (std::getline(in, line)) {
    ++n;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    if (n == 1) {
      try {
        const nlohmann::json j = nlohmann::json::parse(line);
        if (!j.contains("vclay_events")) throw std::runtime_error("expected the header {\"vclay_events\": 1, …}");
        // whole numbers of pixels (a converted 1e30 would be undefined)
        for (const char* key : {"width", "height"})
          if (j.contains(key) && !(j[key].is_number_integer() && j[key].get<std::int64_t>() >= 1 && j[key].get<std::int64_t>() <= 1 << 16))
            throw std::runtime_error(std::string("'") + key + "' is not a whole number of pixels from 1 to 65536");
        f.width = int(j.value("width", std::int64_t(1280)));
        f.height = int(j.value("height", std::int64_t(800)));
        f.rate = j.value("rate", 30.0);
        if (f.width < 1 || f.height < 1 || !(f.rate > 0)) throw std::runtime_error("bad width, height or rate");
      } catch (const std::exception& ex) {
        if (error) *error = path + ": line 1: " + ex.what();
        return std::nullopt;
      }
      continue;
    }
    std::string why;
    std::optional<InputEvent> e = event_from_json(line, &why);
    if (!e) {
      if (error) *error = path + ": line " + std::to_string(n) + ": " + why;
      return std::nullopt;
    }
    if (e->t < last_t) {
      if (error) *error = path + ": line " + std::to_string(n) + ": times must not decrease";
      return std::nullopt;
    }
    last_t = e->t;
    f.events.push_back(*e);
  }
  if (n == 0) {
    if (error) *error = path + ": empty";
    return std::nullopt;
  }
  return f;
}

Requests Controller::handle(const InputEvent& e, double width, double height, const std::function<void(const Command&)>& send) {
  Requests req;
  auto command = [&](Command::Type type) {
    Command c;
    c.type = type;
    c.ray = camera.ray(x_, y_, width, height);
    c.view = c.ray.dir;
    c.settings = settings;
    send(c);
  };
  switch (e.type) {
    case InputEvent::Move: {
      const double dx = e.x - x_, dy = e.y - y_;
      x_ = e.x;
      y_ = e.y;
      if (orbit_) camera.orbit(dx, dy);
      else if (pan_) camera.pan(dx, dy, height);
      else command(stroke_ ? Command::Move : Command::Hover);
      break;
    }
    case InputEvent::Button: {
      x_ = e.x;
      y_ = e.y;
      if (e.action == 1) {
        if (e.code == button::Middle || (e.code == button::Left && (e.mods & mods::Alt))) {
          (e.mods & mods::Shift ? pan_ : orbit_) = true;
        } else if (e.code == button::Left && !stroke_ && !orbit_ && !pan_) {
          stroke_ = true;
          command(Command::Begin);
        }
      } else if (e.action == 0) {
        if (e.code == button::Left && stroke_) {
          stroke_ = false;
          command(Command::End);
        }
        if (e.code == button::Middle || e.code == button::Left) orbit_ = pan_ = false;
      }
      break;
    }
    case InputEvent::Wheel:
      if (!stroke_) camera.zoom(e.y);
      break;
    case InputEvent::Key: {
      if (e.action == 0) break;
      const bool ctrl = e.mods & mods::Ctrl, shift = e.mods & mods::Shift;
      if (ctrl && e.code == key::Z) command(shift ? Command::Redo : Command::Undo);
      else if (ctrl && e.code == key::S) req.save = true;
      else if (ctrl && e.code == key::Q) req.quit = true;
      else if (!ctrl && e.code == key::F) req.frame = true;
      else if (!ctrl && e.code == key::M) req.toggle_look = true;
      else if (!ctrl && e.code == key::LeftBracket) settings.size = std::max(0.5, settings.size / 1.15);
      else if (!ctrl && e.code == key::RightBracket) settings.size = std::min(64.0, settings.size * 1.15);
      else if (!ctrl && e.code >= key::One && e.code < key::One + 5) settings.kind = ToolKind(e.code - key::One);
      break;
    }
    case InputEvent::Set: settings = e.settings; break;
  }
  return req;
}

}  // namespace vclay::app
