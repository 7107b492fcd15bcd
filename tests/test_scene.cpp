// Scene files (src/io/scene.cpp): the format's example parses to the right values, every kind
// of bad input is an error naming its JSON path, and build_state blends the clay by eq. 4.
#include <algorithm>
#include <climits>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>
#include <glm/geometric.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "temp_dir.h"
#include "vclay/document.h"
#include "vclay/measure.h"
#include "vclay/scene.h"

namespace vclay {
namespace {

// The example of the scene-format contract, verbatim.
const char* kContractScene = R"({
  "grid":  {"size": [96, 48, 48], "cell": 1.0},
  "params": {"volume_iterations": 16},
  "clay": [
    {"shape": "box", "min": [8, 16, 16], "max": [88, 32, 24], "colour": [0.9, 0.2, 0.2], "fluidity": 0.0},
    {"shape": "sphere", "center": [48, 24, 24], "radius": 10},
    {"shape": "cylinder", "center": [48, 24, 24], "radius": 6, "half_length": 20, "axis": [1, 0, 0]}
  ],
  "tools": [
    {"name": "holder", "shape": "box", "half": [4, 10, 10], "action": "deform", "path": [{"step": 0, "pos": [6, 24, 24]}]},
    {"name": "twister", "shape": "box", "half": [4, 10, 10],
     "path": [{"step": 0, "pos": [90, 24, 24], "rot": [0, 0, 0]}, {"step": 200, "pos": [90, 24, 24], "rot": [180, 0, 0]}]},
    {"name": "finger", "shape": "sphere", "radius": 3, "grab": false, "path": [{"step": 0, "pos": [48, 24, 40]}, {"step": 60, "pos": [48, 24, 30]}]},
    {"name": "stick", "shape": "capsule", "radius": 2, "half_length": 6, "path": [{"step": 0, "pos": [48, 24, 40]}]},
    {"name": "nozzle", "shape": "sphere", "radius": 2, "action": "add", "rate": 0.5, "colour": [1, 1, 1], "fluidity": 0.2, "path": [{"step": 0, "pos": [48, 24, 24]}], "active": [0, 50]},
    {"name": "brush", "shape": "sphere", "radius": 4, "action": "paint", "rate": 0.2, "colour": [0, 1, 0], "fluidity": 0.8, "path": [{"step": 0, "pos": [48, 24, 30]}]}
  ],
  "steps": 200
})";

Scene parse_ok(const std::string& text) {
  Result<Scene> r = parse_scene(text, "test.json");
  if (const InputError* e = std::get_if<InputError>(&r)) ADD_FAILURE() << e->text();
  return std::holds_alternative<Scene>(r) ? std::get<Scene>(r) : Scene{};
}

// (component, value) pairs, for comparing property lists.
std::vector<std::pair<int, float>> pairs(const std::vector<PropertyValue>& v) {
  std::vector<std::pair<int, float>> out;
  for (const PropertyValue& p : v) out.emplace_back(p.component, p.value);
  return out;
}
using Pairs = std::vector<std::pair<int, float>>;
const Pairs kDefaults = {{kFluidity, 0.0f}, {kColour, kClayColour[0]}, {kColour + 1, kClayColour[1]}, {kColour + 2, kClayColour[2]}};

void expect_vec(const glm::dvec3& v, double x, double y, double z) {
  EXPECT_EQ(v.x, x);
  EXPECT_EQ(v.y, y);
  EXPECT_EQ(v.z, z);
}

