// The sculpting session's editing features without a window (app/sculpt.h, app/edit_ops.h,
// app/history.h): Twist, Pin, Wet / Dry, Smooth, symmetry, block-level undo, copy / paste,
// resample, new piece, the turntable, and continuous fast strokes. Grids ≤ 48³.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "app/clay_file.h"
#include "app/sculpt.h"
#include "app_input.h"
#include "support.h"
#include "vclay/measure.h"
#include "vclay/scene.h"
#include "vclay/surface.h"

namespace vclay {
namespace {

using app::Command;
using app::Sculpt;
using app::ToolKind;

constexpr double kPi = 3.14159265358979323846;

Scene default_scene() {
  Result<Scene> sc = parse_scene(app::default_scene_json(), "default");
  EXPECT_TRUE(std::holds_alternative<Scene>(sc));
  return std::get<Scene>(sc);
}

Sculpt default_sculpt(State* start = nullptr) {
  const Scene scene = default_scene();
  State s = build_state(scene);
  if (start) *start = s;
  return Sculpt(std::move(s), scene.params, scene.tools);
}

// A smaller piece for the tests that step a lot: 32×32×30, the base's top at z = 6, a ball of
// radius 7 centred at (16, 16, 13).
constexpr double kC = 16, kZ = 13, kR = 7, kTop = kZ + kR;
Scene small_scene() {
  Result<Scene> sc = parse_scene(app::new_piece_json({{32, 32, 30}, 1.0, true}), "small");
  EXPECT_TRUE(std::holds_alternative<Scene>(sc));
  return std::get<Scene>(sc);
}
Sculpt small_sculpt() {
  const Scene scene = small_scene();
  return Sculpt(build_state(scene), scene.params, scene.tools);
}

// Every grid bit for bit (density and each property component), and the accounting.
bool same_grids(const State& a, const State& b) {
  if (a.grid.size != b.grid.size || a.density.size() != b.density.size() || a.props.size() != b.props.size()) return false;
  if (std::memcmp(a.density.data(), b.density.data(), a.density.size() * sizeof(float)) != 0) return false;
  for (std::size_t p = 0; p < a.props.size(); ++p)
    if (std::memcmp(a.props[p].data(), b.props[p].data(), a.props[p].size() * sizeof(float)) != 0) return false;
  return a.step == b.step && a.added == b.added && a.removed == b.removed && a.initial_mass == b.initial_mass;
}

std::size_t grid_bytes(const State& s) { return s.density.size() * sizeof(float) * (1 + s.props.size()); }

Command cmd(Command::Type t, const app::Ray& ray = {}, app::ToolSettings settings = {}) {
  Command c;
  c.type = t;
  c.ray = ray;
  c.view = ray.dir;
  c.settings = settings;
  return c;
}

app::Ray down_at(double x, double y) { return {{x, y, 60.0}, {0, 0, -1}}; }

app::ToolSettings tool(ToolKind k, double size = 5.0, double strength = 0.5) {
  app::ToolSettings t;
  t.kind = k;
  t.size = size;
  t.strength = strength;
  return t;
}

void settle(Sculpt& s, int limit = 200) {
  for (int i = 0; i < limit && s.busy(); ++i) s.step();
}

// Runs steps until the engine reports the clay at rest (or `limit` steps).
void rest(Sculpt& s, int limit = 400) {
  for (int i = 0; i < limit; ++i) {
    s.step();
    if (s.engine().last().at_rest) return;
  }
}

// ---- Twist ----


TEST(AppEditTwist, TurnsTheGrabbedClayAboutTheSurfaceNormal) {
  const Scene scene = small_scene();
  State st = build_state(scene);
  test::paint_halves_x(st, kC);  // a stripe pattern: red on x > 16, green elsewhere
  Sculpt s(st, scene.params, scene.tools);
  const int top_k = int(kTop) - 2;
  const double before = test::stripe_angle_z(s.state(), top_k, kC, kC);
  // A twist tool on the top of the ball seen from above; the wheel turns it by 4 notches (60°).
  s.apply(cmd(Command::Begin, down_at(kC, kC), tool(ToolKind::Twist, 5)));
  ASSERT_TRUE(s.stroking());
  Command t;
  t.type = Command::Twist;
  t.angle = 60;
  s.apply(t);
  for (int i = 0; i < 10; ++i) s.step();
  s.apply(cmd(Command::End));
  settle(s, 5);
  const double top = test::stripe_angle_z(s.state(), top_k, kC, kC), low = test::stripe_angle_z(s.state(), 6, kC, kC);
  const double base0 = test::stripe_boundary_angle_z(st, 6), base = test::stripe_boundary_angle_z(s.state(), 6),
               above = test::stripe_boundary_angle_z(s.state(), 7);
  std::printf("twist 60°: stripe angle at z=%d %.1f° → %.1f°, at z=6 (on the base) %.1f°; the colours' boundary at z=6 %.1f° → %.1f°, at z=7 %.1f°\n",
              top_k, before, top, low, base0, base, above);
  EXPECT_NEAR(before, 0.0, 1.0);
  EXPECT_NEAR(base0, 0.0, 1e-9);
  // Counter-clockwise seen from above: +z. The top turns with the tool, the base holds the
  // bottom: its stripe's boundary stays where it was painted. (z = 6 is the slice of the ball
  // on the base, a patch of about twenty cells: the colour dipole of stripe_angle_z turns there
  // with the patch's outline, by 21.6° where the boundary itself turned 8.9° (session 23; the
  // dipole read 7.2° with the superbee transport), so the boundary is what is measured.)
  EXPECT_GT(top - before, 40.0);
  EXPECT_LT(std::abs(base), 0.3 * (top - before));
  EXPECT_LT(std::abs(above), 0.3 * (top - before));
  EXPECT_NEAR(total_mass(s.state()), total_mass(st), 1e-5 * total_mass(st));
}

// A Twist released before it has turned as far as it was asked goes on turning to the end, as a
// released Grab goes on along the cursor's path: the clay is the same, bit for bit, as when the
// button is held until the turn is done (so what a stroke does does not depend on the step rate).
TEST(AppEditTwist, AReleasedTwistFinishesItsTurn) {
  const Scene scene = small_scene();
  auto run = [&](bool hold) {
    Sculpt s(build_state(scene), scene.params, scene.tools);
    s.apply(cmd(Command::Begin, down_at(kC, kC), tool(ToolKind::Twist, 5)));
    Command t;
    t.type = Command::Twist;
    t.angle = 60;
    s.apply(t);
    int steps = 0;
    if (hold)
      for (; steps < 10; ++steps) s.step();
    s.apply(cmd(Command::End));
    for (; s.stroking() && steps < 100; ++steps) s.step();
    EXPECT_FALSE(s.stroking());
    settle(s, 5);
    return std::make_pair(steps, s.state().density);
  };
  const auto [held_steps, held] = run(true);
  const auto [released_steps, released] = run(false);
  std::printf("twist of 60°: held, the stroke ends after %d steps; released at once, after %d\n", held_steps,
              released_steps);
  EXPECT_EQ(released_steps, 10);  // 6° a step
  EXPECT_TRUE(held == released);
}

// Twist as a knob (issue 16, item 5): a bar standing on the base, striped red and green across
// x, seen from above; the Twist tool pressed on its top and the cursor taken around the pressed
// point by a quarter turn counter-clockwise: the stripe at the top turns by about 90° (the
// same way), the bar's foot on the base hardly at all, and in between by less as it goes down.
TEST(AppEditTwist, AKnobDragTurnsAStripedBarAQuarterTurn) {
  nlohmann::json j = nlohmann::json::parse(app::new_piece_json({{32, 32, 30}, 1.0, false}));
  j["clay"] = nlohmann::json::array({{{"shape", "box"}, {"min", {12, 12, 6}}, {"max", {20, 20, 24}}}});
  Result<Scene> sc = parse_scene(j.dump(), "bar");
  ASSERT_TRUE(std::holds_alternative<Scene>(sc));
  const Scene& scene = std::get<Scene>(sc);
  State st = build_state(scene);
  test::paint_halves_x(st, kC);
  Sculpt s(st, scene.params, scene.tools);
  const double W = 800, H = 600;
  app::Controller ctl;
  ctl.camera.target = {kC, kC, 15};
  ctl.camera.pitch = 89;
  ctl.camera.distance = 70;
  ctl.settings.kind = ToolKind::Twist;
  ctl.settings.size = 4;
  auto send = [&](const Command& c) { s.apply(c); };
  const glm::dvec4 clip = glm::dmat4(ctl.camera.projection(W / H)) * glm::dmat4(ctl.camera.view()) * glm::dvec4(kC, kC, 24, 1);
  const double cx = (clip.x / clip.w + 1) * 0.5 * W, cy = (1 - clip.y / clip.w) * 0.5 * H;
  test::press_at(ctl, cx, cy, W, H, send);
  ASSERT_TRUE(s.stroking());
  app::InputEvent e;
  e.code = app::button::Left;
  const std::vector<int> levels = {22, 18, 14, 10, 7};
  std::vector<double> before;
  for (int k : levels) before.push_back(test::stripe_angle_z(s.state(), k, kC, kC));
  // Out to 60 px right of the pressed point, then a quarter turn counter-clockwise on the screen.
  e.type = app::InputEvent::Move;
  for (int i = 0; i <= 30; ++i) {
    const double a = i <= 3 ? 0.0 : (i - 3) * (kPi / 2) / 27.0, rad = i <= 3 ? 20.0 * i : 60.0;
    e.x = cx + rad * std::cos(a);
    e.y = cy - rad * std::sin(a);
    ctl.handle(e, W, H, send);
    s.step();
  }
  for (int i = 0; i < 10; ++i) s.step();  // what is still to turn (6° a step at most)
  e.type = app::InputEvent::Button;
  e.action = 0;
  ctl.handle(e, W, H, send);
  settle(s, 10);
  std::printf("knob twist of 90°: stripe turned");
  std::vector<double> turned;
  for (std::size_t l = 0; l < levels.size(); ++l) {
    turned.push_back(std::remainder(test::stripe_angle_z(s.state(), levels[l], kC, kC) - before[l], 360.0));
    std::printf(" %.1f° at z = %d%s", turned.back(), levels[l], l + 1 < levels.size() ? "," : "\n");
  }
  EXPECT_NEAR(turned.front(), 90.0, 25.0);  // the top turns with the tool
  EXPECT_LT(std::abs(turned.back()), 0.25 * turned.front());  // the foot is held by the base
  for (std::size_t l = 1; l < turned.size(); ++l) EXPECT_LE(turned[l], turned[l - 1] + 3.0);  // less as it goes down
  EXPECT_NEAR(total_mass(s.state()), total_mass(st), 1e-5 * total_mass(st));
}

// The controller: the wheel turns a held Twist tool, Ctrl+drag does too; without a tool the wheel zooms.
TEST(AppEditTwist, WheelAndCtrlDragSendTwist) {
  app::Controller ctl;
  ctl.settings.kind = ToolKind::Twist;
  std::vector<Command> got;
  auto send = [&](const Command& c) { got.push_back(c); };
  app::InputEvent e;
  e.type = app::InputEvent::Button;
  e.code = app::button::Left;
  e.action = 1;
  e.x = 100;
  ctl.handle(e, 800, 600, send);
  e.type = app::InputEvent::Wheel;
  e.y = 2;
  ctl.handle(e, 800, 600, send);
  ASSERT_EQ(got.back().type, Command::Twist);
  EXPECT_EQ(got.back().angle, 30.0);
  e.type = app::InputEvent::Button;
  e.action = 0;
  ctl.handle(e, 800, 600, send);
  e.action = 1;
  e.mods = app::mods::Ctrl;
  ctl.handle(e, 800, 600, send);
  e.type = app::InputEvent::Move;
  e.x = 140;
  ctl.handle(e, 800, 600, send);
  ASSERT_EQ(got.back().type, Command::Twist);
  EXPECT_EQ(got.back().angle, -20.0);
}

// ---- Pin ----

TEST(AppEditPin, HoldsItsClayWhileGrabDragsElsewhere) {
  // The same Grab drag on the right of the ball, with and without a pin on its left.
  auto run = [](bool pinned, std::vector<Tool>* pins) {
    Sculpt s = small_sculpt();
    if (pinned) {
      s.apply(cmd(Command::Begin, {{-30, kC, kZ + 1}, {1, 0, 0}}, tool(ToolKind::Pin, 3)));
      s.apply(cmd(Command::End));
      EXPECT_EQ(s.pin_count(), 1u);
      settle(s);
    }
    const State before = s.state();
    s.apply(cmd(Command::Begin, {{80, kC, kZ + 1}, {-1, 0, 0}}, tool(ToolKind::Grab, 4)));
    EXPECT_TRUE(s.stroking());
    for (int i = 1; i <= 8; ++i) {
      s.apply(cmd(Command::Move, {{80, kC + i, kZ + 1}, {-1, 0, 0}}));
      s.step();
    }
    s.apply(cmd(Command::End));
    settle(s, 30);
    if (pins)
      for (const Tool& t : s.fixed_tools())
        if (Sculpt::is_pin(t)) pins->push_back(t);
    return std::make_pair(before, s.state());
  };
  std::vector<Tool> pins;
  const auto [b1, a1] = run(true, &pins);
  const auto [b0, a0] = run(false, nullptr);
  ASSERT_EQ(pins.size(), 1u);
  // The clay near the pin (within 3 cells of its surface): how far its centre of mass moved,
  // and the largest change of ρ there.
  auto near_pin = [&](const State& before, const State& after) {
    glm::dvec3 c0(0.0), c1(0.0);
    double m0 = 0, m1 = 0, drho = 0;
    for (int k = 0; k < before.grid.size.z; ++k)
      for (int j = 0; j < before.grid.size.y; ++j)
        for (int i = 0; i < before.grid.size.x; ++i) {
          const glm::dvec3 x = before.grid.centre(i, j, k);
          if (tool_sdf(pins[0], pins[0].path.front().pose, x) > 3.0) continue;
          const std::size_t c = before.grid.index(i, j, k);
          c0 += double(before.density[c]) * x;
          m0 += before.density[c];
          c1 += double(after.density[c]) * x;
          m1 += after.density[c];
          drho = std::max(drho, double(std::abs(after.density[c] - before.density[c])));
        }
    return std::make_pair(glm::length(c1 / m1 - c0 / m0), drho);
  };
  const auto [held, held_drho] = near_pin(b1, a1);
  const auto [free, free_drho] = near_pin(b0, a0);
  std::printf("pin: the clay within 3 cells of the pin moved %.3f cells, max |Δρ| %.3f (without the pin: %.3f, %.3f)\n", held,
              held_drho, free, free_drho);
  EXPECT_LT(held, 0.2);
  EXPECT_GT(free, 5 * held);
  // The drag moved clay elsewhere.
  EXPECT_NE(a1.density, b1.density);
}

TEST(AppEditPin, SelectMoveTogetherDeleteUndo) {
  Sculpt s = small_sculpt();
  const app::ToolSettings pin = tool(ToolKind::Pin, 3);
  s.apply(cmd(Command::Begin, {{-30, kC, kZ + 1}, {1, 0, 0}}, pin));
  s.apply(cmd(Command::End));
  settle(s);
  s.apply(cmd(Command::Begin, {{80, kC, kZ + 1}, {-1, 0, 0}}, pin));
  s.apply(cmd(Command::End));
  settle(s);
  ASSERT_EQ(s.pin_count(), 2u);
  const std::vector<Tool> start = s.fixed_tools();
  std::vector<std::size_t> ids;
  for (std::size_t i = 0; i < start.size(); ++i)
    if (Sculpt::is_pin(start[i])) ids.push_back(i);
  // The second pin is selected (the newest); Shift-click on the first adds it.
  EXPECT_TRUE(s.selected(ids[1]));
  EXPECT_FALSE(s.selected(ids[0]));
  const glm::dvec3 p0 = start[ids[0]].path.front().pose.pos, p1 = start[ids[1]].path.front().pose.pos;
  Command c = cmd(Command::Begin, {{p0.x, p0.y - 40, p0.z}, {0, 1, 0}}, pin);
  c.mods = app::mods::Shift;
  s.apply(c);
  EXPECT_TRUE(s.selected(ids[0]));
  EXPECT_TRUE(s.selected(ids[1]));
  // Drag both up by 4 (the plane faces the view, −y … +y: motion in x and z).
  for (int i = 1; i <= 4; ++i) {
    s.apply(cmd(Command::Move, {{p0.x, p0.y - 40, p0.z + i}, {0, 1, 0}}));
    s.step();
  }
  s.apply(cmd(Command::End));
  settle(s);
  const glm::dvec3 q0 = s.fixed_tools()[ids[0]].path.front().pose.pos, q1 = s.fixed_tools()[ids[1]].path.front().pose.pos;
  EXPECT_NEAR(q0.z - p0.z, 4.0, 1e-9);
  EXPECT_NEAR(q1.z - p1.z, 4.0, 1e-9);
  EXPECT_NEAR(q0.x, p0.x, 1e-9);
  // Delete removes both; undo brings them back where they were.
  const State moved = s.state();
  Command del;
  del.type = Command::DeletePins;
  s.apply(del);
  EXPECT_EQ(s.pin_count(), 0u);
  s.apply(cmd(Command::Undo));
  ASSERT_EQ(s.pin_count(), 2u);
  EXPECT_NEAR(s.fixed_tools()[ids[1]].path.front().pose.pos.z, q1.z, 1e-12);
  EXPECT_TRUE(same_grids(s.state(), moved));
  // Undo the move: the pins and the clay as before it.
  s.apply(cmd(Command::Undo));
  EXPECT_NEAR(s.fixed_tools()[ids[0]].path.front().pose.pos.z, p0.z, 1e-12);
}

// ---- Wet / Dry ----

TEST(AppEditWet, RaisesFluidityOnlyUnderTheToolDensityUnchanged) {
  Sculpt s = small_sculpt();
  rest(s);
  ASSERT_TRUE(s.engine().last().at_rest);
  const State before = s.state();
  // A brush acts along its stroke: rub back and forth over the top (±2 cells, three times).
  auto rub = [&](ToolKind kind) {
    s.apply(cmd(Command::Begin, down_at(kC - 2, kC), tool(kind, 3, 0.8)));
    for (int pass = 0; pass < 3; ++pass)
      for (int i = 1; i <= 8; ++i) {
        s.apply(cmd(Command::Move, down_at(kC + (pass % 2 == 0 ? -2 + 0.5 * i : 2 - 0.5 * i), kC)));
        s.step();
      }
    // Holding still adds nothing more.
    const std::vector<float> held = s.state().props[kFluidity];
    for (int i = 0; i < 10; ++i) s.step();
    EXPECT_EQ(s.state().props[kFluidity], held);
    s.apply(cmd(Command::End));
    settle(s);
  };
  rub(ToolKind::Wet);
  const State& a = s.state();
  double max_under = 0, max_far = 0, drho = 0;
  for (std::size_t c = 0; c < a.grid.cells(); ++c) drho = std::max(drho, double(std::abs(a.density[c] - before.density[c])));
  for (int k = 0; k < a.grid.size.z; ++k)
    for (int j = 0; j < a.grid.size.y; ++j)
      for (int i = 0; i < a.grid.size.x; ++i) {
        const std::size_t c = a.grid.index(i, j, k);
        if (a.density[c] <= 0.0f) continue;
        const double d = glm::length(a.grid.centre(i, j, k) - glm::dvec3(kC, kC, kTop));
        const double f = a.props[kFluidity][c];
        if (d < 3) max_under = std::max(max_under, f);
        if (d > 7) max_far = std::max(max_far, f);  // the stroke (±2) and the brush's radius (3) beside
      }
  std::printf("wet: fluidity under the tool %.3f, beyond it %.3g, max |Δρ| %.3g\n", max_under, max_far, drho);
  EXPECT_GT(max_under, 0.5);
  EXPECT_EQ(max_far, 0.0);
  EXPECT_EQ(drho, 0.0);
  // Dry brings it back down.
  rub(ToolKind::Dry);
  double after_dry = 0;
  for (std::size_t c = 0; c < a.grid.cells(); ++c)
    if (s.state().density[c] > 0) after_dry = std::max(after_dry, double(s.state().props[kFluidity][c]));
  EXPECT_LT(after_dry, 0.5 * max_under);
}

// ---- Smooth ----

// Standard deviation of the ½-crossing radius from the ball's centre over directions within
// 35° of straight up.
double top_roughness(const State& s) {
  const glm::dvec3 c(kC, kC, kZ);
  std::vector<double> r;
  for (int a = 0; a < 24; ++a)
    for (int b = 1; b <= 6; ++b) {
      const double th = b * 35.0 / 6 * kPi / 180, ph = a * 2 * kPi / 24;
      const glm::dvec3 d(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
      double last = 1;
      for (double t = 0; t < 20; t += 0.05) {
        const double v = sample_density(s, c + t * d);
        if (last >= 0.5 && v < 0.5) {
          r.push_back(t);
          break;
        }
        last = v;
      }
    }
  double m = 0, v = 0;
  for (double x : r) m += x;
  m /= r.size();
  for (double x : r) v += (x - m) * (x - m);
  return std::sqrt(v / r.size());
}

TEST(AppEditSmooth, EvensTheSurfaceConservesMass) {
  const Scene scene = small_scene();
  auto bumpy = [&] {
    State st = build_state(scene);
    // Bumps: small balls of clay added on the top of the ball at random places.
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int n = 0; n < 25; ++n) {
      glm::dvec3 d(u(rng) * 0.5, u(rng) * 0.5, 1.0);
      d = glm::normalize(d);
      Tool b;
      b.shape.radius = 1.4;
      b.action = Action::Add;
      b.path = {Key{0, {glm::dvec3(kC, kC, kZ) + kR * d, {}}}};
      blend_shape(st, b, {});
    }
    reset_accounting(st);
    return st;
  };
  // Issue 14's roughness (degrees) of the surface's top cap, z > kZ + 3, where the stroke went.
  auto cap_roughness = [](const State& st) {
    const SurfaceMesh m = extract_surface(st);
    SurfaceMesh cap = m;
    cap.indices.clear();
    for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
      bool in = true;
      for (int c = 0; c < 3; ++c) in &= m.positions[m.indices[t + c]].z > kZ + 3;
      if (in) cap.indices.insert(cap.indices.end(), {m.indices[t], m.indices[t + 1], m.indices[t + 2]});
    }
    return roughness(cap);
  };
  std::vector<float> ends[2];
  double cap_before[2] = {0, 0}, cap_after[2] = {0, 0};
  auto run = [&](bool smooth) {
    Sculpt s(bumpy(), scene.params, scene.tools);
    cap_before[smooth] = cap_roughness(s.state());
    const double mass0 = total_mass(s.state()), rough0 = top_roughness(s.state());
    if (smooth) {
      s.apply(cmd(Command::Begin, down_at(kC, kC), tool(ToolKind::Smooth, 6, 1.0)));
      for (int i = 0; i < 20; ++i) {
        s.apply(cmd(Command::Move, down_at(kC + 2 * std::cos(i * 0.7), kC + 2 * std::sin(i * 0.7))));
        s.step();
      }
      s.apply(cmd(Command::End));
    } else {
      for (int i = 0; i < 20; ++i) s.step();
    }
    settle(s, 30);
    cap_after[smooth] = cap_roughness(s.state());
    ends[smooth] = s.state().density;
    return std::make_tuple(rough0, top_roughness(s.state()), mass0, total_mass(s.state()));
  };
  const auto [r0, r1, m0, m1] = run(true);
  const auto [c0, c1, cm0, cm1] = run(false);
  std::printf("smooth: roughness %.3f → %.3f cells (the engine alone: %.3f → %.3f); mass %.6f → %.6f\n", r0, r1, c0, c1, m0, m1);
  EXPECT_LT(r1, 0.6 * r0);
  EXPECT_LT(r1, 0.8 * c1);
  EXPECT_NEAR(m1, m0, 1e-5 * m0);
  // Issue 14's measure on the cap: Smooth lowers it where it went; below the ball's equator,
  // far from the stroke (its dabs within 2 cells of the axis, radius 6), the clay ends as the
  // engine alone leaves it.
  const State& any = build_state(scene);
  double far = 0;
  for (int k = 0; k < int(kZ) - 2; ++k)
    for (int jj = 0; jj < any.grid.size.y; ++jj)
      for (int i = 0; i < any.grid.size.x; ++i) {
        const std::size_t c = any.grid.index(i, jj, k);
        far = std::max(far, double(std::abs(ends[1][c] - ends[0][c])));
      }
  std::printf("smooth: cap roughness %.2f° → %.2f° (the engine alone %.2f° → %.2f°); below the equator |Δρ| ≤ %.3g\n",
              cap_before[1], cap_after[1], cap_before[0], cap_after[0], far);
  EXPECT_LT(cap_after[1], cap_before[1] - 1.0);
  EXPECT_LT(cap_after[1], cap_after[0] - 0.5);
  EXPECT_LT(far, 1e-3);
}

TEST(AppEditSmooth, OnePassConservesMassAndStaysInRange) {
  Scene scene = small_scene();
  State st = build_state(scene);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int k = 14; k < 24; ++k)
    for (int j = 10; j < 22; ++j)
      for (int i = 10; i < 22; ++i) st.density[st.grid.index(i, j, k)] = u(rng) < 0.5f ? 0.0f : u(rng);
  const double m0 = total_mass(st);
  const std::vector<double> pm0 = property_mass(st);
  Tool region;
  region.shape.radius = 6;
  std::vector<std::uint8_t> blocks;
  const double moved = app::smooth_pass(st, region, {glm::dvec3(kC, kC, 19), {}}, 1.0, blocks);
  EXPECT_GT(moved, 1.0);
  EXPECT_NEAR(total_mass(st), m0, 1e-6 * m0);
  const std::vector<double> pm1 = property_mass(st);
  for (std::size_t p = 0; p < pm0.size(); ++p) EXPECT_NEAR(pm1[p], pm0[p], 1e-5 * std::max(1.0, pm0[p]));
  for (float r : st.density) {
    ASSERT_GE(r, 0.0f);
    ASSERT_LE(r, 1.0f);
  }
}

