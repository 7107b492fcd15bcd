// The application's threads without a window (app/simulation.h): a scripted sculpting
// session played in real time against the simulation's own thread, while the "window"
// thread reads every publication and copies the clay as a save does, and an "autosave"
// thread snapshots it. Run in the normal suite, and in the ThreadSanitizer build (preset
// tsan), where it must report no data race.
#include <atomic>
#include <chrono>
#include <thread>
#include <gtest/gtest.h>

#include "app/simulation.h"
#include "vclay/measure.h"
#include "vclay/scene.h"

namespace vclay {
namespace {

using app::Command;
using app::Published;
using app::Sculpt;
using app::Simulation;
using app::ToolKind;
using namespace std::chrono_literals;

Command at(Command::Type t, double x, double y, ToolKind kind = ToolKind::Grab) {
  Command c;
  c.type = t;
  c.ray = {{x, y, 60.0}, {0, 0, -1}};
  c.view = c.ray.dir;
  c.settings.kind = kind;
  c.settings.size = 3.0;
  return c;
}

TEST(AppThreads, ASessionPlayedAgainstTheSimulationThread) {
  Result<Scene> sc = parse_scene(app::new_piece_json({{32, 32, 30}, 1.0, true}), "small");
  ASSERT_TRUE(std::holds_alternative<Scene>(sc));
  const Scene& scene = std::get<Scene>(sc);
  Simulation sim(Sculpt(build_state(scene), scene.params, scene.tools), 120.0);
  std::atomic<int> published{0};
  sim.on_publish = [&published] { ++published; };
  const double mass0 = sim.published().mass;
  sim.start_thread();

  // the autosave's thread: a snapshot whenever the clay changed
  std::atomic<bool> stop{false};
  std::atomic<int> snapshots{0};
  std::thread autosave([&] {
    std::uint64_t last = 0;
    while (!stop) {
      if (sim.snapshot_if_changed(last)) ++snapshots;
      std::this_thread::sleep_for(3ms);
    }
  });

  // the window's thread (this one): input at a sculptor's pace, every publication read
  std::uint64_t seq = 0;
  std::size_t triangles = 0;
  auto frame = [&] {
    const Published p = sim.published();
    if (p.mesh) triangles = p.mesh->triangle_count();
    std::this_thread::sleep_for(4ms);
  };
  const ToolKind strokes[] = {ToolKind::Grab, ToolKind::Press, ToolKind::Paint, ToolKind::Add, ToolKind::Smooth};
  for (ToolKind kind : strokes) {
    sim.submit(at(Command::Hover, 14, 16, kind), ++seq);
    frame();
    sim.submit(at(Command::Begin, 14, 16, kind), ++seq);
    for (int i = 0; i < 12; ++i) {
      sim.submit(at(Command::Move, 14 + 0.4 * i, 16 + 0.2 * i, kind), ++seq);
      frame();
    }
    sim.submit(at(Command::End, 19, 18, kind), ++seq);
    for (int i = 0; i < 5; ++i) frame();
    // a save's copy while the clay may still settle
    auto [copy, changes] = sim.copy_state();
    EXPECT_EQ(copy.density.size(), std::size_t(32 * 32 * 30));
    (void)changes;
  }
  // a paste through an edit, an undo and a redo, while the thread runs
  std::string err;
  EXPECT_TRUE(sim.edit([&](Sculpt& s) { return s.paste(s.copy({9, 9, 14}, {23, 23, 21}), {9, 9, 18}, &err); })) << err;
  Command undo;
  undo.type = Command::Undo;
  sim.submit(undo, ++seq);
  Command redo;
  redo.type = Command::Redo;
  sim.submit(redo, ++seq);
  // everything answered and settled
  const auto until = std::chrono::steady_clock::now() + 120s;
  Published end = sim.published();
  while ((end.busy || end.seq != seq) && std::chrono::steady_clock::now() < until) {
    frame();
    end = sim.published();
  }
  stop = true;
  autosave.join();
  sim.stop();
  // every command answered and the clay at rest; what it did does not depend on the speed (a
  // ThreadSanitizer build steps several times slower, so fewer steps happen in the session)
  EXPECT_FALSE(end.busy);
  EXPECT_EQ(end.seq, seq);
  EXPECT_GT(end.step, 0);
  EXPECT_GT(end.mass, mass0);  // Add and the paste brought clay
  EXPECT_GT(triangles, 100u);
  EXPECT_GT(published.load(), 0);
  EXPECT_GT(snapshots.load(), 0);
  EXPECT_GE(end.undo, 1u);
}

}  // namespace
}  // namespace vclay