TEST(SceneParse, ContractExample) {
  Scene s = parse_ok(kContractScene);
  EXPECT_EQ(s.path, "test.json");
  EXPECT_EQ(s.grid.size, glm::ivec3(96, 48, 48));
  EXPECT_EQ(s.grid.cell, 1.0);
  EXPECT_EQ(s.params.volume_iterations, 16);
  EXPECT_EQ(s.params.tension, Params{}.tension);
  EXPECT_EQ(s.steps, 200);
  EXPECT_TRUE(s.extra_channels.empty());

  ASSERT_EQ(s.clay.size(), 3u);
  const Tool& box = s.clay[0].shape;
  EXPECT_EQ(box.shape.kind, ShapeKind::Box);
  expect_vec(box.shape.half, 40, 8, 4);
  ASSERT_EQ(box.path.size(), 1u);
  EXPECT_EQ(box.path[0].step, 0);
  expect_vec(box.path[0].pose.pos, 48, 24, 20);
  expect_vec(box.path[0].pose.rot, 0, 0, 0);
  EXPECT_EQ(pairs(s.clay[0].values), (Pairs{{kFluidity, 0.0f}, {kColour, 0.9f}, {kColour + 1, 0.2f}, {kColour + 2, 0.2f}}));

  const Tool& ball = s.clay[1].shape;
  EXPECT_EQ(ball.shape.kind, ShapeKind::Sphere);
  EXPECT_EQ(ball.shape.radius, 10.0);
  expect_vec(ball.path[0].pose.pos, 48, 24, 24);
  EXPECT_EQ(pairs(s.clay[1].values), kDefaults);

  const Tool& rod = s.clay[2].shape;
  EXPECT_EQ(rod.shape.kind, ShapeKind::Cylinder);
  EXPECT_EQ(rod.shape.radius, 6.0);
  EXPECT_EQ(rod.shape.half_length, 20.0);
  expect_vec(rod.path[0].pose.rot, 0, 0, 0);  // axis +x: no turn

  ASSERT_EQ(s.tools.size(), 6u);
  const Tool& holder = s.tools[0];
  EXPECT_EQ(holder.name, "holder");
  EXPECT_EQ(holder.shape.kind, ShapeKind::Box);
  expect_vec(holder.shape.half, 4, 10, 10);
  EXPECT_EQ(holder.action, Action::Deform);
  EXPECT_TRUE(holder.grab);
  EXPECT_EQ(holder.active_from, 0);
  EXPECT_EQ(holder.active_to, INT_MAX);
  ASSERT_EQ(holder.path.size(), 1u);
  expect_vec(holder.path[0].pose.pos, 6, 24, 24);

  const Tool& twister = s.tools[1];
  ASSERT_EQ(twister.path.size(), 2u);
  EXPECT_EQ(twister.path[1].step, 200);
  expect_vec(twister.path[0].pose.rot, 0, 0, 0);
  expect_vec(twister.path[1].pose.rot, 180, 0, 0);
  expect_vec(twister.path[1].pose.pos, 90, 24, 24);

  const Tool& finger = s.tools[2];
  EXPECT_EQ(finger.shape.kind, ShapeKind::Sphere);
  EXPECT_EQ(finger.shape.radius, 3.0);
  EXPECT_FALSE(finger.grab);
  EXPECT_EQ(finger.path[1].step, 60);
  expect_vec(finger.path[1].pose.pos, 48, 24, 30);

  const Tool& stick = s.tools[3];
  EXPECT_EQ(stick.shape.kind, ShapeKind::Capsule);
  EXPECT_EQ(stick.shape.radius, 2.0);
  EXPECT_EQ(stick.shape.half_length, 6.0);

  const Tool& nozzle = s.tools[4];
  EXPECT_EQ(nozzle.action, Action::Add);
  EXPECT_EQ(nozzle.rate, 0.5);
  EXPECT_EQ(nozzle.active_from, 0);
  EXPECT_EQ(nozzle.active_to, 50);
  EXPECT_TRUE(nozzle.active_at(49));
  EXPECT_FALSE(nozzle.active_at(50));
  EXPECT_EQ(pairs(nozzle.properties), (Pairs{{kFluidity, 0.2f}, {kColour, 1.0f}, {kColour + 1, 1.0f}, {kColour + 2, 1.0f}}));

  const Tool& brush = s.tools[5];
  EXPECT_EQ(brush.action, Action::Paint);
  EXPECT_EQ(brush.rate, 0.2);
  EXPECT_EQ(pairs(brush.properties), (Pairs{{kFluidity, 0.8f}, {kColour, 0.0f}, {kColour + 1, 1.0f}, {kColour + 2, 0.0f}}));
}

TEST(SceneParse, DefaultsAndOptionalFields) {
  Scene s = parse_ok(R"({"grid": {"size": [4, 5, 6]},
    "tools": [{"shape": "sphere", "radius": 1, "path": [{"step": 3, "pos": [1, 2, 3]}]},
              {"shape": "box", "half": [1, 1, 1], "action": "remove", "rate": 0.25, "path": [{"step": 0, "pos": [0, 0, 0]}]}]})");
  EXPECT_EQ(s.grid.size, glm::ivec3(4, 5, 6));
  EXPECT_EQ(s.grid.cell, 1.0);
  EXPECT_EQ(s.steps, 0);
  EXPECT_TRUE(s.clay.empty());
  ASSERT_EQ(s.tools.size(), 2u);
  EXPECT_EQ(s.tools[0].name, "tool0");
  EXPECT_EQ(s.tools[1].name, "tool1");
  EXPECT_EQ(s.tools[0].action, Action::Deform);
  EXPECT_TRUE(s.tools[0].grab);
  expect_vec(s.tools[0].path[0].pose.rot, 0, 0, 0);
  EXPECT_EQ(s.tools[1].action, Action::Remove);
  EXPECT_EQ(s.tools[1].rate, 0.25);
  EXPECT_TRUE(s.tools[1].properties.empty());
  // an add tool that names nothing adds clay of the default properties
  Scene add = parse_ok(R"({"grid": {"size": [4, 4, 4]},
    "tools": [{"shape": "sphere", "radius": 1, "action": "add", "rate": 1, "path": [{"step": 0, "pos": [1, 1, 1]}]}]})");
  EXPECT_EQ(pairs(add.tools[0].properties), kDefaults);
}