// ---- symmetry ----

TEST(AppEditSymmetry, ImagesMirrorMotionAsAPseudoVector) {
  app::Symmetry sym;
  sym.mirror[0] = true;
  const glm::dvec3 c(24, 24, 22);
  const auto images = app::symmetry_images(sym, c);
  ASSERT_EQ(images.size(), 1u);
  Tool t;
  t.shape.kind = ShapeKind::Box;
  t.shape.half = {3, 1, 2};
  t.path = {Key{0, {{30, 20, 25}, {10, 20, 30}}}, Key{1, {{31, 21, 26}, {10, 20, 40}}}};
  const Tool im = app::image_tool(images[0], t);
  // The image's motion is the mirror of the tool's: M·motion(M·x) for any point x.
  const RigidMotion m = motion_between(t.path[0].pose, t.path[1].pose), mi = motion_between(im.path[0].pose, im.path[1].pose);
  for (const glm::dvec3 x : {glm::dvec3(30, 20, 25), glm::dvec3(27, 23, 29), glm::dvec3(10, 5, 1)}) {
    const glm::dvec3 want = images[0].apply(m.apply(x)), got = mi.apply(images[0].apply(x));
    EXPECT_LT(glm::length(want - got), 1e-9);
  }
  // The image's shape is the mirror of the tool's: sdf(image, M x) = sdf(tool, x).
  for (const glm::dvec3 x : {glm::dvec3(31, 20, 25), glm::dvec3(29, 21, 27), glm::dvec3(33, 19, 24)})
    EXPECT_NEAR(tool_sdf(im, im.path[0].pose, images[0].apply(x)), tool_sdf(t, t.path[0].pose, x), 1e-9);
  // A rotation about z mirrored in x turns the other way (ω ↦ det(M)·M·ω = (ωx, −ωy, −ωz)).
  Tool spin;
  spin.path = {Key{0, {{30, 24, 22}, {0, 0, 0}}}, Key{1, {{30, 24, 22}, {0, 0, 10}}}};
  const Tool sp = app::image_tool(images[0], spin);
  EXPECT_LT(glm::length(sp.path[1].pose.rot - glm::dvec3(0, 0, -10)), 1e-9);
  // Radial: 4 copies about z are the identity and three images.
  app::Symmetry rad;
  rad.radial = 4;
  EXPECT_EQ(app::symmetry_images(rad, c).size(), 3u);
  sym.mirror[1] = true;
  sym.radial = 3;
  EXPECT_EQ(app::symmetry_images(sym, c).size(), 11u);  // 4 mirror combinations × 3 rotations − 1
}

