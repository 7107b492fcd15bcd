// `vclay sculpt` under a virtual X server (xvfb-run): a recorded Grab drag on the default
// piece, replayed, changes the clay and conserves its mass; two replays give the same
// document. Skipped without the application or without xvfb-run.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <gtest/gtest.h>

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
  if (!have_xvfb()) GTEST_SKIP() << "xvfb-run is not installed";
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
