// The application's settings file (recent files, export size) and autosave / crash recovery
// (app/settings.h, app/autosave.h), without a window.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <thread>
#include <sys/wait.h>
#include <unistd.h>
#include <gtest/gtest.h>

#include "app/autosave.h"
#include "app/clay_file.h"
#include "app/file_browse.h"
#include "app/settings.h"
#include "app/sculpt.h"
#include "temp_dir.h"
#include "vclay/document.h"
#include "vclay/measure.h"
#include "vclay/scene.h"
#include "vclay/engine.h"

namespace vclay {
namespace {

namespace fs = std::filesystem;

State small_state() {
  Result<Scene> sc = parse_scene(app::default_scene_json(), "default");
  return build_state(std::get<Scene>(sc));
}

TEST(AppSettings, RoundTripRecentAndExportSize) {
  test::TempDir dir;
  const std::string path = dir / "cfg/vclay/settings.json";
  app::Settings s;
  for (int i = 0; i < 12; ++i) s.add_recent(dir / ("f" + std::to_string(i) + ".vdb"));
  s.add_recent(dir / "f5.vdb");  // again: moves to the front, no repeat
  ASSERT_EQ(s.recent.size(), app::Settings::kMaxRecent);
  EXPECT_EQ(s.recent[0], dir / "f5.vdb");
  EXPECT_EQ(s.recent[1], dir / "f11.vdb");
  EXPECT_EQ(std::count(s.recent.begin(), s.recent.end(), dir / "f5.vdb"), 1);
  s.export_mm[dir / "f5.vdb"] = 0.25;
  s.default_export_mm = 2.0;
  ASSERT_EQ(app::save_settings(s, path), "");
  std::string warning;
  const app::Settings back = app::load_settings(path, &warning);
  EXPECT_EQ(warning, "");
  EXPECT_EQ(back.recent, s.recent);
  EXPECT_EQ(back.export_mm_for(dir / "f5.vdb"), 0.25);
  EXPECT_EQ(back.export_mm_for(dir / "other.vdb"), 2.0);
  // Atomic: nothing but the file beside it.
  int files = 0;
  for (auto& e : fs::directory_iterator(fs::path(path).parent_path())) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
}

TEST(AppSettings, MissingOrMalformedGivesDefaults) {
  test::TempDir dir;
  std::string warning;
  app::Settings s = app::load_settings(dir / "none.json", &warning);
  EXPECT_TRUE(s.recent.empty());
  EXPECT_EQ(warning, "");
  test::write_text(dir / "bad.json", "{\"recent\": [1, 2]}");
  s = app::load_settings(dir / "bad.json", &warning);
  EXPECT_TRUE(s.recent.empty());
  EXPECT_NE(warning.find("bad.json"), std::string::npos) << warning;
  EXPECT_NE(warning.find("recent"), std::string::npos) << warning;
  test::write_text(dir / "broken.json", "{\"recent\": [");
  s = app::load_settings(dir / "broken.json", &warning);
  EXPECT_NE(warning.find("broken.json"), std::string::npos) << warning;
  test::write_text(dir / "neg.json", "{\"export_mm_per_cell\": {\"a.vdb\": -1}}");
  s = app::load_settings(dir / "neg.json", &warning);
  EXPECT_NE(warning.find("positive"), std::string::npos) << warning;
  EXPECT_EQ(s.export_mm_for("a.vdb"), 1.0);
}

TEST(AppSettings, PathFromEnvironment) {
  setenv("VCLAY_SETTINGS", "/tmp/x/settings.json", 1);
  EXPECT_EQ(app::settings_path(), "/tmp/x/settings.json");
  unsetenv("VCLAY_SETTINGS");
  const char* old = std::getenv("XDG_CONFIG_HOME");
  const std::string keep = old ? old : "";
  setenv("XDG_CONFIG_HOME", "/tmp/cfg", 1);
  EXPECT_EQ(app::settings_path(), "/tmp/cfg/vclay/settings.json");
  if (old) setenv("XDG_CONFIG_HOME", keep.c_str(), 1);
  else unsetenv("XDG_CONFIG_HOME");
}

TEST(AppAutosave, WritesOnlyChangesAndRemovesOnFinish) {
  test::TempDir dir;
  State state = small_state();
  int calls = 0;
  bool changed = true;
  app::Autosaver a(dir / "auto", 3600.0, [&]() -> std::optional<Document> {
    ++calls;
    if (!changed) return std::nullopt;
    changed = false;
    return Document{state, {}};
  }, "piece.vdb");
  ASSERT_EQ(a.start(), "");
  const std::string lock = dir / ("auto/session-" + std::to_string(::getpid()) + ".lock");
  EXPECT_TRUE(fs::exists(lock));
  EXPECT_TRUE(a.save_now());
  EXPECT_FALSE(a.save_now());  // nothing changed since
  EXPECT_EQ(calls, 2);
  EXPECT_EQ(a.written(), 1);
  Result<State> back = load_document(a.path());
  ASSERT_TRUE(std::holds_alternative<State>(back));
  EXPECT_EQ(std::get<State>(back).density, state.density);
  // Our own session is running: its autosave is not a crash.
  EXPECT_TRUE(app::find_recoverable(dir / "auto").empty());
  a.discard();
  EXPECT_FALSE(fs::exists(a.path()));
  changed = true;
  EXPECT_TRUE(a.save_now());
  a.finish();
  EXPECT_FALSE(fs::exists(a.path()));
  EXPECT_FALSE(fs::exists(lock));
}

TEST(AppAutosave, ThreadWritesEveryIntervalWithoutTheCaller) {
  test::TempDir dir;
  State state = small_state();
  std::atomic<int> version{1}, seen{0};
  app::Autosaver a(dir.path().string(), 0.05, [&]() -> std::optional<Document> {
    if (seen.load() == version.load()) return std::nullopt;
    seen = version.load();
    return Document{state, {}};
  }, "");
  ASSERT_EQ(a.start(), "");
  auto wait_for = [&](int n) {
    for (int i = 0; i < 200 && a.written() < n; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    return a.written();
  };
  EXPECT_EQ(wait_for(1), 1);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(a.written(), 1);  // no change: no new autosave
  version = 2;
  EXPECT_EQ(wait_for(2), 2);
  a.finish();
}

// A piece saved at rest reopens at rest in the window: opening it wakes nothing, and the first
// step with the same fixed tools is skipped (with the whole piece awake it took a step of all
// of it, seconds at 256³).
TEST(AppOpen, APieceSavedAtRestOpensAtRest) {
  test::TempDir dir;
  Result<Scene> sc = parse_scene(app::default_scene_json(), "default");
  const Scene& scene = std::get<Scene>(sc);
  Engine e(build_state(scene), scene.params, scene.tools);
  for (int n = 0; n < 400 && !e.last().at_rest; ++n) e.step();
  ASSERT_TRUE(e.last().at_rest) << "the default piece did not come to rest";
  ASSERT_EQ(save_document(e.clay(), dir / "piece.vdb", DocumentExtras{scene.params, scene.tools, {}, e.at_rest()}), "");
  Result<app::ClayFile> back = app::load_clay_file(dir / "piece.vdb");
  ASSERT_TRUE(std::holds_alternative<app::ClayFile>(back)) << std::get<InputError>(back).text();
  app::ClayFile& f = std::get<app::ClayFile>(back);
  ASSERT_TRUE(f.at_rest);
  app::Sculpt sculpt(std::move(f.state), f.params, f.tools, f.at_rest);
  EXPECT_TRUE(sculpt.engine().at_rest());
  sculpt.step();
  EXPECT_TRUE(sculpt.engine().last().at_rest);  // skipped: nothing woke
  // the same piece with a tool the session does not keep (a moving one: not every saved tool
  // is kept) wakes whole
  Result<app::ClayFile> again = app::load_clay_file(dir / "piece.vdb");
  ASSERT_TRUE(std::holds_alternative<app::ClayFile>(again));
  std::vector<Tool> with_mover = f.tools;
  Tool mover = f.tools[0];
  mover.name = "mover";
  mover.path.push_back(Key{mover.path[0].step + 10, Pose{mover.path[0].pose.pos + glm::dvec3(0, 0, 4), {}}});
  with_mover.push_back(mover);
  app::Sculpt bare(std::move(std::get<app::ClayFile>(again).state), f.params, with_mover, true);
  EXPECT_FALSE(bare.engine().at_rest());
  bare.step();
  EXPECT_FALSE(bare.engine().last().at_rest);
}

// An autosave keeps what a save keeps: the scene's parameters and the fixed tools (the base
// and the pins), so a recovered autosave (load_clay_file, as the recovery reads it) has them.
TEST(AppAutosave, KeepsParamsAndPins) {
  test::TempDir dir;
  Result<Scene> sc = parse_scene(app::default_scene_json(), "default");
  const Scene& scene = std::get<Scene>(sc);
  app::Sculpt sculpt(build_state(scene), scene.params, scene.tools);
  // A pin placed on the ball's top by a click from above.
  app::Command c;
  c.type = app::Command::Begin;
  c.settings.kind = app::ToolKind::Pin;
  c.settings.size = 3.0;
  c.ray = {glm::dvec3(20, 24, 60), glm::dvec3(0, 0, -1)};
  c.view = c.ray.dir;
  sculpt.apply(c);
  c.type = app::Command::End;
  sculpt.apply(c);
  ASSERT_EQ(sculpt.pin_count(), 1u);
  Params params = scene.params;
  params.dilation_tolerance = 0.0375;  // not the default: it must come back as written
  app::Autosaver a(dir.path().string(), 3600.0, [&]() -> std::optional<Document> {
    DocumentExtras e;
    e.params = params;
    e.tools = sculpt.fixed_tools();
    return Document{sculpt.state(), e};
  }, "");
  ASSERT_EQ(a.start(), "");
  ASSERT_TRUE(a.save_now());
  Result<app::ClayFile> back = app::load_clay_file(a.path());
  ASSERT_TRUE(std::holds_alternative<app::ClayFile>(back)) << std::get<InputError>(back).text();
  const app::ClayFile& f = std::get<app::ClayFile>(back);
  EXPECT_TRUE(f.params_saved);
  EXPECT_EQ(f.params.dilation_tolerance, 0.0375);
  EXPECT_EQ(f.params.dilation_margin, params.dilation_margin);
  ASSERT_EQ(f.tools.size(), 2u);
  EXPECT_EQ(f.tools[0].name, "base");
  EXPECT_EQ(f.tools[1].name, "pin-1");
  const glm::dvec3 pin = sculpt.fixed_tools()[1].path.front().pose.pos;
  EXPECT_EQ(f.tools[1].path.front().pose.pos, pin);
  EXPECT_NEAR(pin.x, 20.0, 1.5);  // outside where the ray met the ball's top, along its normal
  EXPECT_GT(pin.z, 17.0 + 8.0);
  EXPECT_EQ(f.tools[1].shape.radius, 3.0);
  // A session on the recovered file has the pin among its fixed tools.
  app::Sculpt recovered(f.state, f.params, f.tools);
  EXPECT_EQ(recovered.pin_count(), 1u);
  EXPECT_EQ(recovered.state().density, sculpt.state().density);
  a.finish();
}

// A session that died (its process is gone) left an autosave: it is offered, newest first.
TEST(AppAutosave, CrashedSessionIsRecoverable) {
  test::TempDir dir;
  State state = small_state();
  const pid_t child = fork();
  if (child == 0) _exit(0);
  waitpid(child, nullptr, 0);  // a process id that is not running now
  const std::string id = std::to_string(child);
  ASSERT_EQ(save_document(state, dir / ("autosave-" + id + ".vdb")), "");
  test::write_text(dir / ("autosave-" + id + ".json"), "{\"pid\": " + id + ", \"source\": \"piece.vdb\", \"time\": 1000}");
  test::write_text(dir / ("session-" + id + ".lock"), id + "\n");
  // An older one without a description: its file time is used.
  ASSERT_EQ(save_document(state, dir / "autosave-1.vdb"), "");
  fs::last_write_time(dir / "autosave-1.vdb", fs::file_time_type::clock::now() - std::chrono::hours(24 * 365 * 80));
  // Not autosaves.
  test::write_text(dir / "autosave-x.vdb", "");
  test::write_text(dir / "other.vdb", "");
  std::vector<app::AutosaveInfo> found = app::find_recoverable(dir.path().string());
  ASSERT_GE(found.size(), 1u);
  EXPECT_EQ(found[0].pid, long(child));
  EXPECT_EQ(found[0].source, "piece.vdb");
  EXPECT_EQ(found[0].time, std::time_t(1000));
  app::remove_autosave(found[0]);
  EXPECT_FALSE(fs::exists(dir / ("autosave-" + id + ".vdb")));
  EXPECT_FALSE(fs::exists(dir / ("autosave-" + id + ".json")));
  EXPECT_FALSE(fs::exists(dir / ("session-" + id + ".lock")));
}

TEST(AppFileBrowse, ListsDirectoriesThenMatchingFiles) {
  test::TempDir dir;
  fs::create_directories(dir / "b_dir");
  fs::create_directories(dir / "a_dir");
  fs::create_directories(dir / ".hidden_dir");
  test::write_text(dir / "z.vdb", "12345");
  test::write_text(dir / "m.VDB", "");
  test::write_text(dir / "scene.json", "{}");
  test::write_text(dir / ".h.vdb", "");
  std::string error;
  std::vector<app::DirEntry> e = app::list_directory(dir.path().string(), {".vdb"}, false, &error);
  EXPECT_EQ(error, "");
  ASSERT_EQ(e.size(), 5u);
  EXPECT_EQ(e[0].name, "..");
  EXPECT_EQ(e[1].name, "a_dir");
  EXPECT_TRUE(e[1].is_dir);
  EXPECT_EQ(e[2].name, "b_dir");
  EXPECT_EQ(e[3].name, "m.VDB");  // any case
  EXPECT_EQ(e[4].name, "z.vdb");
  EXPECT_EQ(e[4].size, 5u);
  e = app::list_directory(dir.path().string(), {}, true, &error);
  EXPECT_EQ(e.size(), 1u + 3u + 4u);  // "..", three directories, every file
  e = app::list_directory(dir / "missing", {}, false, &error);
  EXPECT_TRUE(e.empty());
  EXPECT_NE(error.find("missing"), std::string::npos) << error;
}

TEST(AppFileBrowse, ResolvesTypedNames) {
  EXPECT_EQ(app::resolve_name("/a/b", "c", {".vdb"}, true), "/a/b/c.vdb");
  EXPECT_EQ(app::resolve_name("/a/b", "c.VDB", {".vdb"}, true), "/a/b/c.VDB");
  EXPECT_EQ(app::resolve_name("/a/b", "../c.ply", {".ply", ".obj"}, true), "/a/c.ply");
  EXPECT_EQ(app::resolve_name("/a/b", "/x/y.obj", {".ply", ".obj"}, true), "/x/y.obj");
  EXPECT_EQ(app::resolve_name("/a/b", "c", {".vdb"}, false), "/a/b/c");
  EXPECT_EQ(app::resolve_name("/a/b", "", {".vdb"}, true), "");
  EXPECT_TRUE(app::has_extension("x.Glb", {".glb"}));
  EXPECT_FALSE(app::has_extension("x.glb.tmp", {".glb"}));
}

// File > New piece…: the one scene builder (app::new_piece_json), at the menu's proportions.
TEST(AppNewPiece, BallOnBaseScalesWithGrid) {
  for (const auto& [n, cell] : {std::pair{48, 1.0}, std::pair{96, 0.5}, std::pair{20, 2.0}}) {
    Result<Scene> sc = parse_scene(app::new_piece_json(app::ball_on_base(n, cell)), "new piece");
    ASSERT_TRUE(std::holds_alternative<Scene>(sc)) << std::get<InputError>(sc).text();
    const Scene& scene = std::get<Scene>(sc);
    const State s = build_state(scene);
    EXPECT_EQ(s.grid.size, glm::ivec3(n, n, int(std::ceil(n * 44.0 / 48.0))));
    EXPECT_EQ(s.grid.cell, cell);
    ASSERT_EQ(scene.tools.size(), 1u);
    EXPECT_EQ(scene.tools[0].name, "base");
    // The ball: 4/3 π r³ cells of clay, r = round(0.23 n) cells (11 at 48).
    const double r = std::round(0.23 * n);
    EXPECT_NEAR(total_mass(s), 4.0 / 3.0 * M_PI * r * r * r, 0.03 * total_mass(s));
  }
  // The default piece's proportions.
  Result<Scene> a = parse_scene(app::new_piece_json(app::ball_on_base(48, 1.0)), "a"), b = parse_scene(app::default_scene_json(), "b");
  EXPECT_EQ(build_state(std::get<Scene>(a)).density, build_state(std::get<Scene>(b)).density);
}

}  // namespace
}  // namespace vclay