// Mirror asymmetry of ρ about the grid's middle plane across axis a: the largest
// |ρ(x) − ρ(mirror x)|.
double mirror_error(const State& s, int a) {
  double e = 0;
  for (int k = 0; k < s.grid.size.z; ++k)
    for (int j = 0; j < s.grid.size.y; ++j)
      for (int i = 0; i < s.grid.size.x; ++i) {
        glm::ivec3 m{i, j, k};
        m[a] = s.grid.size[a] - 1 - m[a];
        e = std::max(e, double(std::abs(s.density[s.grid.index(i, j, k)] - s.density[s.grid.index(m.x, m.y, m.z)])));
      }
  return e;
}

// A stroke mirrored across x (seen from the front) or across y (seen from the side) leaves the
// clay mirrored bit for bit: every neighbour sum pairs each offset with its mirror image, and
// no rule breaks a tie by cell index (docs/architecture.md).
TEST(AppEditSymmetry, MirroredStrokeOnSymmetricPieceGivesSymmetricClay) {
  auto run = [](int axis, bool mirrored, ToolKind kind) {
    Sculpt s = small_sculpt();
    app::ToolSettings t = tool(kind, 3);
    t.symmetry.mirror[axis] = mirrored;
    // on the ball's left (x) or front (y) half, seen along the other axis; dragged up and
    // further out
    auto at = [&](double out, double up) -> glm::dvec3 {
      return axis == 0 ? glm::dvec3{kC - out, -40, kZ + up} : glm::dvec3{-40, kC - out, kZ + up};
    };
    const glm::dvec3 view = axis == 0 ? glm::dvec3{0, 1, 0} : glm::dvec3{1, 0, 0};
    s.apply(cmd(Command::Begin, {at(5, 2), view}, t));
    EXPECT_TRUE(s.stroking());
    EXPECT_EQ(s.stroke_images().size(), mirrored ? 2u : 1u);
    for (int i = 1; i <= 10; ++i) {
      s.apply(cmd(Command::Move, {at(5 + 0.5 * i, 2 + 0.5 * i), view}));
      s.step();
    }
    s.apply(cmd(Command::End));
    settle(s, 30);
    return mirror_error(s.state(), axis);
  };
  for (int axis = 0; axis < 2; ++axis) {
    const double start = mirror_error(small_sculpt().state(), axis);
    const double grab = run(axis, true, ToolKind::Grab), grab_one = run(axis, false, ToolKind::Grab);
    const double press = run(axis, true, ToolKind::Press), press_one = run(axis, false, ToolKind::Press);
    std::printf("mirror %c: max |ρ − mirror ρ| start %.3g; grab %.3g (without symmetry %.3g); press %.3g (without %.3g)\n",
                "xy"[axis], start, grab, grab_one, press, press_one);
    EXPECT_EQ(start, 0.0);
    EXPECT_EQ(grab, 0.0);
    EXPECT_EQ(press, 0.0);
    EXPECT_GT(grab_one, 0.3);
    EXPECT_GT(press_one, 0.3);
  }
}

