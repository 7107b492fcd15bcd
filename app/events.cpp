// app/events.cpp — recorded input: events as JSON lines (app/sculpt.h, "input events";
// docs/app.md, "Recorded input").
#include <climits>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "app/sculpt.h"

namespace vclay::app {
namespace {

const char* kShapeNames[] = {"sphere", "box", "capsule", "cylinder"};

}  // namespace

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
      if (e.settings.symmetry.active()) {
        const Symmetry& y = e.settings.symmetry;
        j["mirror"] = {y.mirror[0], y.mirror[1], y.mirror[2]};
        j["radial"] = y.radial;
        j["radial_axis"] = y.radial_axis;
      }
      if (e.settings.turn_step != ToolSettings{}.turn_step) j["turn_step"] = e.settings.turn_step;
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
      if (j.contains("mirror"))
        for (int a = 0; a < 3; ++a) e.settings.symmetry.mirror[a] = j["mirror"].at(a).get<bool>();
      e.settings.symmetry.radial = j.value("radial", 1);
      e.settings.symmetry.radial_axis = j.value("radial_axis", 2);
      if (e.settings.symmetry.radial < 1 || e.settings.symmetry.radial > 64)
        throw std::runtime_error("radial must be 1 to 64, not " + std::to_string(e.settings.symmetry.radial));
      if (e.settings.symmetry.radial_axis < 0 || e.settings.symmetry.radial_axis > 2)
        throw std::runtime_error("radial_axis must be 0, 1 or 2");
      e.settings.turn_step = j.value("turn_step", ToolSettings{}.turn_step);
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

}  // namespace vclay::app