TEST(SceneParse, AllParams) {
  Scene s = parse_ok(R"({"grid": {"size": [2, 2, 2], "cell": 0.25}, "params": {"max_motion": 0.25, "rho_empty": 0.01,
    "volume_iterations": 8, "volume_tolerance": 0.001, "excess_tolerance": 0.002, "tension": 0.5, "dilation": false,
    "dilation_sigma": 2, "smoothing": 0.05, "max_substeps": 64, "incompressible": true}})");
  EXPECT_EQ(s.grid.cell, 0.25);
  EXPECT_EQ(s.params.max_motion, 0.25);
  EXPECT_EQ(s.params.rho_empty, 0.01);
  EXPECT_EQ(s.params.volume_iterations, 8);
  EXPECT_EQ(s.params.volume_tolerance, 0.001);
  EXPECT_EQ(s.params.excess_tolerance, 0.002);
  EXPECT_EQ(s.params.tension, 0.5);
  EXPECT_FALSE(s.params.dilation);
  EXPECT_EQ(s.params.dilation_sigma, 2.0);
  EXPECT_EQ(s.params.smoothing, 0.05);
  EXPECT_EQ(s.params.max_substeps, 64);
  EXPECT_TRUE(s.params.incompressible);
}

// The axis of a cylinder or capsule becomes a rotation vector that turns local x onto it.
TEST(SceneParse, AxisBecomesRotation) {
  const char* axes[] = {"[0, 0, 2]", "[-1, 0, 0]", "[-1, 1e-17, 0]", "[1, 1e-300, 0]", "[0, -3, 0]", "[1, 2, -2]", "[1e-300, 0, -1e-300]"};
  for (const char* axis : axes) {
    Scene s = parse_ok(std::string(R"({"grid": {"size": [4, 4, 4]}, "clay": [{"shape": "capsule", "center": [2, 2, 2],
      "radius": 1, "half_length": 1, "axis": )") + axis + "}]}");
    ASSERT_EQ(s.clay.size(), 1u) << axis;
    const Pose& p = s.clay[0].shape.path[0].pose;
    nlohmann::json a = nlohmann::json::parse(axis);
    glm::dvec3 v(a[0].get<double>(), a[1].get<double>(), a[2].get<double>());
    glm::dvec3 want = glm::normalize(v / std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)}));
    glm::dvec3 got = rotation_of(p) * glm::dvec3(1, 0, 0);
    EXPECT_LT(glm::length(got - want), 1e-12) << axis;
  }
  Scene s = parse_ok(R"({"grid": {"size": [4, 4, 4]}, "clay": [{"shape": "cylinder", "center": [2, 2, 2], "radius": 1,
    "half_length": 1, "axis": [0, 0, 1]}]})");
  const glm::dvec3 rot = s.clay[0].shape.path[0].pose.rot;
  EXPECT_EQ(rot.x, 0.0);
  EXPECT_NEAR(rot.y, -90.0, 1e-12);
  EXPECT_EQ(rot.z, 0.0);
}

TEST(SceneParse, ExtraChannels) {
  Scene s = parse_ok(R"({"grid": {"size": [4, 4, 4]},
    "channels": [{"name": "temperature", "default": 0.5}, {"name": "wet", "default": [1, 2]}, {"name": "plain"}],
    "clay": [{"shape": "sphere", "center": [2, 2, 2], "radius": 1, "channels": {"temperature": 0.25}}],
    "tools": [{"shape": "sphere", "radius": 1, "action": "paint", "rate": 1, "channels": {"wet": [3, 4]}, "path": [{"step": 0, "pos": [1, 1, 1]}]}]})");
  ASSERT_EQ(s.extra_channels.size(), 3u);
  EXPECT_EQ(s.extra_channels[0].name, "temperature");
  EXPECT_EQ(s.extra_channels[0].components, 1);
  EXPECT_EQ(s.extra_channels[0].default_value, std::vector<float>{0.5f});
  EXPECT_EQ(s.extra_channels[1].name, "wet");
  EXPECT_EQ(s.extra_channels[1].components, 2);
  EXPECT_EQ(s.extra_channels[1].default_value, (std::vector<float>{1.0f, 2.0f}));
  EXPECT_EQ(s.extra_channels[2].default_value, std::vector<float>{0.0f});
  // components: fluidity 0, colour 1–3, temperature 4, wet 5–6, plain 7
  Pairs clay = kDefaults;
  clay.insert(clay.end(), {{4, 0.25f}, {5, 1.0f}, {6, 2.0f}, {7, 0.0f}});
  EXPECT_EQ(pairs(s.clay[0].values), clay);
  EXPECT_EQ(pairs(s.tools[0].properties), (Pairs{{5, 3.0f}, {6, 4.0f}}));
}

// ---- bad scenes: each names its JSON path and what was expected ----

struct BadScene {
  const char* name;
  std::string json;
  std::string where;
  std::string message;  // a fragment of the message
};

const std::string kGrid = R"("grid": {"size": [8, 8, 8]})";
std::string with_tool(const std::string& tool) { return "{" + kGrid + R"(, "tools": [)" + tool + "]}"; }
std::string with_clay(const std::string& entry) { return "{" + kGrid + R"(, "clay": [)" + entry + "]}"; }
const std::string kPath = R"("path": [{"step": 0, "pos": [4, 4, 4]}])";