// ---- undo ----

TEST(AppEditUndo, HundredTwentyEditsBitExactAndSmall) {
  Sculpt s = small_sculpt();
  rest(s);
  s.commit();
  const std::size_t depth0 = s.undo_depth(), bytes0 = s.undo_bytes();
  std::vector<State> snapshots{s.state()};
  std::size_t blocks_total = 0;
  for (int e = 0; e < 120; ++e) {
    // A short paint dab at a different place on the top each time, alternately Add.
    const double a = e * 0.61, r = 1.0 + (e % 4);
    app::ToolSettings t = tool(e % 3 == 2 ? ToolKind::Add : ToolKind::Paint, 2, 0.6);
    t.colour = {float(e % 7) / 7.0f, 0.3f, float(e % 4) / 4.0f};
    s.apply(cmd(Command::Begin, down_at(kC + r * std::cos(a), kC + r * std::sin(a)), t));
    ASSERT_TRUE(s.stroking()) << e;
    s.step();
    s.apply(cmd(Command::End));
    settle(s);
    s.commit();
    ASSERT_EQ(s.undo_depth(), depth0 + e + 1) << "edit " << e << " was not recorded";
    blocks_total += s.history().last()->blocks.size();
    snapshots.push_back(s.state());
  }
  const State& st = s.state();
  const std::size_t block_bytes = kBlock * kBlock * kBlock * sizeof(float) * (1 + st.props.size());
  const std::size_t bytes = s.undo_bytes() - bytes0;
  const double per_edit = double(bytes) / 120;
  std::printf("undo: 120 edits, %zu bytes (%.0f per edit, %.1f blocks per edit; the grid is %zu bytes, %zu blocks)\n", bytes,
              per_edit, double(blocks_total) / 120, grid_bytes(st), st.grid.block_count());
  // Memory follows the changed blocks, not the grid.
  EXPECT_LE(bytes, blocks_total * block_bytes + 120 * 1024);
  EXPECT_LT(per_edit, grid_bytes(st) / 10.0);
  // Undo all 120: every intermediate state comes back bit for bit.
  for (int e = 119; e >= 0; --e) {
    s.apply(cmd(Command::Undo));
    ASSERT_TRUE(same_grids(s.state(), snapshots[e])) << "after undoing edit " << e;
  }
  EXPECT_EQ(s.redo_depth(), 120u);
  for (int e = 0; e < 120; ++e) {
    s.apply(cmd(Command::Redo));
    ASSERT_TRUE(same_grids(s.state(), snapshots[e + 1])) << "after redoing edit " << e;
  }
  // A memory cap drops the oldest edits; the newest stay exact.
  s.set_undo_cap(std::size_t(40 * per_edit));
  EXPECT_LT(s.undo_depth(), 60u);
  EXPECT_GT(s.undo_depth(), 20u);
  const std::size_t left = s.undo_depth();
  for (std::size_t e = 0; e < left; ++e) s.apply(cmd(Command::Undo));
  EXPECT_TRUE(same_grids(s.state(), snapshots[120 - left]));
}

