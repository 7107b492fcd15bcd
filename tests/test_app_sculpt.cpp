// `vclay sculpt` under a virtual X server (xvfb-run): a recorded Grab drag on the default
// piece, replayed, changes the clay and conserves its mass; two replays give the same
// document. Skipped without the application or without xvfb-run.
#include <cstdio>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support.h"

#include "app/camera.h"
#include "app/clay_file.h"
#include "app/sculpt.h"
#include "run_vclay.h"
#include "temp_dir.h"
#include "vclay/document.h"
#include "vclay/measure.h"
#include "vclay/scene.h"

namespace vclay {
namespace {

TEST(AppEvents, RoundTripAndErrors) {
  app::InputEvent e;
  e.type = app::InputEvent::Button;
  e.t = 1.25;
  e.x = 10;
  e.y = 20;
  e.code = app::button::Left;
  e.action = 1;
  e.mods = app::mods::Shift;
  std::string err;
  auto back = app::event_from_json(app::event_to_json(e), &err);
  ASSERT_TRUE(back) << err;
  EXPECT_EQ(back->type, e.type);
  EXPECT_EQ(back->t, e.t);
  EXPECT_EQ(back->x, 10);
  EXPECT_EQ(back->mods, app::mods::Shift);
  app::InputEvent s;
  s.type = app::InputEvent::Set;
  s.settings.kind = app::ToolKind::Carve;
  s.settings.size = 3;
  back = app::event_from_json(app::event_to_json(s), &err);
  ASSERT_TRUE(back) << err;
  EXPECT_TRUE(back->settings == s.settings);
  EXPECT_FALSE(app::event_from_json(R"({"t": 0, "type": "jump"})", &err));
  EXPECT_NE(err.find("jump"), std::string::npos);
}

// The session without a window: a Grab stroke across the ball moves clay, conserves mass,
// and undo restores the state before the stroke bit for bit; redo re-applies it.
TEST(AppSculpt, GrabStrokeUndoRedo) {
  Result<Scene> sc = parse_scene(app::default_scene_json(), "default");
  ASSERT_TRUE(std::holds_alternative<Scene>(sc));
  const Scene& scene = std::get<Scene>(sc);
  app::Sculpt s(build_state(scene), scene.params, scene.tools);
  const State start = s.state();
  app::Camera cam;
  cam.target = {24, 24, 17};
  cam.distance = 60;
  app::Command c;
  c.type = app::Command::Begin;
  c.ray = cam.ray(400, 300, 800, 600);
  c.view = c.ray.dir;
  s.apply(c);
  ASSERT_TRUE(s.stroking());
  for (int i = 1; i <= 10; ++i) {
    c.type = app::Command::Move;
    c.ray = cam.ray(400 + 10 * i, 300, 800, 600);
    s.apply(c);
    s.step();
  }
  c.type = app::Command::End;
  s.apply(c);
  for (int i = 0; i < 5 && s.busy(); ++i) s.step();
  EXPECT_NE(s.state().density, start.density);
  EXPECT_NEAR(total_mass(s.state()), total_mass(start), 1e-6 * total_mass(start));
  const State after = s.state();
  c.type = app::Command::Undo;
  s.apply(c);
  EXPECT_EQ(s.state().density, start.density);
  EXPECT_EQ(s.state().props, start.props);
  c.type = app::Command::Redo;
  s.apply(c);
  EXPECT_EQ(s.state().density, after.density);
}

#ifdef VCLAY_HAVE_APP

bool have_xvfb() { return std::system("command -v xvfb-run >/dev/null 2>&1") == 0; }

// A Grab drag from the middle of the window (where the default camera centres the ball)
// 200 pixels to the right over a second, then release.
std::string grab_drag() {
  std::string s = app::events_header(1280, 800, 30) + "\n";
  auto add = [&](const app::InputEvent& e) { s += app::event_to_json(e) + "\n"; };
  app::InputEvent e;
  e.type = app::InputEvent::Move;
  e.t = 0.2;
  e.x = 640;
  e.y = 400;
  add(e);
  e.type = app::InputEvent::Button;
  e.t = 0.3;
  e.code = app::button::Left;
  e.action = 1;
  add(e);
  for (int i = 1; i <= 20; ++i) {
    e.type = app::InputEvent::Move;
    e.t = 0.3 + 0.05 * i;
    e.x = 640 + 10 * i;
    add(e);
  }
  e.type = app::InputEvent::Button;
  e.t = 1.4;
  e.action = 0;
  add(e);
  return s;
}

TEST(AppSculptReplay, GrabDragChangesClayConservesMassDeterministic) {
  if (!have_xvfb()) VCLAY_MISSING("xvfb-run is not installed");
  test::TempDir dir;
  test::write_text(dir / "drag.jsonl", grab_drag());
  for (const char* out : {"a", "b"}) {
    const std::string args = "sculpt --replay '" + (dir / "drag.jsonl") + "' --save-to '" + (dir / out) + ".vdb' --screenshot '" +
                             (dir / out) + ".png' --exit-after-replay";
    const std::string cmd = "xvfb-run -a -s '-screen 0 1280x800x24' '" + std::string(VCLAY_BINARY) + "' " + args + " >'" +
                            (dir / "out.txt") + "' 2>&1";
    const int rc = std::system(cmd.c_str());
    ASSERT_EQ(rc, 0) << test::read_text(dir / "out.txt");
    ASSERT_TRUE(std::filesystem::exists(dir / (std::string(out) + ".png")));
  }
  Result<State> a = load_document(dir / "a.vdb"), b = load_document(dir / "b.vdb");
  ASSERT_TRUE(std::holds_alternative<State>(a));
  ASSERT_TRUE(std::holds_alternative<State>(b));
  const State& sa = std::get<State>(a);
  const State& sb = std::get<State>(b);
  EXPECT_EQ(sa.density, sb.density);  // the same document twice
  EXPECT_EQ(sa.props, sb.props);
  EXPECT_EQ(sa.step, sb.step);
  Result<Scene> sc = parse_scene(app::default_scene_json(), "default");
  const State start = build_state(std::get<Scene>(sc));
  EXPECT_GT(sa.step, 10);
  EXPECT_NE(sa.density, start.density);  // the drag changed the clay
  // Mass conserved: a grabbing tool only moves clay.
  EXPECT_NEAR(total_mass(sa), total_mass(start), 1e-5 * total_mass(start));
  // The clay moved toward the drag (screen right).
  EXPECT_GT(glm::length(centre_of_mass(sa) - centre_of_mass(start)), 0.05);
}

// The latency report of a real-time replay (docs/app.md, "Latency and frame rate"): every
// input answered, its figures in order, and the steps' sub-steps counted (a Grab drag moves
// the tool every step: at least one sub-step in the slowest).
TEST(AppSculptReplay, LatencyReportCountsTheStepsAndTheirSubSteps) {
  if (!have_xvfb()) VCLAY_MISSING("xvfb-run is not installed");
  test::TempDir dir;
  test::write_text(dir / "drag.jsonl", grab_drag());
  const std::string cmd = "xvfb-run -a -s '-screen 0 1280x800x24' '" + std::string(VCLAY_BINARY) + "' sculpt --replay '" +
                          (dir / "drag.jsonl") + "' --latency-report '" + (dir / "lat.json") + "' --exit-after-replay >'" +
                          (dir / "out.txt") + "' 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << test::read_text(dir / "out.txt");
  const nlohmann::json r = nlohmann::json::parse(test::read_text(dir / "lat.json"));
  EXPECT_EQ(r["inputs"].get<int>(), 21);  // the press (Begin) and the 20 moves (the release ends, no input to show)
  EXPECT_EQ(r["unanswered"].get<int>(), 0);
  const auto& lat = r["latency_ms"];
  EXPECT_GT(lat["median"].get<double>(), 0.0);
  EXPECT_LE(lat["median"].get<double>(), lat["p90"].get<double>());
  EXPECT_LE(lat["p90"].get<double>(), lat["max"].get<double>());
  const auto& st = r["step_ms"];
  // the replay runs in real time, so how many steps fit in its 1 s drag depends on the machine:
  // 12–15 in a release build with CI's ASan stage running beside it, exactly 10 once under ASan
  // (CI, 2026-12-24), when this asked for more than 10
  std::printf("latency report: %d steps, median step %.1f ms\n", r["steps"].get<int>(), st["median"].get<double>());
  EXPECT_GE(r["steps"].get<int>(), 5);
  EXPECT_LE(st["over_100"].get<int>(), r["steps"].get<int>());
  EXPECT_LE(st["median"].get<double>(), st["max"].get<double>());
  EXPECT_GE(st["slowest_substeps"].get<int>(), 0);
  EXPECT_GE(st["most_substeps"].get<int>(), 1);
  EXPECT_LE(st["slowest_substeps"].get<int>(), st["most_substeps"].get<int>());
}

// The view keeps drawing while a long step runs (issue 16, items 4 and 9): the same Grab drag
// on a 96-cell piece, whose first steps take a good part of a second here; while the clay was
// behind, frames kept coming, the longest gap between them far shorter than the slowest step.
TEST(AppSculptReplay, TheViewKeepsDrawingWhileALongStepRuns) {
  if (!have_xvfb()) VCLAY_MISSING("xvfb-run is not installed");
  test::TempDir dir;
  test::write_text(dir / "drag.jsonl", grab_drag());
  const std::string cmd = "xvfb-run -a -s '-screen 0 1280x800x24' '" + std::string(VCLAY_BINARY) + "' sculpt --piece 96 --replay '" +
                          (dir / "drag.jsonl") + "' --latency-report '" + (dir / "lat.json") + "' --exit-after-replay >'" +
                          (dir / "out.txt") + "' 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << test::read_text(dir / "out.txt");
  const nlohmann::json r = nlohmann::json::parse(test::read_text(dir / "lat.json"));
  const double slowest = r["step_ms"]["max"].get<double>();
  const auto& w = r["working"];
  std::printf("96-cell Grab: slowest step %.0f ms; while behind %.2f s, %d frames, longest gap %.0f ms\n", slowest,
              w["seconds"].get<double>(), w["frames"].get<int>(), w["longest_gap_ms"].get<double>());
  if (slowest < 200.0) GTEST_SKIP() << "no step here is long enough to show it (slowest " << slowest << " ms)";
  EXPECT_GE(w["frames"].get<int>(), 2);
  EXPECT_LT(w["longest_gap_ms"].get<double>(), 0.5 * slowest);
}

// A recorded left drag on the turntable's rim, sweeping 88° about its axis, replayed on the
// default piece with one half red: the saved document is the piece turned by exactly a quarter
// turn (the drag snaps to it), with no step run, and its base turned with it.
TEST(AppSculptReplay, RimDragTurnsTheTurntable) {
  if (!have_xvfb()) VCLAY_MISSING("xvfb-run is not installed");
  test::TempDir dir;
  Result<Scene> sc = parse_scene(app::default_scene_json(), "default");
  const Scene& scene = std::get<Scene>(sc);
  // The default piece with its +x half red, so that a quarter turn shows.
  State start = build_state(scene);
  for (int k = 0; k < start.grid.size.z; ++k)
    for (int j = 0; j < start.grid.size.y; ++j)
      for (int i = 24; i < start.grid.size.x; ++i) start.props[kColour][start.grid.index(i, j, k)] = 1.0f;
  DocumentExtras extras;
  extras.params = scene.params;
  extras.tools = scene.tools;
  ASSERT_EQ(save_document(start, dir / "half.vdb", extras), "");
  start = std::get<State>(load_document(dir / "half.vdb"));  // as the app reads it (empty cells at the defaults)
  app::Camera camera;  // as the window frames the default piece
  glm::dvec3 lo, hi;
  app::clay_bounds(start, lo, hi);
  camera.frame(lo, hi);
  const glm::dvec3 eye = camera.eye();
  const double a0 = std::atan2(eye.y - 24, eye.x - 24);
  std::string rec = app::events_header(1280, 800, 30) + "\n";
  for (int i = 0; i <= 12; ++i) {
    // A point on the base's top (z = 6), 15 cells from the axis, toward the eye, then around.
    const double r = a0 + 88.0 * i / 12 * 3.14159265358979323846 / 180.0;
    const glm::dvec4 clip = glm::dmat4(camera.projection(1280.0 / 800.0)) * glm::dmat4(camera.view()) *
                            glm::dvec4(24 + 15 * std::cos(r), 24 + 15 * std::sin(r), 6.0, 1.0);
    app::InputEvent e;
    e.t = 0.2 + 0.05 * i;
    e.x = std::round((clip.x / clip.w + 1) * 640.0);
    e.y = std::round((1 - clip.y / clip.w) * 400.0);
    if (i == 0) {
      e.type = app::InputEvent::Button;
      e.code = app::button::Left;
      e.action = 1;
    }
    rec += app::event_to_json(e) + "\n";
  }
  rec += "{\"t\": 1.0, \"type\": \"button\", \"x\": 0, \"y\": 0, \"button\": 0, \"action\": 0, \"mods\": 0}\n";
  test::write_text(dir / "turn.jsonl", rec);
  const std::string cmd = "xvfb-run -a -s '-screen 0 1280x800x24' '" + std::string(VCLAY_BINARY) + "' sculpt '" + (dir / "half.vdb") +
                          "' --replay '" + (dir / "turn.jsonl") + "' --save-to '" + (dir / "t.vdb") + "' --exit-after-replay >'" + (dir / "out.txt") +
                          "' 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << test::read_text(dir / "out.txt");
  Result<Document> d = load_document_full(dir / "t.vdb");
  ASSERT_TRUE(std::holds_alternative<Document>(d)) << std::get<InputError>(d).text();
  const Document& doc = std::get<Document>(d);
  app::Sculpt ref(start, scene.params, scene.tools);
  std::string err;
  ASSERT_TRUE(ref.turn(90.0, &err)) << err;
  EXPECT_EQ(doc.state.step, 0);
  EXPECT_EQ(doc.state.density, ref.state().density);  // bit for bit
  EXPECT_EQ(doc.state.props, ref.state().props);
  EXPECT_NE(doc.state.props, start.props);
  ASSERT_EQ(doc.extras.tools.size(), 1u);
  EXPECT_EQ(doc.extras.tools[0].name, "base");
  EXPECT_NEAR(doc.extras.tools[0].path.front().pose.rot.z, 90.0, 1e-9);  // the base turned a quarter
}

TEST(AppSculptReplay, BadEventsExitTwo) {
  test::TempDir dir;
  test::write_text(dir / "bad.jsonl", app::events_header(1280, 800, 30) + "\n{\"t\": 0.1, \"type\": \"warp\"}\n");
  test::Outcome r = test::vclay(dir, "sculpt --replay '" + (dir / "bad.jsonl") + "' --exit-after-replay");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("line 2"), std::string::npos) << r.err;
}

#endif

}  // namespace
}  // namespace vclay