const BadScene kBadScenes[] = {
    {"unknown top-level field", "{" + kGrid + R"(, "stpes": 3})", "stpes",
     "unknown field 'stpes' (expected one of: grid, params, channels, clay, tools, steps, hands)"},
    {"unknown grid field", R"({"grid": {"size": [8, 8, 8], "cells": 1}})", "grid.cells", "unknown field 'cells' (expected one of: size, cell)"},
    {"unknown tool field", with_tool(R"({"shape": "sphere", "radus": 2, )" + kPath + "}"), "tools[0].radus",
     "unknown field 'radus' (expected one of: name, shape, action, path, active, radius, grab, grip)"},
    {"unknown key field", with_tool(R"({"shape": "sphere", "radius": 2, "path": [{"step": 0, "pos": [4, 4, 4], "spin": 1}]})"),
     "tools[0].path[0].spin", "unknown field 'spin' (expected one of: step, pos, rot)"},
    {"unknown clay field", with_clay(R"({"shape": "sphere", "center": [4, 4, 4], "radius": 2, "color": [1, 0, 0]})"), "clay[0].color",
     "unknown field 'color'"},
    {"wrong type", R"({"grid": {"size": "8"}})", "grid.size", "expected an array of 3 integers, got \"8\""},
    {"short vector", with_tool(R"({"shape": "sphere", "radius": 2, "path": [{"step": 0, "pos": [4, 4, 4]}, {"step": 1, "pos": [4, 4]}]})"),
     "tools[0].path[1].pos", "expected an array of 3 numbers, got an array of 2 elements"},
    {"vector element type", with_tool(R"({"shape": "sphere", "radius": 2, "path": [{"step": 0, "pos": [4, "4", 4]}]})"),
     "tools[0].path[0].pos[1]", "expected a number, got \"4\""},
    {"negative radius", with_clay(R"({"shape": "sphere", "center": [4, 4, 4], "radius": -3})"), "clay[0].radius",
     "expected a positive number, got -3"},
    {"negative half size", with_tool(R"({"shape": "box", "half": [1, -2, 1], )" + kPath + "}"), "tools[0].half[1]",
     "expected a positive number, got -2"},
    {"keys out of order", with_tool(R"({"shape": "sphere", "radius": 1, "path": [{"step": 20, "pos": [4, 4, 4]}, {"step": 10, "pos": [4, 4, 5]}]})"),
     "tools[0].path[1].step", "keys out of order: step 10 after step 20"},
    {"repeated key step", with_tool(R"({"shape": "sphere", "radius": 1, "path": [{"step": 5, "pos": [4, 4, 4]}, {"step": 5, "pos": [4, 4, 5]}]})"),
     "tools[0].path[1].step", "keys out of order: step 5 after step 5"},
    {"empty path", with_tool(R"({"shape": "sphere", "radius": 1, "path": []})"), "tools[0].path",
     "expected a non-empty array of keys, got an array of 0 elements"},
    {"malformed JSON", "{\n  " + kGrid + ",\n  \"steps\" 3\n}", "line 3, column 11",
     "malformed JSON: syntax error while parsing object separator - unexpected number literal; expected ':'"},
    {"truncated JSON", "{\n  " + kGrid + ",\n", "line 3, column 1", "malformed JSON: syntax error while parsing object key - unexpected end of input"},
    {"empty text", "", "line 1, column 1", "malformed JSON: syntax error while parsing value - unexpected end of input"},
    {"not an object", "[1, 2]", "", "expected an object, got an array of 2 elements"},
    {"missing grid", R"({"steps": 1})", "", "missing required field 'grid'"},
    {"missing path", with_tool(R"({"shape": "sphere", "radius": 1})"), "tools[0]", "missing required field 'path' (a non-empty array of keys)"},
    {"missing radius", with_tool(R"({"shape": "capsule", "half_length": 1, )" + kPath + "}"), "tools[0]", "missing required field 'radius'"},
    {"missing shape", with_tool(R"({"radius": 1, )" + kPath + "}"), "tools[0]", "missing required field 'shape' (one of: sphere, box, capsule, cylinder)"},
    {"bad shape", with_clay(R"({"shape": "cone", "center": [4, 4, 4], "radius": 1})"), "clay[0].shape",
     "expected one of: sphere, box, capsule, cylinder, mesh, document, got \"cone\""},
    {"mesh without a file", with_clay(R"({"shape": "mesh", "size": 4})"), "clay[0]", "missing required field 'file'"},
    {"mesh file missing", with_clay(R"({"shape": "mesh", "file": "/no/such/mesh.obj"})"), "clay[0].file", "/no/such/mesh.obj: no such file"},
    {"document file missing", with_clay(R"({"shape": "document", "file": "/no/such/doc.vdb"})"), "clay[0].file",
     "/no/such/doc.vdb: no such file"},
    {"radius on a mesh entry", with_clay(R"({"shape": "mesh", "file": "m.obj", "radius": 2})"), "clay[0].radius",
     "unknown field 'radius' (expected one of: shape, file, center, size, colour, fluidity, channels)"},
    {"bad action", with_tool(R"({"shape": "sphere", "radius": 1, "action": "smash", )" + kPath + "}"), "tools[0].action",
     "expected one of: deform, add, remove, paint, got \"smash\""},
    {"grab on a paint tool", with_tool(R"({"shape": "sphere", "radius": 1, "action": "paint", "rate": 0.5, "colour": [1, 0, 0], "grab": true, )" + kPath + "}"),
     "tools[0].grab", "field 'grab' does not apply to action 'paint'"},
    {"grip on a remove tool", with_tool(R"({"shape": "sphere", "radius": 1, "action": "remove", "rate": 0.5, "grip": 1, )" + kPath + "}"),
     "tools[0].grip", "field 'grip' does not apply to action 'remove'"},
    {"negative grip", with_tool(R"({"shape": "sphere", "radius": 1, "grip": -1, )" + kPath + "}"), "tools[0].grip",
     "expected an integer"},
    {"rate on a deform tool", with_tool(R"({"shape": "sphere", "radius": 1, "rate": 0.5, )" + kPath + "}"), "tools[0].rate",
     "field 'rate' does not apply to action 'deform'"},
    {"radius on a box tool", with_tool(R"({"shape": "box", "half": [1, 1, 1], "radius": 1, )" + kPath + "}"), "tools[0].radius",
     "field 'radius' does not apply to shape 'box' (it takes: half)"},
    {"radius on a box entry", with_clay(R"({"shape": "box", "min": [1, 1, 1], "max": [2, 2, 2], "radius": 1})"), "clay[0].radius",
     "field 'radius' does not apply to shape 'box' (it takes: min, max)"},
    {"paint with nothing to paint", with_tool(R"({"shape": "sphere", "radius": 1, "action": "paint", "rate": 0.5, )" + kPath + "}"), "tools[0]",
     "a paint tool must name what it paints"},
    {"missing rate", with_tool(R"({"shape": "sphere", "radius": 1, "action": "add", )" + kPath + "}"), "tools[0]", "missing required field 'rate'"},
    {"paint rate above 1", with_tool(R"({"shape": "sphere", "radius": 1, "action": "paint", "rate": 1.5, "fluidity": 1, )" + kPath + "}"),
     "tools[0].rate", "expected a number in [0, 1], got 1.5"},
    {"unknown param", "{" + kGrid + R"(, "params": {"tensio": 0.5}})", "params.tensio", "unknown field 'tensio' (expected one of: max_motion, rho_empty,"},
    {"invalid param value", "{" + kGrid + R"(, "params": {"tension": 2}})", "params.tension", "expected a fraction in [0, 1], got 2"},
    {"smoothing above the explicit scheme's limit", "{" + kGrid + R"(, "params": {"smoothing": 0.3}})", "params.smoothing",
     "expected a fraction in [0, 0.25], got 0.3"},
    {"param of the wrong type", "{" + kGrid + R"(, "params": {"dilation": 1}})", "params.dilation", "expected true or false, got 1"},
    {"grid too large", R"({"grid": {"size": [8, 600, 8]}})", "grid.size[1]", "grid too large: 600 cells on an axis (at most 512 per axis"},
    {"grid size zero", R"({"grid": {"size": [8, 0, 8]}})", "grid.size[1]", "expected an integer ≥ 1, got 0"},
    {"cell not positive", R"({"grid": {"size": [8, 8, 8], "cell": 0}})", "grid.cell", "expected a positive number, got 0"},
    {"non-finite number", with_clay(R"({"shape": "sphere", "center": [4, 4, 4], "radius": 1e400})"), "line 1, column 91",
     "number out of range: 1e400 (expected a finite number)"},
    {"huge number", with_tool(R"({"shape": "sphere", "radius": 1e300, )" + kPath + "}"), "tools[0].radius",
     "expected a number of magnitude at most 1e9, got 1e+300"},
    {"repeated field", R"({"grid": {"size": [8, 8, 8], "size": [4, 4, 4]}})", "grid.size", "field 'size' appears twice"},
    {"repeated field in an array", with_tool(R"({"shape": "sphere", "radius": 1, )" + kPath + R"(}, {"shape": "sphere", "radius": 1,
       "path": [{"step": 0, "pos": [1, 1, 1]}, {"step": 1, "pos": [1, 1, 1], "pos": [2, 2, 2]}]})"),
     "tools[1].path[1].pos", "field 'pos' appears twice"},
    {"duplicate channel", "{" + kGrid + R"(, "channels": [{"name": "temperature"}, {"name": "temperature", "default": 1}]})",
     "channels[1].name", "duplicate channel 'temperature'"},
    {"built-in channel name", "{" + kGrid + R"(, "channels": [{"name": "colour"}]})", "channels[0].name", "'colour' is built in"},
    {"channel grid name clash", "{" + kGrid + R"(, "channels": [{"name": "t", "default": [0, 0]}, {"name": "t_1"}]})", "channels[1].name",
     "channel 't_1' would be stored as grid 't_1', which channel 't' already uses"},
    {"unknown channel value", with_clay(R"({"shape": "sphere", "center": [4, 4, 4], "radius": 1, "channels": {"temp": 1}})"), "clay[0].channels.temp",
     "unknown channel 'temp' (the scene declares no channels)"},
    {"channel value of the wrong size", "{" + kGrid + R"(, "channels": [{"name": "wet", "default": [0, 0]}], "clay": [{"shape": "sphere",
       "center": [4, 4, 4], "radius": 1, "channels": {"wet": 1}}]})", "clay[0].channels.wet", "expected an array of 2 numbers, got 1"},
    {"colour out of range", with_clay(R"({"shape": "sphere", "center": [4, 4, 4], "radius": 1, "colour": [1.2, 0, 0]})"), "clay[0].colour[0]",
     "expected a number in [0, 1], got 1.2"},
    {"zero axis", with_clay(R"({"shape": "cylinder", "center": [4, 4, 4], "radius": 1, "half_length": 2, "axis": [0, 0, 0]})"), "clay[0].axis",
     "expected a non-zero direction"},
    {"empty box", with_clay(R"({"shape": "box", "min": [1, 1, 1], "max": [2, 1, 2]})"), "clay[0].max", "expected max > min on every axis"},
    {"active out of order", with_tool(R"({"shape": "sphere", "radius": 1, "active": [50, 10], )" + kPath + "}"), "tools[0].active",
     "expected [from, to] with from ≤ to, got [50, 10]"},
    {"negative steps", "{" + kGrid + R"(, "steps": -1})", "steps", "expected an integer ≥ 0, got -1"},
    {"fractional steps", "{" + kGrid + R"(, "steps": 2.5})", "steps", "expected an integer ≥ 0, got 2.5"},
    {"clay not a list", "{" + kGrid + R"(, "clay": {"shape": "sphere"}})", "clay", "expected an array, got an object"},
};