// Issue 16, item 8: "unsaved" clears when undo or redo returns to the saved state, and stays
// when the saved state can no longer be reached (a new edit after undoing past the save drops
// it with the redo list).
TEST(AppEditUndo, UndoBackToTheSavedStateClearsUnsaved) {
  Sculpt s = default_sculpt();
  std::string err;
  int at = 0;
  auto edit = [&] {  // a paste in a new place each time: one undo entry
    const std::size_t depth = s.undo_depth();
    ASSERT_TRUE(s.paste(s.copy({12, 12, 22}, {18, 18, 26}), {4 + 7 * at, 4, 32}, &err)) << err;
    ++at;
    s.commit();
    ASSERT_EQ(s.undo_depth(), depth + 1);
  };
  auto undo = [&] { s.apply(cmd(Command::Undo)); };
  auto redo = [&] { s.apply(cmd(Command::Redo)); };
  EXPECT_FALSE(s.dirty());
  edit();
  EXPECT_TRUE(s.dirty());
  s.mark_saved();
  EXPECT_FALSE(s.dirty());
  edit();
  EXPECT_TRUE(s.dirty());
  undo();
  EXPECT_FALSE(s.dirty()) << "undone back to the saved state";
  redo();
  EXPECT_TRUE(s.dirty());
  undo();
  undo();
  EXPECT_TRUE(s.dirty()) << "undone past the saved state";
  redo();
  EXPECT_FALSE(s.dirty()) << "redone back to the saved state";
  // a new edit from the saved state: undoing it returns there
  edit();
  undo();
  EXPECT_FALSE(s.dirty());
  // a new edit after undoing past the save: the saved state is gone from the history
  undo();
  edit();
  EXPECT_TRUE(s.dirty());
  undo();
  EXPECT_TRUE(s.dirty()) << "the saved state was dropped with the redo list";
}

TEST(AppEditUndo, ReplaceStateIsUndoable) {
  State start;
  Sculpt s = default_sculpt(&start);
  s.commit();
  State other = make_state(GridSpec{{16, 16, 16}, 1.0});
  other.density[other.grid.index(8, 8, 8)] = 1.0f;
  s.replace_state(other, "import");
  EXPECT_EQ(s.state().grid.size, glm::ivec3(16));
  s.apply(cmd(Command::Undo));
  EXPECT_TRUE(same_grids(s.state(), start));
  s.apply(cmd(Command::Redo));
  EXPECT_TRUE(same_grids(s.state(), other));
}

// An undo wakes only the blocks it swapped back (Engine::edited with them), not the whole
// clay: undoing a small dab on the settled ball wakes a few of its blocks.
TEST(AppEditUndo, UndoWakesOnlyTheBlocksItRestored) {
  Sculpt s = default_sculpt();
  s.apply(cmd(Command::Begin, down_at(24, 24), tool(ToolKind::Press, 2)));  // settle the fresh ball first
  s.apply(cmd(Command::End));
  rest(s, 600);
  ASSERT_TRUE(s.engine().last().at_rest);
  std::size_t clay_blocks = 0;
  for (std::uint8_t f : s.engine().occupied_blocks()) clay_blocks += f;
  s.apply(cmd(Command::Begin, down_at(30, 24), tool(ToolKind::Paint, 2)));
  s.step();
  s.apply(cmd(Command::End));
  settle(s);
  const State painted = s.state();
  s.apply(cmd(Command::Undo));
  ASSERT_FALSE(same_grids(s.state(), painted));
  // the undo names the blocks it restored; it does not wake the whole clay
  Sculpt woken(s.state(), s.params(), s.fixed_tools());  // a fresh engine: every block holding clay wakes
  s.step();
  woken.step();
  const int after_undo = s.engine().last().woken_blocks, all = woken.engine().last().woken_blocks;
  std::printf("undo of a dab: the next step woke %d blocks, %d when all wake (the clay holds %zu); %d and %d awake in layer 2\n",
              after_undo, all, clay_blocks, s.engine().last().active_blocks, woken.engine().last().active_blocks);
  EXPECT_EQ(std::size_t(all), clay_blocks);  // a fresh engine wakes every block holding clay
  EXPECT_GE(after_undo, 1);                  // the restored blocks
  EXPECT_LT(std::size_t(after_undo), clay_blocks / 4);
}

// ---- copy / paste ----