TEST(SceneErrors, EachBadSceneNamesItsPath) {
  for (const BadScene& bad : kBadScenes) {
    Result<Scene> r = parse_scene(bad.json, "bad.json");
    const InputError* e = std::get_if<InputError>(&r);
    ASSERT_NE(e, nullptr) << bad.name << ": accepted";
    EXPECT_EQ(e->file, "bad.json") << bad.name;
    EXPECT_EQ(e->where, bad.where) << bad.name << ": " << e->text();
    EXPECT_NE(e->message.find(bad.message), std::string::npos) << bad.name << ": " << e->text();
  }
}

TEST(SceneErrors, TextJoinsFileWhereAndMessage) {
  EXPECT_EQ((InputError{"a.json", "tools[2].path[1].pos", "expected an array of 3 numbers"}).text(),
            "a.json: tools[2].path[1].pos: expected an array of 3 numbers");
  EXPECT_EQ((InputError{"a.json", "", "cannot open: No such file or directory"}).text(), "a.json: cannot open: No such file or directory");
}

TEST(SceneErrors, MissingFileAndDirectory) {
  test::TempDir dir;
  Result<Scene> r = load_scene(dir / "nope.json");
  ASSERT_TRUE(std::holds_alternative<InputError>(r));
  EXPECT_EQ(std::get<InputError>(r).text(), dir / "nope.json" + ": cannot open: No such file or directory");
  Result<Scene> d = load_scene(dir.path().string());
  ASSERT_TRUE(std::holds_alternative<InputError>(d));
  EXPECT_EQ(std::get<InputError>(d).message, "is a directory, expected a scene file");
}

TEST(SceneParse, LoadsFromFile) {
  test::TempDir dir;
  test::write_text(dir / "scene.json", kContractScene);
  Result<Scene> r = load_scene(dir / "scene.json");
  ASSERT_TRUE(std::holds_alternative<Scene>(r));
  EXPECT_EQ(std::get<Scene>(r).path, dir / "scene.json");
  EXPECT_EQ(std::get<Scene>(r).tools.size(), 6u);
}

// Every complete scene in docs/scene-format.md (a ```json block holding "grid") is valid.
TEST(SceneParse, DocumentedExamplesParse) {
  const std::string doc = test::read_text(std::string(VCLAY_SOURCE_DIR) + "/docs/scene-format.md");
  int scenes = 0;
  for (std::size_t at = doc.find("```json\n"); at != std::string::npos; at = doc.find("```json\n", at + 1)) {
    std::size_t begin = at + 8, end = doc.find("```", begin);
    std::string block = doc.substr(begin, end - begin);
    if (block.find("\"grid\": {") == std::string::npos || block.rfind("{\n", 0) != 0) continue;
    ++scenes;
    Scene s = parse_ok(block);
    EXPECT_FALSE(s.tools.empty()) << block;
  }
  EXPECT_GE(scenes, 1);
}

// ---- build_state ----

// Two boxes over a 4³ grid, in z layers: the first fills layers 0–1; the second covers layer 1
// by ¾, layer 2 fully and layer 3 by ¼ (its faces at z = 1.25 and 3.25, cell centres at k + ½).
TEST(SceneBuild, BoxesBlendByCoverage) {
  Scene s = parse_ok(R"({"grid": {"size": [4, 4, 4]}, "clay": [
    {"shape": "box", "min": [0, 0, 0], "max": [4, 4, 2], "colour": [0.1, 0.2, 0.3], "fluidity": 0.5},
    {"shape": "box", "min": [0, 0, 1.25], "max": [4, 4, 3.25], "colour": [0.9, 0.8, 0.7]}]})");
  State st = build_state(s);
  EXPECT_EQ(st.step, 0);
  EXPECT_EQ(st.initial_mass, 16 * (1 + 1 + 1 + 0.25));
  EXPECT_EQ(st.added, 0.0);
  EXPECT_EQ(st.removed, 0.0);
  const float c1[3] = {0.1f, 0.2f, 0.3f}, c2[3] = {0.9f, 0.8f, 0.7f};
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 4; ++i) {
        std::size_t c = st.grid.index(i, j, k);
        SCOPED_TRACE(testing::Message() << "cell " << i << "," << j << "," << k);
        EXPECT_EQ(st.density[c], k == 3 ? 0.25f : 1.0f);
        for (int a = 0; a < 3; ++a) {
          // layer 1: eq. 4 with weights cov = ¾ (new) and (1 − cov)·ρ_old = ¼ (old)
          float want = k == 0 ? c1[a] : k == 1 ? float(0.75 * c2[a] + 0.25 * c1[a]) : c2[a];
          EXPECT_FLOAT_EQ(st.props[kColour + a][c], want);
        }
        // the second entry names no fluidity: it blends the default (0) in
        EXPECT_FLOAT_EQ(st.props[kFluidity][c], k == 0 ? 0.5f : k == 1 ? 0.125f : 0.0f);
      }
}