TEST(AppEditPaste, AddsCappedMassWithColoursAndUndoes) {
  const Scene scene = default_scene();
  State st = build_state(scene);
  for (std::size_t c = 0; c < st.grid.cells(); ++c) {
    st.props[kColour][c] = 0.1f;
    st.props[kFluidity][c] = 0.25f;
  }
  Sculpt s(st, scene.params, scene.tools);
  s.commit();
  const State before = s.state();
  // The top cap of the ball (z 22–29), pasted 10 cells higher: it overlaps the ball's top.
  const app::Clip clip = s.copy({12, 12, 22}, {36, 36, 30});
  ASSERT_EQ(clip.size, glm::ivec3(24, 24, 8));
  double clip_mass = 0, overlap_cap = 0;
  for (float r : clip.density) clip_mass += r;
  std::string err;
  ASSERT_TRUE(s.paste(clip, {12, 12, 26}, &err)) << err;
  const State& a = s.state();
  const double added = a.added - before.added;
  for (std::size_t c = 0; c < a.grid.cells(); ++c) overlap_cap = std::max(overlap_cap, double(a.density[c]));
  std::printf("paste: clip %.2f, added %.2f (the rest did not fit: capped at 1), mass %.2f → %.2f\n", clip_mass, added,
              total_mass(before), total_mass(a));
  EXPECT_GT(added, 0.5 * clip_mass);
  EXPECT_LT(added, clip_mass);  // the overlap with the ball's top was capped
  EXPECT_LE(overlap_cap, 1.0);
  EXPECT_NEAR(total_mass(a), total_mass(before) + added, 1e-6 * total_mass(a));
  EXPECT_NEAR(total_mass(a), a.initial_mass + a.added - a.removed, 1e-6 * total_mass(a));
  // Colour and wetness came with the clay.
  EXPECT_FLOAT_EQ(a.props[kColour][a.grid.index(24, 24, 36)], 0.1f);
  EXPECT_FLOAT_EQ(a.props[kFluidity][a.grid.index(24, 24, 36)], 0.25f);
  settle(s);
  EXPECT_NEAR(total_mass(s.state()), total_mass(before) + added, 1e-5 * total_mass(a));
  s.apply(cmd(Command::Undo));
  EXPECT_TRUE(same_grids(s.state(), before));
}

// ---- resample ----

TEST(AppEditResample, KeepsMassColourAndWetness) {
  const Scene scene = default_scene();
  State st = build_state(scene);
  for (int k = 0; k < st.grid.size.z; ++k)
    for (int j = 0; j < st.grid.size.y; ++j)
      for (int i = 0; i < st.grid.size.x; ++i) {
        const std::size_t c = st.grid.index(i, j, k);
        st.props[kColour][c] = i < 24 ? 1.0f : 0.0f;
        st.props[kFluidity][c] = k > 20 ? 0.5f : 0.0f;
      }
  auto volume_of = [](const State& s, int comp) {
    const std::vector<double> pm = property_mass(s);
    const double v = s.grid.cell * s.grid.cell * s.grid.cell;
    return (comp < 0 ? total_mass(s) : pm[comp]) * v;
  };
  for (double cell : {0.5, 2.0, 0.75}) {
    Sculpt s(st, scene.params, scene.tools);
    std::string err;
    ASSERT_TRUE(s.resample_to(cell, &err)) << err;
    const State& r = s.state();
    EXPECT_EQ(r.grid.cell, cell);
    EXPECT_EQ(r.grid.size.x, int(std::ceil(48 / cell - 1e-9)));
    const double m0 = volume_of(st, -1), m1 = volume_of(r, -1);
    const double c0 = volume_of(st, kColour), c1 = volume_of(r, kColour);
    const double f0 = volume_of(st, kFluidity), f1 = volume_of(r, kFluidity);
    std::printf("resample to cell %.2f (%dx%dx%d): clay volume %.4f → %.4f, red %.4f → %.4f, water %.4f → %.4f\n", cell,
                r.grid.size.x, r.grid.size.y, r.grid.size.z, m0, m1, c0, c1, f0, f1);
    EXPECT_NEAR(m1, m0, 1e-6 * m0);
    EXPECT_NEAR(c1, c0, 1e-5 * c0);
    EXPECT_NEAR(f1, f0, 1e-5 * f0);
    // The accounting is in cells of the new size.
    EXPECT_NEAR(total_mass(r), r.initial_mass + r.added - r.removed, 1e-5 * total_mass(r));
    s.apply(cmd(Command::Undo));
    EXPECT_TRUE(same_grids(s.state(), st));
  }
  // There and back (½ then 2) keeps ρ within the blur of one coarse cell.
  const State fine = app::resample(st, 0.5), back = app::resample(fine, 1.0);
  double worst = 0;
  for (std::size_t c = 0; c < st.grid.cells(); ++c) worst = std::max(worst, double(std::abs(back.density[c] - st.density[c])));
  EXPECT_LT(worst, 1e-5);  // halving is exact: every fine cell lies inside one coarse cell
}

// ---- progress and cancel (the window runs these as background jobs) ----

// Cancel part-way (when the progress passes one half) leaves the clay bit for bit, the history
// and the unsaved flag as they were; without a cancel the result equals the edit without
// progress, and the bar ends at 1.
TEST(AppEditCancel, ResampleAndPasteCancelLeaveTheStateExactly) {
  const Scene scene = default_scene();
  State st = build_state(scene);
  for (std::size_t c = 0; c < st.grid.cells(); ++c) st.props[kColour][c] = 0.3f;
  Sculpt s(st, scene.params, scene.tools);
  std::string err;
  ASSERT_TRUE(s.paste(s.copy({12, 12, 22}, {36, 36, 30}), {12, 12, 30}, &err)) << err;  // an edit to keep
  settle(s);
  const State before = s.state();
  const std::size_t undo = s.undo_depth(), redo = s.redo_depth();
  const bool dirty = s.dirty();
  const std::uint64_t edits = s.edits();
  auto cancel_at_half = [](app::Progress& p) {
    if (p.fraction.load() >= 0.5f) p.cancel = true;
  };
  auto unchanged = [&](const char* what) {
    EXPECT_TRUE(same_grids(s.state(), before)) << what;
    EXPECT_EQ(s.undo_depth(), undo) << what;
    EXPECT_EQ(s.redo_depth(), redo) << what;
    EXPECT_EQ(s.dirty(), dirty) << what;
    EXPECT_EQ(s.edits(), edits) << what;
  };
  // Resample to half cells (96×96×88), cancelled half-way.
  {
    app::Progress pr;
    pr.on_set = cancel_at_half;
    EXPECT_FALSE(s.resample_to(0.5, &err, &pr));
    EXPECT_EQ(err, "cancelled");
    EXPECT_GE(pr.fraction.load(), 0.5f);  // it had gone half-way
    EXPECT_LT(pr.fraction.load(), 1.0f);
    unchanged("resample");
  }
  // A paste of the whole grid's clay 4 cells higher, cancelled half-way.
  const app::Clip clip = s.copy({0, 0, 0}, s.state().grid.size);
  {
    app::Progress pr;
    pr.on_set = cancel_at_half;
    EXPECT_FALSE(s.paste(clip, {0, 0, 4}, &err, &pr));
    EXPECT_EQ(err, "cancelled");
    EXPECT_GE(pr.fraction.load(), 0.5f);
    unchanged("paste");
  }
  // A cancel before the start changes nothing either.
  {
    app::Progress pr;
    pr.cancel = true;
    EXPECT_FALSE(s.resample_to(2.0, &err, &pr));
    EXPECT_FALSE(s.paste(clip, {0, 0, 4}, &err, &pr));
    unchanged("cancelled at once");
  }
  // Not cancelled: the same as without progress.
  {
    app::Progress pr;
    Sculpt plain = s;
    ASSERT_TRUE(s.resample_to(0.5, &err, &pr)) << err;
    EXPECT_EQ(pr.fraction.load(), 1.0f);
    ASSERT_TRUE(plain.resample_to(0.5, &err)) << err;
    EXPECT_TRUE(same_grids(s.state(), plain.state()));
    EXPECT_EQ(s.undo_depth(), undo + 1);
    s.apply(cmd(Command::Undo));
    EXPECT_TRUE(same_grids(s.state(), before));
  }
  {
    app::Progress pr;
    Sculpt plain = s;
    ASSERT_TRUE(s.paste(clip, {0, 0, 4}, &err, &pr)) << err;
    ASSERT_TRUE(plain.paste(clip, {0, 0, 4}, &err)) << err;
    EXPECT_TRUE(same_grids(s.state(), plain.state()));
    EXPECT_GT(s.state().added, before.added);
  }
}

// ---- new piece ----