// A box entry covers every cell whose centre lies at least h/2 inside it fully, with its colour.
TEST(SceneBuild, BoxInteriorIsFull) {
  Scene s = parse_ok(R"({"grid": {"size": [12, 10, 8], "cell": 0.5}, "clay": [
    {"shape": "box", "min": [1, 1, 1], "max": [5, 4, 3], "colour": [0.25, 0.5, 0.75]}]})");
  State st = build_state(s);
  int full = 0;
  for (int k = 0; k < 8; ++k)
    for (int j = 0; j < 10; ++j)
      for (int i = 0; i < 12; ++i) {
        std::size_t c = st.grid.index(i, j, k);
        bool inside = i >= 2 && i < 10 && j >= 2 && j < 8 && k >= 2 && k < 6;  // cells of [1,5]×[1,4]×[1,3]
        EXPECT_EQ(st.density[c], inside ? 1.0f : 0.0f) << i << "," << j << "," << k;
        if (!inside) continue;
        ++full;
        EXPECT_EQ(st.props[kColour][c], 0.25f);
        EXPECT_EQ(st.props[kColour + 1][c], 0.5f);
        EXPECT_EQ(st.props[kColour + 2][c], 0.75f);
      }
  EXPECT_EQ(full, 8 * 6 * 4);
  EXPECT_EQ(st.initial_mass, 8 * 6 * 4);
}

// ---- clay from meshes and documents ----

const char* kCubeObj = "v -1 -1 -1\nv 1 -1 -1\nv -1 1 -1\nv 1 1 -1\nv -1 -1 1\nv 1 -1 1\nv -1 1 1\nv 1 1 1\n"
                       "f 1 3 4\nf 1 4 2\nf 5 6 8\nf 5 8 7\nf 1 2 6\nf 1 6 5\nf 3 7 8\nf 3 8 4\nf 1 5 7\nf 1 7 3\nf 2 4 8\nf 2 8 6\n";

// A mesh entry: the file relative to the scene, its box centred on `center`, its longest side
// `size` world units; the colour it names; blended over the clay before it.
TEST(SceneMesh, PlacedScaledAndBlended) {
  test::TempDir dir;
  std::filesystem::create_directories(dir / "meshes");
  test::write_text(dir / "meshes/cube.obj", kCubeObj);
  test::write_text(dir / "scene.json", R"({"grid": {"size": [24, 20, 20], "cell": 0.5},
    "clay": [{"shape": "box", "min": [0, 0, 0], "max": [12, 10, 1]},
             {"shape": "mesh", "file": "meshes/cube.obj", "center": [5, 5, 5], "size": 4, "colour": [0.1, 0.2, 0.9]}]})");
  Result<Scene> r = load_scene(dir / "scene.json");
  ASSERT_TRUE(std::holds_alternative<Scene>(r)) << std::get<InputError>(r).text();
  const Scene& scene = std::get<Scene>(r);
  ASSERT_EQ(scene.clay.size(), 2u);
  ASSERT_TRUE(scene.clay[1].field);
  EXPECT_FALSE(scene.clay[1].document);
  State s = build_state(scene);
  // the cube spans world 3…7 on every axis: cells 6…13 full, with the entry's colour
  for (int k = 0; k < 20; ++k)
    for (int j = 0; j < 20; ++j)
      for (int i = 0; i < 24; ++i) {
        const std::size_t c = s.grid.index(i, j, k);
        const bool cube = i >= 6 && i < 14 && j >= 6 && j < 14 && k >= 6 && k < 14;
        const bool base = k < 2;
        ASSERT_EQ(s.density[c], cube || base ? 1.0f : 0.0f) << i << "," << j << "," << k;
        if (cube) {
          ASSERT_EQ(s.props[kColour + 2][c], 0.9f);
        }
        if (base) {
          ASSERT_EQ(s.props[kColour][c], kClayColour[0]);
        }
      }
  EXPECT_EQ(s.initial_mass, 8 * 8 * 8 + 24 * 20 * 2);
  EXPECT_EQ(s.step, 0);

  // without center and size: the grid's centre, the mesh's own units
  test::write_text(dir / "plain.json", R"({"grid": {"size": [10, 10, 10]}, "clay": [{"shape": "mesh", "file": "meshes/cube.obj"}]})");
  Result<Scene> plain = load_scene(dir / "plain.json");
  ASSERT_TRUE(std::holds_alternative<Scene>(plain)) << std::get<InputError>(plain).text();
  EXPECT_EQ(build_state(std::get<Scene>(plain)).initial_mass, 8.0);
}