TEST(AppEditNewPiece, GridCellAndShape) {
  Sculpt s = default_sculpt();
  const State old = s.state();
  s.new_piece({{32, 40, 28}, 0.5, true});
  const State& a = s.state();
  EXPECT_EQ(a.grid.size, glm::ivec3(32, 40, 28));
  EXPECT_EQ(a.grid.cell, 0.5);
  ASSERT_EQ(s.fixed_tools().size(), 1u);
  EXPECT_EQ(s.fixed_tools()[0].name, "base");
  EXPECT_NEAR(s.turntable_axis().x, 8.0, 1e-12);
  const double r = 7;  // round(0.23 · 32) cells
  EXPECT_NEAR(total_mass(a), 4.0 / 3.0 * kPi * r * r * r, 0.03 * total_mass(a));
  s.new_piece({{24, 24, 24}, 1.0, false});
  EXPECT_EQ(total_mass(s.state()), 0.0);
  EXPECT_EQ(s.fixed_tools().size(), 1u);
  s.apply(cmd(Command::Undo));
  s.apply(cmd(Command::Undo));
  EXPECT_TRUE(same_grids(s.state(), old));
}

// ---- turntable ----

TEST(AppEditTurntable, QuarterTurnsArePermutationsOtherAnglesKeepMass) {
  const Scene scene = default_scene();
  State st = build_state(scene);
  for (int k = 0; k < st.grid.size.z; ++k)
    for (int j = 0; j < st.grid.size.y; ++j)
      for (int i = 0; i < st.grid.size.x; ++i) st.props[kColour][st.grid.index(i, j, k)] = i < 20 ? 1.0f : 0.0f;
  Sculpt s(st, scene.params, scene.tools);
  s.commit();
  ASSERT_NEAR(s.turntable_axis().x, 24.0, 1e-12);
  std::string err;
  ASSERT_TRUE(s.turn(90, &err)) << err;
  const State& a = s.state();
  // A quarter turn counter-clockwise: cell (i, j) goes to (47 − j, i).
  int wrong = 0;
  for (int k = 0; k < 44; ++k)
    for (int j = 0; j < 48; ++j)
      for (int i = 0; i < 48; ++i) {
        const std::size_t src = st.grid.index(i, j, k), dst = st.grid.index(47 - j, i, k);
        wrong += a.density[dst] != st.density[src] || a.props[kColour][dst] != st.props[kColour][src];
      }
  EXPECT_EQ(wrong, 0);
  EXPECT_FALSE(s.busy());  // exact: nothing to settle
  for (int t = 0; t < 3; ++t) ASSERT_TRUE(s.turn(90, &err));
  State four = s.state();
  four.step = st.step;
  EXPECT_TRUE(same_grids(four, st));
  // 30°: resampled, the mass kept; the red side turned by 30°.
  const double m0 = total_mass(s.state());
  const std::vector<double> pm0 = property_mass(s.state());
  const double ang0 = test::stripe_angle_z(s.state(), 17, 24, 24);
  ASSERT_TRUE(s.turn(30, &err));
  const double m1 = total_mass(s.state()), ang1 = test::stripe_angle_z(s.state(), 17, 24, 24);
  std::printf("turntable 30°: mass %.6f → %.6f, red %.4f → %.4f, stripe angle %.1f° → %.1f°\n", m0, m1, pm0[kColour],
              property_mass(s.state())[kColour], ang0, ang1);
  EXPECT_NEAR(m1, m0, 1e-6 * m0);
  EXPECT_NEAR(property_mass(s.state())[kColour], pm0[kColour], 1e-5 * pm0[kColour]);
  double turned = ang1 - ang0;
  if (turned < -180) turned += 360;
  EXPECT_NEAR(turned, 30.0, 2.0);
  settle(s);
  EXPECT_NEAR(total_mass(s.state()), m0, 1e-5 * m0);
  // Undo all five turns: the start, bit for bit.
  for (int t = 0; t < 5; ++t) s.apply(cmd(Command::Undo));
  EXPECT_TRUE(same_grids(s.state(), st));
}

TEST(AppEditTurntable, PinsTurnWithTheClayAndKeysSendTurns) {
  Sculpt s = default_sculpt();
  s.apply(cmd(Command::Begin, {{80, 24, 18}, {-1, 0, 0}}, tool(ToolKind::Pin, 3)));
  s.apply(cmd(Command::End));
  settle(s);
  const glm::dvec3 p = s.fixed_tools().back().path.front().pose.pos;
  std::string err;
  ASSERT_TRUE(s.turn(90, &err));
  const glm::dvec3 q = s.fixed_tools().back().path.front().pose.pos;
  EXPECT_NEAR(q.x, 24 - (p.y - 24), 1e-9);
  EXPECT_NEAR(q.y, 24 + (p.x - 24), 1e-9);
  app::Controller ctl;
  ctl.settings.turn_step = 45;
  std::vector<Command> got;
  app::InputEvent e;
  e.type = app::InputEvent::Key;
  e.action = 1;
  e.code = app::key::Period;
  ctl.handle(e, 800, 600, [&](const Command& c) { got.push_back(c); });
  e.code = app::key::Comma;
  ctl.handle(e, 800, 600, [&](const Command& c) { got.push_back(c); });
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].type, Command::Turn);
  EXPECT_EQ(got[0].angle, 45.0);
  EXPECT_EQ(got[1].angle, -45.0);
}

// A left drag on the turntable's rim (off the clay), through the controller and the camera the
// window frames the default piece with, turns the table by the angle the cursor swept about
// its axis when released: the clay equals Sculpt::turn by that angle bit for bit (88° snaps to
// an exact quarter turn), the pins turn with it, and undo gives the start back bit for bit.
TEST(AppEditTurntable, RimDragTurnsTheTableUndoable) {
  const double W = 1280, H = 800;
  State start;
  Sculpt s = default_sculpt(&start);
  s.apply(cmd(Command::Begin, {{80, 24, 18}, {-1, 0, 0}}, tool(ToolKind::Pin, 3)));  // a pin on the ball's +x side
  s.apply(cmd(Command::End));
  settle(s);
  const State pinned = s.state();
  const glm::dvec3 pin = s.fixed_tools().back().path.front().pose.pos;
  app::Controller ctl;
  {
    glm::dvec3 lo, hi;
    app::clay_bounds(start, lo, hi);
    ctl.camera.frame(lo, hi);
  }
  // The pixel of a point on the base's top (z = 6), 15 cells from the axis (24, 24), at angle a
  // (degrees) from the direction toward the eye.
  const glm::dvec3 eye = ctl.camera.eye();
  const double a0 = std::atan2(eye.y - 24, eye.x - 24);
  auto pixel = [&](double a) {
    const double r = a0 + a * kPi / 180.0;
    const glm::dvec4 p(24 + 15 * std::cos(r), 24 + 15 * std::sin(r), 6.0, 1.0);
    const glm::dvec4 clip = glm::dmat4(ctl.camera.projection(W / H)) * glm::dmat4(ctl.camera.view()) * p;
    return glm::dvec2((clip.x / clip.w + 1) * 0.5 * W, (1 - clip.y / clip.w) * 0.5 * H);
  };
  auto drag = [&](Sculpt& sc, double degrees, double* preview) {
    auto send = [&](const Command& c) { sc.apply(c); };
    app::InputEvent e;
    e.type = app::InputEvent::Button;
    e.code = app::button::Left;
    e.action = 1;
    const glm::dvec2 p0 = pixel(0);
    e.x = p0.x;
    e.y = p0.y;
    ctl.handle(e, W, H, send);
    EXPECT_FALSE(sc.stroking());  // not a Grab stroke: the table is in hand
    EXPECT_EQ(sc.turn_preview(), 0.0);
    for (int i = 1; i <= 12; ++i) {
      e.type = app::InputEvent::Move;
      const glm::dvec2 p = pixel(degrees * i / 12);
      e.x = p.x;
      e.y = p.y;
      ctl.handle(e, W, H, send);
    }
    ASSERT_TRUE(sc.turn_preview());
    *preview = *sc.turn_preview();
    EXPECT_TRUE(same_grids(sc.state(), pinned));  // nothing turns before the release
    e.type = app::InputEvent::Button;
    e.action = 0;
    ctl.handle(e, W, H, send);
    EXPECT_FALSE(sc.turn_preview());
  };
  double got = 0;
  drag(s, 40, &got);
  std::printf("rim drag: swept 40 deg, turned %.0f deg\n", got);
  EXPECT_NEAR(got, 40.0, 1.0);
  EXPECT_EQ(got, std::round(got));  // whole degrees
  Sculpt ref = default_sculpt();
  ref.apply(cmd(Command::Begin, {{80, 24, 18}, {-1, 0, 0}}, tool(ToolKind::Pin, 3)));
  ref.apply(cmd(Command::End));
  settle(ref);
  std::string err;
  ASSERT_TRUE(ref.turn(got, &err)) << err;
  EXPECT_TRUE(same_grids(s.state(), ref.state()));
  const glm::dvec3 turned = s.fixed_tools().back().path.front().pose.pos;
  const double rad = got * kPi / 180.0;
  EXPECT_NEAR(turned.x, 24 + std::cos(rad) * (pin.x - 24) - std::sin(rad) * (pin.y - 24), 1e-9);
  EXPECT_NEAR(turned.y, 24 + std::sin(rad) * (pin.x - 24) + std::cos(rad) * (pin.y - 24), 1e-9);
  s.apply(cmd(Command::Undo));
  EXPECT_TRUE(same_grids(s.state(), pinned));
  EXPECT_EQ(s.fixed_tools().back().path.front().pose.pos, pin);
  // Nearly a quarter turn snaps to it, an exact permutation of cells.
  drag(s, -88, &got);
  EXPECT_EQ(got, -90.0);
  Sculpt quarter(pinned, s.params(), {});
  ASSERT_TRUE(quarter.turn(-90, &err)) << err;
  EXPECT_TRUE(same_grids(s.state(), quarter.state()));
  s.apply(cmd(Command::Undo));
  EXPECT_TRUE(same_grids(s.state(), pinned));
  EXPECT_EQ(app::Sculpt::snap_turn(2.6), 0.0);
  EXPECT_EQ(app::Sculpt::snap_turn(3.4), 3.0);
  EXPECT_EQ(app::Sculpt::snap_turn(-268.0), -270.0);
  // A press on the clay is a stroke, not a turn.
  ctl.settings = tool(ToolKind::Grab);
  app::InputEvent e;
  e.type = app::InputEvent::Button;
  e.code = app::button::Left;
  e.action = 1;
  const glm::dvec4 c = glm::dmat4(ctl.camera.projection(W / H)) * glm::dmat4(ctl.camera.view()) * glm::dvec4(24, 24, 17, 1);
  e.x = (c.x / c.w + 1) * 0.5 * W;
  e.y = (1 - c.y / c.w) * 0.5 * H;
  ctl.handle(e, W, H, [&](const Command& cm) { s.apply(cm); });
  EXPECT_TRUE(s.stroking());
  EXPECT_FALSE(s.turn_preview());
}