// A document entry: a scene without a grid, params, channels or tools takes the document's;
// alone, it continues the document exactly; with more clay, the accounting starts again at
// the document's step.
TEST(SceneDocument, TakesGridChannelsParamsAndTools) {
  test::TempDir dir;
  Scene made = parse_ok(R"({"grid": {"size": [12, 10, 8], "cell": 0.5}, "params": {"tension": 0.5},
    "channels": [{"name": "temperature", "default": 0.25}],
    "clay": [{"shape": "sphere", "center": [3, 2.5, 2], "radius": 1.5, "channels": {"temperature": 0.75}}],
    "tools": [{"name": "finger", "shape": "sphere", "radius": 0.5, "path": [{"step": 0, "pos": [3, 2.5, 4]}]}]})");
  State saved = build_state(made);
  saved.step = 9;
  saved.added = 0.5;
  ASSERT_EQ(save_document(saved, dir / "piece.vdb", DocumentExtras{made.params, made.tools, {}}), "");

  test::write_text(dir / "continue.json", R"({"clay": [{"shape": "document", "file": "piece.vdb"}], "steps": 4})");
  Result<Scene> r = load_scene(dir / "continue.json");
  ASSERT_TRUE(std::holds_alternative<Scene>(r)) << std::get<InputError>(r).text();
  const Scene& scene = std::get<Scene>(r);
  EXPECT_EQ(scene.grid.size, glm::ivec3(12, 10, 8));
  EXPECT_EQ(scene.grid.cell, 0.5);
  EXPECT_EQ(scene.params.tension, 0.5);
  ASSERT_EQ(scene.extra_channels.size(), 1u);
  EXPECT_EQ(scene.extra_channels[0].name, "temperature");
  ASSERT_EQ(scene.tools.size(), 1u);
  EXPECT_EQ(scene.tools[0].name, "finger");
  EXPECT_EQ(scene.steps, 4);
  State s = build_state(scene);
  EXPECT_EQ(s.step, 9);
  EXPECT_EQ(s.added, 0.5);
  EXPECT_EQ(s.initial_mass, saved.initial_mass);
  EXPECT_EQ(s.density, saved.density);
  EXPECT_EQ(s.props, saved.props);

  // a .vdb given as the scene reads the same
  Result<Scene> direct = load_scene(dir / "piece.vdb");
  ASSERT_TRUE(std::holds_alternative<Scene>(direct)) << std::get<InputError>(direct).text();
  EXPECT_EQ(build_state(std::get<Scene>(direct)).density, saved.density);
  EXPECT_EQ(std::get<InputError>(load_scene(dir / "none.vdb")).text(), dir / "none.vdb" + ": no such file");

  // with more clay: blended, accounting from the result, the document's step; scene fields win
  test::write_text(dir / "more.json", R"({"params": {"tension": 0.25}, "clay": [{"shape": "document", "file": "piece.vdb"},
    {"shape": "box", "min": [0, 0, 0], "max": [6, 5, 0.5], "channels": {"temperature": 1}}]})");
  Result<Scene> more = load_scene(dir / "more.json");
  ASSERT_TRUE(std::holds_alternative<Scene>(more)) << std::get<InputError>(more).text();
  EXPECT_EQ(std::get<Scene>(more).params.tension, 0.25);
  State m = build_state(std::get<Scene>(more));
  EXPECT_EQ(m.step, 9);
  EXPECT_EQ(m.added, 0.0);
  EXPECT_EQ(m.initial_mass, total_mass(m));
  EXPECT_NEAR(m.initial_mass, total_mass(saved) + 12 * 10, 1e-3);
  const std::size_t floor_cell = m.grid.index(5, 5, 0);
  EXPECT_EQ(m.props[4][floor_cell], 1.0f);
  const std::size_t ball = m.grid.index(6, 5, 4);
  EXPECT_EQ(m.props[4][ball], saved.props[4][ball]);

  // a grid that differs from the document's, a channel the scene does not declare
  test::write_text(dir / "grid.json", R"({"grid": {"size": [12, 10, 9], "cell": 0.5}, "clay": [{"shape": "document", "file": "piece.vdb"}]})");
  Result<Scene> bad = load_scene(dir / "grid.json");
  ASSERT_TRUE(std::holds_alternative<InputError>(bad));
  EXPECT_EQ(std::get<InputError>(bad).where, "clay[0].file");
  EXPECT_NE(std::get<InputError>(bad).message.find("the document has a 12×10×8 grid of cell 0.5, the scene a 12×10×9 grid"), std::string::npos)
      << std::get<InputError>(bad).text();
  test::write_text(dir / "channels.json", R"({"channels": [], "clay": [{"shape": "document", "file": "piece.vdb"}]})");
  bad = load_scene(dir / "channels.json");
  ASSERT_TRUE(std::holds_alternative<InputError>(bad));
  EXPECT_NE(std::get<InputError>(bad).message.find("the document's channel 'temperature' (1 components) is not declared"), std::string::npos)
      << std::get<InputError>(bad).text();
}

}  // namespace
}  // namespace vclay