// ---- a long step: the tool follows the cursor's path ----

// While a step runs the cursor goes on: here 12 moves along a half circle arrive before the
// next step. A Grab's tool then follows that path, at most kStrokeStepCells a step (not the
// chord to the last point, which would cut through the circle), keeps going after the release
// until the path's end, then lets go; the latency's reflected command lags until then (issue
// 16, item 4).
TEST(AppEditStroke, AGrabFollowsTheCursorsPathThroughALongStep) {
  Sculpt s = default_sculpt();
  // Straight down onto the ball's top, then the cursor around a half circle of radius 8 on
  // the horizontal plane through the first contact, centred 8 cells to its −x side.
  Command begin = cmd(Command::Begin, down_at(24, 24), tool(ToolKind::Grab, 4));
  begin.seq = 1;
  s.apply(begin);
  ASSERT_TRUE(s.stroking());
  const glm::dvec3 start = s.stroke_tool()->path.front().pose.pos;
  const glm::dvec3 centre = start - glm::dvec3(8, 0, 0);
  for (int i = 1; i <= 12; ++i) {
    const double a = kPi * i / 12;
    Command m = cmd(Command::Move, down_at(centre.x + 8 * std::cos(a), centre.y + 8 * std::sin(a)));
    m.seq = 1 + i;
    s.apply(m);
  }
  Command end = cmd(Command::End);
  end.seq = 14;
  s.apply(end);  // released before the tool got anywhere
  EXPECT_TRUE(s.stroking());
  EXPECT_LT(s.reflected_seq(14), 3u);  // the clay has had none of the moves yet
  glm::dvec3 last = start;
  double off_path = 0, longest = 0;
  int steps = 0;
  while (s.stroking() && steps < 40) {
    s.step();
    ++steps;
    if (!s.stroking()) break;
    const glm::dvec3 p = s.stroke_tool()->path.front().pose.pos;
    longest = std::max(longest, glm::length(p - last));
    // on the half circle (in the plane) within the chords' sag between its 12 points
    off_path = std::max(off_path, std::abs(glm::length(glm::dvec2(p.x - centre.x, p.y - centre.y)) - 8.0));
    last = p;
  }
  const double path = kPi * 8.0;
  std::printf("path of %.1f cells followed in %d steps, at most %.2f a step, at most %.2f cells off the circle\n", path, steps,
              longest, off_path);
  EXPECT_FALSE(s.stroking());
  EXPECT_LE(longest, app::kStrokeStepCells + 1e-9);
  EXPECT_GE(steps, int(std::ceil(path / app::kStrokeStepCells)));
  EXPECT_LT(off_path, 8.0 * (1 - std::cos(kPi / 24)) + 1e-6);  // the chord to the end would pass 8 cells inside
  EXPECT_EQ(s.reflected_seq(14), 14u);
}

// ---- fast strokes ----

// A paint stroke dragged across the top of the ball in one step (18 cells) leaves a continuous band.
TEST(AppEditStroke, FastPaintLeavesAContinuousBand) {
  for (ToolKind kind : {ToolKind::Paint, ToolKind::Wet}) {
    Sculpt s = default_sculpt();
    app::ToolSettings t = tool(kind, 2, 1.0);
    t.colour = {0, 0, 1};
    s.apply(cmd(Command::Begin, down_at(15, 24), t));
    s.apply(cmd(Command::Move, down_at(33, 24)));
    s.step();
    s.apply(cmd(Command::End));
    settle(s);
    const State& a = s.state();
    // Along the stroke: the change at the top surface cell of each column x = 16 … 32, y = 24.
    double lo = 1e9, hi = 0;
    for (int i = 16; i <= 32; ++i) {
      int top = -1;
      for (int k = a.grid.size.z - 1; k >= 0 && top < 0; --k)
        if (a.density[a.grid.index(i, 24, k)] >= 0.5f) top = k;
      ASSERT_GE(top, 0);
      const std::size_t c = a.grid.index(i, 24, top);
      const double v = kind == ToolKind::Paint ? a.props[kColour + 2][c] - kClayColour[2] : a.props[kFluidity][c];
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    std::printf("fast %s stroke: change along the band %.3f … %.3f\n", app::tool_name(kind), lo, hi);
    EXPECT_GT(lo, 0.02);
    EXPECT_GT(lo, 0.25 * hi);
  }
}

TEST(AppEditEvents, SymmetryRoundTrips) {
  app::InputEvent e;
  e.type = app::InputEvent::Set;
  e.settings.kind = ToolKind::Smooth;
  e.settings.symmetry.mirror[2] = true;
  e.settings.symmetry.radial = 5;
  e.settings.symmetry.radial_axis = 1;
  e.settings.turn_step = 15;
  std::string err;
  auto back = app::event_from_json(app::event_to_json(e), &err);
  ASSERT_TRUE(back) << err;
  EXPECT_TRUE(back->settings == e.settings);
  for (int k = 0; k < app::kToolCount; ++k) EXPECT_EQ(app::tool_from_name(app::tool_name(ToolKind(k))), ToolKind(k));
  EXPECT_FALSE(app::event_from_json(R"({"t": 0, "type": "set", "tool": "grab", "radial": 0})", &err));
  EXPECT_NE(err.find("radial"), std::string::npos);
}

}  // namespace
}  // namespace vclay
