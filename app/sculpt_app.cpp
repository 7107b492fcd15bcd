#include "app/sculpt_app.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <numeric>
#include <thread>
#include <epoxy/gl.h>
#include <GLFW/glfw3.h>
#include <glm/gtc/matrix_transform.hpp>
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>

#include "app/autosave.h"
#include "app/clay_file.h"
#include "app/file_browse.h"
#include "app/file_dialog.h"
#include "app/jobs.h"
#include "app/offscreen.h"
#include "app/renderer.h"
#include "app/sculpt.h"
#include "app/settings.h"
#include "app/simulation.h"
#include "vclay/document.h"
#include "vclay/import.h"
#include "vclay/measure.h"
#include "vclay/mesh_export.h"
#include "vclay/scene.h"
#include "vclay/surface.h"

namespace vclay::app {
namespace {

// The window's input, turned into events (time since the start) unless ImGui takes it.
struct WindowInput {
  std::vector<InputEvent> pending;
  double t0 = 0.0;
  bool held = false;  // a button is down in the 3D view
  bool any = false;   // some input arrived (for the 3D view or for the panel): draw again
};
WindowInput* g_input = nullptr;

double now_s() { return glfwGetTime() - (g_input ? g_input->t0 : 0.0); }

void on_cursor(GLFWwindow*, double x, double y) {
  if (!g_input) return;
  g_input->any = true;
  if (ImGui::GetIO().WantCaptureMouse && !g_input->held) return;
  InputEvent e;
  e.type = InputEvent::Move;
  e.t = now_s();
  e.x = x;
  e.y = y;
  g_input->pending.push_back(e);
}
void on_button(GLFWwindow* w, int button, int action, int mods) {
  if (!g_input) return;
  g_input->any = true;
  if (action == GLFW_PRESS && ImGui::GetIO().WantCaptureMouse) return;
  if (action == GLFW_RELEASE && !g_input->held) return;
  g_input->held = action == GLFW_PRESS;
  InputEvent e;
  e.type = InputEvent::Button;
  e.t = now_s();
  glfwGetCursorPos(w, &e.x, &e.y);
  e.code = button;
  e.action = action == GLFW_PRESS ? 1 : 0;
  e.mods = mods;
  g_input->pending.push_back(e);
}
void on_scroll(GLFWwindow*, double dx, double dy) {
  if (!g_input) return;
  g_input->any = true;
  if (ImGui::GetIO().WantCaptureMouse) return;
  InputEvent e;
  e.type = InputEvent::Wheel;
  e.t = now_s();
  e.x = dx;
  e.y = dy;
  g_input->pending.push_back(e);
}
// The window was exposed, resized or focused: draw again.
void on_window_changed(GLFWwindow*) {
  if (g_input) g_input->any = true;
}
void on_window_size(GLFWwindow* w, int, int) { on_window_changed(w); }
void on_window_focus(GLFWwindow* w, int) { on_window_changed(w); }

void on_key(GLFWwindow*, int key, int, int action, int mods) {
  if (!g_input) return;
  g_input->any = true;
  if (ImGui::GetIO().WantCaptureKeyboard) return;
  InputEvent e;
  e.type = InputEvent::Key;
  e.t = now_s();
  e.code = key;
  e.action = action == GLFW_PRESS ? 1 : action == GLFW_REPEAT ? 2 : 0;
  e.mods = mods;
  g_input->pending.push_back(e);
}

Command command_of(Command::Type t) {
  Command c;
  c.type = t;
  return c;
}

// The q-quantile (0–1) of `v` (sorted in place); 0 when empty.
double quantile(std::vector<double>& v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double at = q * double(v.size() - 1);
  const std::size_t i = std::size_t(at);
  const double f = at - double(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

// Replaces the clay as one undoable edit where the session has Sculpt::replace_state (app/sculpt.h);
// false (nothing done) where it has not.
template <class S>
bool replace_clay(S& sculpt, State& st, const std::string& label) {
  if constexpr (requires { sculpt.replace_state(std::move(st), label, std::vector<Tool>{}); }) {
    sculpt.replace_state(std::move(st), label, std::vector<Tool>{});
    return true;
  } else {
    return false;
  }
}

void say(const std::string& line) {
  std::printf("vclay: %s\n", line.c_str());
  std::fflush(stdout);
}

const char* kToolLabels[] = {"Grab", "Press", "Paint colour", "Add", "Carve", "Twist", "Pin", "Wet", "Dry", "Smooth"};
const char* kShapeLabels[] = {"Sphere", "Box", "Capsule", "Cylinder"};

}  // namespace

int run_sculpt(const SculptOptions& o) {
  // The clay.
  State state;
  Params params;
  std::vector<Tool> tools;
  std::string doc_path;  // where Ctrl+S saves
  if (o.file.empty()) {
    Result<Scene> sc = parse_scene(default_scene_json(), "default scene");
    const Scene& scene = std::get<Scene>(sc);
    state = build_state(scene);
    params = scene.params;
    tools = scene.tools;
  } else {
    Result<ClayFile> f = load_clay_file(o.file);
    if (const InputError* e = std::get_if<InputError>(&f)) {
      std::fprintf(stderr, "vclay: error: %s\n", e->text().c_str());
      return 2;
    }
    ClayFile& cf = std::get<ClayFile>(f);
    state = std::move(cf.state);
    params = cf.params;
    tools = std::move(cf.tools);
    if (!cf.is_scene) doc_path = o.file;
  }
  if (!o.save_to.empty()) doc_path = o.save_to;

  std::optional<EventFile> replay;
  if (!o.replay.empty()) {
    std::string error;
    replay = read_events(o.replay, &error);
    if (!replay) {
      std::fprintf(stderr, "vclay: error: %s\n", error.c_str());
      return 2;
    }
  }
  const double rate = replay ? replay->rate : o.rate;
  std::ofstream record;
  if (!o.record.empty()) {
    record.open(o.record, std::ios::trunc);
    if (!record) {
      std::fprintf(stderr, "vclay: error: %s: cannot write\n", o.record.c_str());
      return 2;
    }
  }

  // Without a display there is nothing to open: a usage problem, like a missing argument.
  const char* display = std::getenv("DISPLAY");
  const char* wayland = std::getenv("WAYLAND_DISPLAY");
  if ((!display || !*display) && (!wayland || !*wayland)) {
    std::fprintf(stderr, "vclay: error: sculpt needs a display ($DISPLAY is not set; run it under xvfb-run, "
                         "or draw images with vclay render)\n");
    return 2;
  }
  // Settings (recent files, export size) and crash recovery: none of it during a replay.
  const std::string settings_file = settings_path();
  Settings settings;
  if (!replay) {
    std::string warning;
    settings = load_settings(settings_file, &warning);
    if (!warning.empty()) std::fprintf(stderr, "vclay: warning: %s\n", warning.c_str());
    if (!o.file.empty()) {
      settings.add_recent(o.file);
      save_settings(settings, settings_file);
    }
  }
  const std::string autosave_dir = o.autosave_dir.empty() ? default_autosave_dir() : o.autosave_dir;
  std::optional<AutosaveInfo> recoverable;
  if (!replay && !autosave_dir.empty()) {
    std::vector<AutosaveInfo> found = find_recoverable(autosave_dir);
    if (!found.empty()) {
      recoverable = found.front();
      say("autosave found: " + recoverable->path + " from " + format_time(recoverable->time) +
          (recoverable->source.empty() ? "" : " (of " + recoverable->source + ")"));
    } else if (o.recover) {
      say("no autosave to recover in " + autosave_dir);
    }
  }

  // The window.
  if (!glfwInit()) {
    std::fprintf(stderr, "vclay: error: cannot open a window (no display? try vclay render)\n");
    return 1;
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_SAMPLES, 4);
  const std::string title = "vclay sculpt — " + (o.file.empty() ? std::string("default piece") : o.file);
  GLFWwindow* window = glfwCreateWindow(o.width, o.height, title.c_str(), nullptr, nullptr);
  if (!window) {
    std::fprintf(stderr, "vclay: error: cannot create an OpenGL 3.3 core window\n");
    glfwTerminate();
    return 1;
  }
  glfwMakeContextCurrent(window);
  {
    // A software renderer (Mesa's llvmpipe, as under xvfb-run) shares the CPU with the
    // simulation: 4× multisampling doubles its frame time (measured 92 → 36 ms at 1280×800),
    // so the window is made again without it.
    const char* gl_renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    const std::string r = gl_renderer ? gl_renderer : "";
    if ((r.find("llvmpipe") != std::string::npos || r.find("softpipe") != std::string::npos ||
         r.find("swrast") != std::string::npos)) {
      glfwMakeContextCurrent(nullptr);
      glfwDestroyWindow(window);
      glfwWindowHint(GLFW_SAMPLES, 0);
      window = glfwCreateWindow(o.width, o.height, title.c_str(), nullptr, nullptr);
      if (!window) {
        std::fprintf(stderr, "vclay: error: cannot create an OpenGL 3.3 core window\n");
        glfwTerminate();
        return 1;
      }
      glfwMakeContextCurrent(window);
    }
  }
  glfwSwapInterval(replay ? 0 : 1);

  WindowInput input;
  input.t0 = glfwGetTime();
  g_input = &input;
  glfwSetCursorPosCallback(window, on_cursor);
  glfwSetMouseButtonCallback(window, on_button);
  glfwSetScrollCallback(window, on_scroll);
  glfwSetKeyCallback(window, on_key);
  glfwSetWindowRefreshCallback(window, on_window_changed);
  glfwSetFramebufferSizeCallback(window, on_window_size);
  glfwSetWindowFocusCallback(window, on_window_focus);

  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;
  ImGui::StyleColorsDark();
  ImGui_ImplGlfw_InitForOpenGL(window, true);  // chains to the callbacks above
  ImGui_ImplOpenGL3_Init("#version 330 core");

  auto renderer = std::make_unique<Renderer>();
  std::string error;
  if (!renderer->init(&error)) {
    std::fprintf(stderr, "vclay: error: %s\n", error.c_str());
    return 1;
  }

  glm::dvec3 extent = glm::dvec3(state.grid.size) * state.grid.cell;
  ViewOptions view;
  view.floor_centre = 0.5 * extent;
  view.floor_spacing = kBlock * state.grid.cell;
  view.floor_extent = 1.5 * std::max({extent.x, extent.y, extent.z});

  GridSpec g = state.grid;
  Controller ctl;
  {
    glm::dvec3 lo, hi;
    clay_bounds(state, lo, hi);
    ctl.camera.frame(lo, hi);
  }
  Params base_params = params;
  std::vector<Tool> base_tools = tools;  // the fixed tools, for a recovered autosave
  Simulation sim(Sculpt(std::move(state), params, std::move(tools)), rate);
  // A replay with --latency-report runs live: events at their times on the wall clock.
  const bool realtime = replay && !o.latency_report.empty();
  sim.on_publish = [] { glfwPostEmptyEvent(); };  // thread-safe: wakes the window's wait
  if (!replay || realtime) sim.start_thread();
  BackgroundJob job;  // saving, exporting, opening: off this thread (destroyed before sim)
  std::function<void(const std::string&)> job_done;
  std::unique_ptr<Autosaver> autosaver;
  std::uint64_t autosaved_changes = sim.changes();  // the autosave thread's
  if (!replay && !autosave_dir.empty()) {
    autosaver = std::make_unique<Autosaver>(
        autosave_dir, o.autosave_interval, [&sim, &autosaved_changes] { return sim.snapshot_if_changed(autosaved_changes); },
        doc_path.empty() ? o.file : doc_path);
    autosaver->on_saved = [](const std::string& path) { say("autosaved " + path); };
    if (std::string e = autosaver->start(); !e.empty()) {
      std::fprintf(stderr, "vclay: warning: %s (no autosave)\n", e.c_str());
      autosaver.reset();
    }
  }
  if (record.is_open()) {
    int w, h;
    glfwGetWindowSize(window, &w, &h);
    record << events_header(w, h, rate) << "\n";
  }

  std::uint64_t shown_version = 0;
  std::size_t next_event = 0;
  double replay_clock = 0.0;
  bool replay_done = false, replay_finished = false, quit = false, ask_quit = false, ask_save = false;
  bool ask_recover = recoverable && !o.recover, ask_discard = false, ask_new = false, printed_ready = false,
       was_busy = false;
  int frames_left = 3;                // frames still to draw before waiting
  std::uint64_t drawn_count = 0;      // the publication the last frame showed
  int drawn_w = 0, drawn_h = 0;
  std::size_t shown_undo = 0, shown_redo = 0;
  ToolKind shown_tool = ToolKind::Grab;
  std::function<void()> after_discard;  // what "discard the unsaved changes?" leads to
  FileDialog dialog;
  enum class DialogFor { None, Open, SaveAs, Export, Import } dialog_for = DialogFor::None;
  int import_grid = std::max({g.size.x, g.size.y, g.size.z});
  int new_size = 48;
  float new_cell = 1.0f;
  // Latency (realtime replays): commands numbered, inputs waiting for a frame that shows them.
  std::uint64_t command_seq = 0, shown_seq = 0;
  struct Waiting {
    std::uint64_t seq;
    Clock::time_point input;
  };
  std::vector<Waiting> waiting;
  std::vector<double> latencies_ms;
  Clock::time_point replay_start{}, replay_end{};
  long frames_in_replay = 0;
  std::vector<double> frame_ms;  // drawing and presenting each frame (upload, draw, swap, glFinish)
  int steps_at_start = 0, steps_at_end = 0;
  std::string message;
  double fps = 0.0;
  auto last_frame = Clock::now();
  const glm::dvec3 extent_lo(0.0);

  auto remember = [&](const std::string& path) {
    if (replay) return;
    settings.add_recent(path);
    if (std::string e = save_settings(settings, settings_file); !e.empty())
      std::fprintf(stderr, "vclay: warning: %s\n", e.c_str());
  };
  auto saved = [&](const std::string& path, const std::string& err) {
    message = err.empty() ? "saved " + path : "save failed: " + err;
    if (!err.empty()) {
      std::fprintf(stderr, "vclay: error: %s\n", err.c_str());
      return;
    }
    doc_path = path;
    say("saved " + path);
    if (autosaver) {
      autosaver->discard();
      autosaver->set_source(path);
    }
    remember(path);
  };
  // The clay is copied under the simulation's lock; the write (atomic) runs on the job's
  // thread unless `wait` (the end of a replay).
  auto save_to = [&](const std::string& path, bool wait = false) -> bool {
    if (wait) {
      auto [copy, changes] = sim.copy_state();
      const std::string err = save_document(copy, path, sim.extras());
      if (err.empty()) sim.mark_saved_if(changes);
      saved(path, err);
      return err.empty();
    }
    if (job.running()) {
      message = "busy: " + job.label();
      return false;
    }
    job_done = [&saved, path](const std::string& err) { saved(path, err); };
    job.start("Saving " + path, false, [&sim, path](Progress& progress) {
      auto [copy, changes] = sim.copy_state();
      const DocumentExtras extras = sim.extras();
      progress.set(0.1f);
      std::string err = save_document(copy, path, extras);
      if (err.empty()) sim.mark_saved_if(changes);
      progress.set(1.0f);
      return err;
    });
    return true;
  };
  // The view follows a new grid.
  auto adopt_view = [&](const State& st) {
    g = st.grid;
    extent = glm::dvec3(g.size) * g.cell;
    view.floor_centre = 0.5 * extent;
    view.floor_spacing = kBlock * g.cell;
    view.floor_extent = 1.5 * std::max({extent.x, extent.y, extent.z});
    glm::dvec3 lo, hi;
    clay_bounds(st, lo, hi);
    ctl.camera.frame(lo, hi);
  };
  // Another piece in the window: the view follows its grid.
  auto show_piece = [&](State st, const Params& prm, std::vector<Tool> tls, const std::string& title_path) {
    adopt_view(st);
    base_params = prm;
    base_tools = tls;
    sim.reset(Sculpt(std::move(st), prm, std::move(tls)));
    const std::string t = "vclay sculpt — " + (title_path.empty() ? std::string("new piece") : title_path);
    glfwSetWindowTitle(window, t.c_str());
    if (autosaver) {
      autosaver->discard();
      autosaver->set_source(title_path);
    }
  };
  // Opening a document or a scene: read on the job's thread, shown when read.
  auto open_file = [&](const std::string& path) {
    if (job.running()) {
      message = "busy: " + job.label();
      return;
    }
    auto loaded = std::make_shared<std::optional<ClayFile>>();
    job_done = [&, loaded, path](const std::string& err) {
      if (!err.empty()) {
        message = "open failed: " + err;
        std::fprintf(stderr, "vclay: error: %s\n", err.c_str());
        return;
      }
      ClayFile& cf = **loaded;
      doc_path = cf.is_scene ? std::string() : path;
      show_piece(std::move(cf.state), cf.params, std::move(cf.tools), path);
      message = "opened " + path;
      say("opened " + path);
      remember(path);
    };
    job.start("Opening " + path, false, [loaded, path](Progress&) -> std::string {
      Result<ClayFile> f = load_clay_file(path);
      if (const InputError* e = std::get_if<InputError>(&f)) return e->text();
      *loaded = std::move(std::get<ClayFile>(f));
      return "";
    });
  };
  // The crash's autosave, loaded on the job's thread; the work stays unsaved (and autosaved).
  auto recover = [&](const AutosaveInfo& a) {
    auto loaded = std::make_shared<std::optional<ClayFile>>();
    job_done = [&, loaded, a](const std::string& err) {
      if (!err.empty()) {
        message = "recovery failed: " + err;
        std::fprintf(stderr, "vclay: error: %s\n", err.c_str());
        return;
      }
      // The autosave's parameters and tools (the base, the pins) when it has them (every
      // autosave written since they are kept), else the session's.
      ClayFile& cf = **loaded;
      const bool extras = cf.params_saved;
      show_piece(std::move(cf.state), extras ? cf.params : base_params, extras ? std::move(cf.tools) : base_tools, a.source);
      if (doc_path.empty() && has_extension(a.source, {".vdb"})) doc_path = a.source;
      sim.mark_dirty();
      remove_autosave(a);
      message = "recovered the autosave from " + format_time(a.time);
      say("recovered " + a.path);
    };
    job.start("Recovering " + a.path, false, [loaded, a](Progress&) -> std::string {
      Result<ClayFile> f = load_clay_file(a.path);
      if (const InputError* e = std::get_if<InputError>(&f)) return e->text();
      *loaded = std::move(std::get<ClayFile>(f));
      return "";
    });
  };
  if (recoverable && o.recover) recover(*recoverable);
  // Export: the shown surface, scaled to millimetres for printing, written on the job's thread.
  auto export_to = [&](const std::string& path) {
    const std::optional<MeshFormat> format = mesh_format_of(path);
    if (!format) {
      message = path + ": not a mesh file (.ply, .obj, .stl, .glb)";
      return;
    }
    const Published p = sim.published();
    if (!p.mesh || p.mesh->vertex_count() == 0) {
      message = "nothing to export: no clay";
      return;
    }
    const double mm = settings.export_mm_for(doc_path);
    const double scale = mm / g.cell;  // world units → millimetres
    job_done = [&, path](const std::string& err) {
      message = err.empty() ? "exported " + path : "export failed: " + err;
      if (err.empty()) say("exported " + path);
      else std::fprintf(stderr, "vclay: error: %s\n", err.c_str());
    };
    job.start("Exporting " + path, false, [mesh = p.mesh, path, format, scale](Progress& progress) {
      SurfaceMesh m = *mesh;
      for (glm::vec3& v : m.positions) v = glm::vec3(glm::dvec3(v) * scale);
      progress.set(0.3f);
      return write_mesh(m, path, *format);
    });
  };
  // Import: the mesh read, fitted and voxelised on the job's thread (Cancel between the stages),
  // then the clay replaced as one undoable edit.
  auto import_from = [&](const std::string& path) {
    if (job.running()) {
      message = "busy: " + job.label();
      return;
    }
    auto made = std::make_shared<std::optional<State>>();
    const int grid_cells = import_grid;
    job_done = [&, made, path](const std::string& err) {
      if (!err.empty()) {
        message = "import failed: " + err;
        std::fprintf(stderr, "vclay: error: %s\n", err.c_str());
        return;
      }
      State st = std::move(**made);
      adopt_view(st);
      const std::string name = std::filesystem::path(path).filename().string();
      const bool undoable = sim.edit([&](Sculpt& sc) { return replace_clay(sc, st, "import " + name); });
      if (!undoable) sim.reset(Sculpt(std::move(st), base_params, {}));  // a session without replace_state
      message = "imported " + path;
      say("imported " + path);
    };
    job.start("Importing " + path, true, [made, path, grid_cells](Progress& progress) -> std::string {
      Result<ImportedMesh> mesh = read_mesh(path);
      if (const InputError* e = std::get_if<InputError>(&mesh)) return e->text();
      if (progress.cancelled()) return "cancelled";
      progress.set(0.3f);
      ImportFit fit;
      fit.grid = grid_cells;
      Result<FittedGrid> fitted = fit_grid(std::get<ImportedMesh>(mesh), fit);
      if (const InputError* e = std::get_if<InputError>(&fitted)) return e->text();
      if (progress.cancelled()) return "cancelled";
      progress.set(0.4f);
      const FittedGrid& f = std::get<FittedGrid>(fitted);
      // voxelising is most of an import: it reports how far it is and stops on Cancel
      Result<State> clay = mesh_to_clay(std::get<ImportedMesh>(mesh), f.grid, f.placement, {}, nullptr, [&progress](double done) {
        progress.set(0.4f + 0.6f * float(done));
        return progress.cancelled();
      });
      if (progress.cancelled()) return "cancelled";
      if (const InputError* e = std::get_if<InputError>(&clay)) return e->text();
      *made = std::move(std::get<State>(clay));
      progress.set(1.0f);
      return "";
    });
  };
  // An edit of the clay that may take long (paste, resample) on the job's thread, with the
  // progress box and Cancel. It holds the simulation while it runs (no step, no other edit:
  // the user's input waits in the queue), never the window, which draws from the published
  // surface. A cancel leaves the clay, the history and the unsaved flag exactly as before.
  auto edit_job = [&](const std::string& label, const std::string& what,
                      std::function<bool(Sculpt&, std::string*, Progress&)> f) {
    if (job.running()) {
      message = "busy: " + job.label();
      return;
    }
    job_done = [&, what](const std::string& err) {
      if (err.empty()) {
        message = what + " done";
        say(what + " done");
      } else {
        message = what + ": " + err;
        say(what + " " + (err == "cancelled" ? std::string("cancelled") : "failed: " + err));
      }
    };
    job.start(label, true, [&sim, f = std::move(f)](Progress& progress) -> std::string {
      std::string err;
      const bool ok = sim.edit([&](Sculpt& sc) { return f(sc, &err, progress); });
      return ok ? std::string() : err.empty() ? std::string("failed") : err;
    });
  };
  // Asks before an action that would lose unsaved changes.
  auto unless_unsaved = [&](std::function<void()> action) {
    if (sim.published().dirty) {
      after_discard = std::move(action);
      ask_discard = true;
    } else {
      action();
    }
  };
  auto start_dir = [&] {
    namespace fs = std::filesystem;
    if (!doc_path.empty()) return fs::absolute(doc_path).parent_path().string();
    if (!settings.recent.empty()) return fs::path(settings.recent.front()).parent_path().string();
    std::error_code ec;
    return fs::current_path(ec).string();
  };
  const std::vector<FileDialog::Filter> doc_filters = {{"Documents and scenes (.vdb, .json)", {".vdb", ".json"}},
                                                       {"Documents (.vdb)", {".vdb"}},
                                                       {"Scenes (.json)", {".json"}},
                                                       {"All files", {}}};
  const std::vector<FileDialog::Filter> mesh_filters = {{"PLY (.ply)", {".ply"}},
                                                        {"OBJ (.obj)", {".obj"}},
                                                        {"STL (.stl)", {".stl"}},
                                                        {"glTF binary (.glb)", {".glb"}}};
  auto open_save_as = [&] {
    namespace fs = std::filesystem;
    dialog_for = DialogFor::SaveAs;
    dialog.extra = nullptr;
    dialog.open("Save as", FileDialog::Mode::Save, start_dir(),
                doc_path.empty() ? "sculpt.vdb" : fs::path(doc_path).filename().string(), {{"Documents (.vdb)", {".vdb"}}});
  };
  auto frame_all = [&] {
    const Published p = sim.published();
    glm::dvec3 lo(1e300), hi(-1e300);
    if (p.mesh && p.mesh->vertex_count() > 0) {
      for (const glm::vec3& v : p.mesh->positions) {
        lo = glm::min(lo, glm::dvec3(v));
        hi = glm::max(hi, glm::dvec3(v));
      }
    } else {
      lo = extent_lo;
      hi = extent;
    }
    ctl.camera.frame(lo, hi);
  };

  int exit_status = 0;
  while (!quit) {
    // Frames are drawn only when there is something new to show: input (for the view or the
    // panel), a publication from the simulation (a surface, the tool's ghost), a job's progress,
    // a replay's tick; then a few more, for ImGui to settle. Otherwise the window waits (the
    // simulation's publications and any input wake it), leaving the cores to the simulation.
    if (frames_left <= 0) {
      double wait = 0.1;
      if (realtime && !replay_done && next_event < replay->events.size() && replay_start != Clock::time_point{})
        wait = std::clamp(replay->events[next_event].t -
                              std::chrono::duration<double>(Clock::now() - replay_start).count(), 0.0, 0.1);
      if (wait > 0.0) glfwWaitEventsTimeout(wait);
      else glfwPollEvents();
    } else {
      glfwPollEvents();
    }
    if (glfwWindowShouldClose(window)) break;
    int win_w, win_h, fb_w, fb_h;
    glfwGetWindowSize(window, &win_w, &win_h);
    glfwGetFramebufferSize(window, &fb_w, &fb_h);

    // Input: the user's, or the recording's (one tick per frame).
    std::vector<InputEvent> events;
    double ray_w = win_w, ray_h = win_h;
    if (replay) {
      input.pending.clear();
      ray_w = replay->width;
      ray_h = replay->height;
      if (!replay_done && realtime) {
        if (replay_start == Clock::time_point{}) {
          replay_start = Clock::now();
          sim.record_timing(true);
          steps_at_start = sim.published().step;
        }
        replay_clock = std::chrono::duration<double>(Clock::now() - replay_start).count();
        while (next_event < replay->events.size() && replay->events[next_event].t <= replay_clock)
          events.push_back(replay->events[next_event++]);
      } else if (!replay_done) {
        replay_clock += 1.0 / rate;
        while (next_event < replay->events.size() && replay->events[next_event].t <= replay_clock)
          events.push_back(replay->events[next_event++]);
      }
    } else {
      events.swap(input.pending);
    }
    const Camera camera_before = ctl.camera;
    const Look look_before = view.look;
    for (const InputEvent& e : events) {
      if (replay && !realtime) sim.advance_to(e.t);
      if (record.is_open()) record << event_to_json(e) << "\n" << std::flush;
      const Clock::time_point input_time =
          realtime ? replay_start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(e.t))
                   : Clock::now();
      const Requests r = ctl.handle(e, ray_w, ray_h, [&](const Command& c) {
        sim.submit(c, ++command_seq);
        if (realtime && (c.type == Command::Begin || c.type == Command::Move)) waiting.push_back({command_seq, input_time});
      });
      if (r.frame) frame_all();
      if (r.toggle_look) view.look = view.look == Look::Studio ? Look::Matcap : Look::Studio;
      if (r.save) {
        if (!doc_path.empty()) save_to(doc_path, replay.has_value());
        else if (!replay) ask_save = true;
      }
      if (r.quit) {
        if (!replay && sim.published().dirty) ask_quit = true;
        else quit = true;
      }
    }
    if (replay && !replay_done && !realtime) {
      sim.advance_to(replay_clock);
      if (next_event == replay->events.size()) {
        sim.settle(1000);
        replay_done = true;
      }
    }
    if (realtime && !replay_done && next_event == replay->events.size() && !sim.published().busy &&
        (waiting.empty() || replay_clock > replay->events.back().t + 120.0)) {
      replay_done = true;
      replay_end = Clock::now();
      steps_at_end = sim.published().step;
    }

    if (std::optional<std::string> r = job.take_result(); r && job_done) std::exchange(job_done, nullptr)(*r);

    // Draw.
    const Published pub = sim.published();
    if (pub.size != g.size || pub.cell != g.cell) {
      // Another grid (a resample, or its undo): the status bar, the floor and the export follow.
      g.size = pub.size;
      g.cell = pub.cell;
      extent = glm::dvec3(g.size) * g.cell;
      view.floor_centre = 0.5 * extent;
      view.floor_spacing = kBlock * g.cell;
      view.floor_extent = 1.5 * std::max({extent.x, extent.y, extent.z});
    }
    if (was_busy && !pub.busy) say("at rest (step " + std::to_string(pub.step) + ")");
    was_busy = pub.busy;
    if (ctl.settings.kind != shown_tool) {
      shown_tool = ctl.settings.kind;
      say(std::string("tool ") + tool_name(shown_tool));
    }
    if (pub.undo != shown_undo || pub.redo != shown_redo) {
      say("history: undo " + std::to_string(pub.undo) + ", redo " + std::to_string(pub.redo));
      shown_undo = pub.undo;
      shown_redo = pub.redo;
    }
    // Something new to show?
    // Input for the panel (ImGui needs a few frames to show it) or a new window size: three
    // frames. A publication, a camera motion, a job's progress, a replay's tick: one. Input for
    // the 3D view that only sends commands (a stroke's motion) shows when the simulation
    // publishes its result, so it draws nothing by itself.
    const ImGuiIO& io = ImGui::GetIO();
    const bool camera_moved = ctl.camera.target != camera_before.target || ctl.camera.yaw != camera_before.yaw ||
                              ctl.camera.pitch != camera_before.pitch || ctl.camera.distance != camera_before.distance ||
                              view.look != look_before;
    if ((input.any && (io.WantCaptureMouse || io.WantCaptureKeyboard || !input.held)) || fb_w != drawn_w ||
        fb_h != drawn_h || !printed_ready || ask_save)
      frames_left = std::max(frames_left, 3);
    else if (pub.count != drawn_count || camera_moved || job.running() || (replay && !realtime) ||
             (replay_done && !replay_finished))
      frames_left = std::max(frames_left, 1);
    input.any = false;
    if (frames_left <= 0) continue;
    --frames_left;
    drawn_count = pub.count;
    drawn_w = fb_w;
    drawn_h = fb_h;
    const Clock::time_point frame_start = Clock::now();
    if (pub.version != shown_version && pub.mesh) {
      renderer->set_mesh(*pub.mesh);
      shown_version = pub.version;
      shown_seq = pub.seq;
    }
    // A rim drag's preview: the clay drawn turned about the turntable's axis.
    view.clay_model = glm::mat4(1.0f);
    if (pub.turn != 0.0) {
      const glm::vec3 axis(float(pub.turn_axis.x), float(pub.turn_axis.y), 0.0f);
      view.clay_model = glm::translate(glm::mat4(1.0f), axis) *
                        glm::rotate(glm::mat4(1.0f), float(pub.turn * 3.14159265358979323846 / 180.0), glm::vec3(0, 0, 1)) *
                        glm::translate(glm::mat4(1.0f), -axis);
    }
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    renderer->draw(ctl.camera, fb_w, fb_h, view, pub.ghosts);

    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    float menu_h = 0.0f;
    if (ImGui::BeginMainMenuBar()) {
      menu_h = ImGui::GetWindowSize().y;
      if (ImGui::BeginMenu("File")) {
        const bool idle = !job.running() && !replay;
        if (ImGui::MenuItem("New piece...", nullptr, false, idle)) unless_unsaved([&] { ask_new = true; });
        if (ImGui::MenuItem("Open...", "Ctrl+O", false, idle)) {
          unless_unsaved([&] {
            dialog_for = DialogFor::Open;
            dialog.extra = nullptr;
            dialog.open("Open", FileDialog::Mode::Open, start_dir(), "", doc_filters);
          });
        }
        if (ImGui::MenuItem("Save", "Ctrl+S", false, idle)) {
          if (!doc_path.empty()) save_to(doc_path);
          else open_save_as();
        }
        if (ImGui::MenuItem("Save as...", nullptr, false, idle)) open_save_as();
        if (ImGui::MenuItem("Export...", nullptr, false, idle)) {
          namespace fs = std::filesystem;
          dialog_for = DialogFor::Export;
          dialog.open("Export the surface", FileDialog::Mode::Save, start_dir(),
                      (doc_path.empty() ? std::string("sculpt") : fs::path(doc_path).stem().string()) + ".ply", mesh_filters);
          dialog.extra = [&] {
            float mm = float(settings.export_mm_for(doc_path));
            ImGui::SetNextItemWidth(160);
            if (ImGui::InputFloat("Cell size (mm)", &mm, 0.1f, 1.0f, "%.3f") && mm > 0.0f) {
              if (doc_path.empty()) settings.default_export_mm = mm;
              else settings.export_mm[doc_path] = mm;
              save_settings(settings, settings_file);
            }
            glm::dvec3 lo, hi;
            const Published cur = sim.published();
            if (cur.mesh && cur.mesh->vertex_count() > 0) {
              lo = glm::dvec3(1e300);
              hi = glm::dvec3(-1e300);
              for (const glm::vec3& v : cur.mesh->positions) {
                lo = glm::min(lo, glm::dvec3(v));
                hi = glm::max(hi, glm::dvec3(v));
              }
              const glm::dvec3 size = (hi - lo) * double(mm) / g.cell;
              ImGui::SameLine();
              ImGui::Text("piece: %.1f x %.1f x %.1f mm", size.x, size.y, size.z);
            }
          };
        }
        if (ImGui::MenuItem("Import mesh...", nullptr, false, idle)) {
          dialog_for = DialogFor::Import;
          dialog.open("Import a mesh as clay", FileDialog::Mode::Open, start_dir(), "",
                      {{"Meshes (.obj, .ply, .stl, .gltf, .glb)", {".obj", ".ply", ".stl", ".gltf", ".glb"}}, {"All files", {}}});
          dialog.extra = [&] {
            ImGui::SetNextItemWidth(200);
            ImGui::SliderInt("Grid (cells along the longest side + 8)", &import_grid, 24, 512);
          };
        }
        if (ImGui::BeginMenu("Recent files", idle && !settings.recent.empty())) {
          for (const std::string& f : settings.recent) {
            if (ImGui::MenuItem(f.c_str())) {
              const std::string path = f;
              unless_unsaved([&open_file, path] { open_file(path); });
            }
          }
          ImGui::EndMenu();
        }
        ImGui::Separator();
        if (ImGui::MenuItem("Quit", "Ctrl+Q")) {
          if (sim.published().dirty) ask_quit = true;
          else quit = true;
        }
        ImGui::EndMenu();
      }
      ImGui::EndMainMenuBar();
    }
    const float panel_w = 250.0f, status_h = 28.0f;
    ImGui::SetNextWindowPos(ImVec2(0, menu_h));
    ImGui::SetNextWindowSize(ImVec2(panel_w, float(win_h) - status_h - menu_h));
    ImGui::Begin("Tools", nullptr, ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse);
    ToolSettings s = ctl.settings;
    int kind = int(s.kind), shape = int(s.shape);
    ImGui::Text("Tool");
    for (int i = 0; i < kToolCount; ++i) {
      if (i % 2) ImGui::SameLine(120);
      ImGui::RadioButton(kToolLabels[i], &kind, i);
    }
    ImGui::Separator();
    ImGui::Combo("Shape", &shape, kShapeLabels, 4);
    float size = float(s.size), strength = float(s.strength);
    ImGui::SliderFloat("Size", &size, 0.5f, 32.0f, "%.1f cells");
    ImGui::SliderFloat("Strength", &strength, 0.0f, 1.0f, "%.2f");
    float colour[3] = {s.colour.r, s.colour.g, s.colour.b};
    ImGui::ColorEdit3("Paint", colour);
    s.kind = ToolKind(kind);
    s.shape = ShapeKind(shape);
    s.size = size;
    s.strength = strength;
    s.colour = glm::vec3(colour[0], colour[1], colour[2]);
    // Symmetry: mirror planes through the grid's centre, radial copies about an axis.
    ImGui::Separator();
    ImGui::Text("Symmetry");
    ImGui::Checkbox("X", &s.symmetry.mirror[0]);
    ImGui::SameLine();
    ImGui::Checkbox("Y", &s.symmetry.mirror[1]);
    ImGui::SameLine();
    ImGui::Checkbox("Z", &s.symmetry.mirror[2]);
    ImGui::SliderInt("Radial", &s.symmetry.radial, 1, 16, s.symmetry.radial > 1 ? "%d copies" : "off");
    if (s.symmetry.radial > 1) {
      const char* axes[] = {"x", "y", "z"};
      ImGui::Combo("Axis", &s.symmetry.radial_axis, axes, 3);
    }
    // Turntable: `,` / `.` turn by the step; 90° turns are exact, others resample the clay.
    ImGui::Separator();
    {
      float turn_step = float(s.turn_step);
      ImGui::SliderFloat("Turn step", &turn_step, 5.0f, 180.0f, "%.0f deg");
      s.turn_step = std::round(turn_step);
      auto turn = [&](double a) {
        Command c = command_of(Command::Turn);
        c.angle = a;
        sim.submit(c);
      };
      if (ImGui::Button("Turn left")) turn(-s.turn_step);
      ImGui::SameLine();
      if (ImGui::Button("Turn right")) turn(s.turn_step);
    }
    // Pins: placed with the Pin tool; Shift-click adds to the selection; Delete removes.
    {
      ImGui::Text("Pins: %zu (%zu selected)", pub.pins, pub.pins_selected);
      if (pub.pins_selected > 0) {
        ImGui::SameLine();
        if (ImGui::Button("Delete")) sim.submit(command_of(Command::DeletePins));
      }
    }
    // Copy / paste of a box of cells, resample.
    ImGui::Separator();
    {
      static int box_lo[3] = {0, 0, 0}, box_hi[3] = {16, 16, 16}, paste_at[3] = {0, 0, 0};
      static Clip clip;
      static float resample_cell = 0.5f;
      ImGui::InputInt3("Box from", box_lo);
      ImGui::InputInt3("Box to", box_hi);
      // While a job runs (it may hold the simulation: a paste, a resample) the edits wait.
      const bool free = !job.running();
      if (!free) ImGui::BeginDisabled();
      if (ImGui::Button("Copy box")) {
        clip = sim.with_sculpt([&](Sculpt& sc) {
          return sc.copy({box_lo[0], box_lo[1], box_lo[2]}, {box_hi[0], box_hi[1], box_hi[2]});
        });
        message = clip.empty() ? "the box holds no cells" : "copied " + std::to_string(clip.size.x) + "x" + std::to_string(clip.size.y) + "x" + std::to_string(clip.size.z);
      }
      ImGui::InputInt3("Paste at", paste_at);
      if (!clip.empty() && ImGui::Button("Paste")) edit_job("Pasting", "paste", [at = glm::ivec3(paste_at[0], paste_at[1], paste_at[2])](
                                                                        Sculpt& sc, std::string* err, Progress& pr) {
        return sc.paste(clip, at, err, &pr);
      });
      ImGui::InputFloat("New cell", &resample_cell, 0.05f, 0.25f, "%.3f");
      auto resample = [&](double cell) {
        edit_job("Resampling to cells of " + std::to_string(cell), "resample",
                 [cell](Sculpt& sc, std::string* err, Progress& pr) { return sc.resample_to(cell, err, &pr); });
      };
      if (ImGui::Button("Resample")) resample(resample_cell);
      ImGui::SameLine();
      if (ImGui::Button("Finer x2")) resample(pub.cell / 2);
      ImGui::SameLine();
      if (ImGui::Button("Coarser")) resample(pub.cell * 2);
      if (!free) ImGui::EndDisabled();
    }
    if (!(s == ctl.settings) && !replay) {
      InputEvent e;
      e.type = InputEvent::Set;
      e.t = now_s();
      e.settings = s;
      if (record.is_open()) record << event_to_json(e) << "\n" << std::flush;
      ctl.handle(e, ray_w, ray_h, [&](const Command& c) { sim.submit(c, ++command_seq); });
    }
    ImGui::Separator();
    int look = int(view.look);
    ImGui::Text("Look");
    ImGui::RadioButton("Studio", &look, 0);
    ImGui::SameLine();
    ImGui::RadioButton("Matcap", &look, 1);
    view.look = Look(look);
    ImGui::Checkbox("Floor grid", &view.floor);
    ImGui::Separator();
    if (ImGui::Button("Undo")) sim.submit(command_of(Command::Undo));
    ImGui::SameLine();
    if (ImGui::Button("Redo")) sim.submit(command_of(Command::Redo));
    ImGui::SameLine();
    if (ImGui::Button("Frame")) frame_all();
    if (ImGui::Button("Save")) {
      if (!doc_path.empty()) save_to(doc_path);
      else ask_save = true;
    }
    ImGui::TextDisabled("undo %zu, redo %zu", pub.undo, pub.redo);
    ImGui::Separator();
    ImGui::TextWrapped(
        "Left drag: tool. Middle drag or Alt+left: orbit, Shift: pan. Wheel: zoom. F: frame all. [ ]: size. 1-9, 0: tools. "
        "Twist: wheel or Ctrl+drag while held. Pin: click the clay to place, click a pin to select (Shift adds) and drag; "
        "Delete removes. , / .: turntable. M: look. Ctrl+Z / Ctrl+Shift+Z: undo / redo. Ctrl+S: save. Ctrl+Q: quit.");
    if (!message.empty()) ImGui::TextWrapped("%s", message.c_str());
    ImGui::End();

    ImGui::SetNextWindowPos(ImVec2(0, float(win_h) - status_h));
    ImGui::SetNextWindowSize(ImVec2(float(win_w), status_h));
    ImGui::Begin("status", nullptr,
                 ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoSavedSettings |
                     ImGuiWindowFlags_NoBringToFrontOnFocus);
    ImGui::Text("%.0f fps | %.0f steps/s%s | grid %dx%dx%d, cell %.3g | mass %.2f | step %d | %s r=%.1f%s%s", fps,
                pub.busy ? sim.steps_per_second() : 0.0, pub.busy ? "" : " (at rest)", g.size.x, g.size.y, g.size.z, g.cell,
                pub.mass, pub.step, tool_name(ctl.settings.kind), ctl.settings.size, pub.dirty ? " | unsaved" : "",
                replay ? " | replay" : "");
    ImGui::End();

    if (ask_save) {
      ask_save = false;
      open_save_as();
    }
    if (std::optional<std::string> chosen = dialog.draw()) {
      switch (dialog_for) {
        case DialogFor::Open: open_file(*chosen); break;
        case DialogFor::SaveAs: save_to(*chosen); break;
        case DialogFor::Export: export_to(*chosen); break;
        case DialogFor::Import: import_from(*chosen); break;
        case DialogFor::None: break;
      }
      dialog_for = DialogFor::None;
    }
    if (ask_new) ImGui::OpenPopup("New piece");
    if (ImGui::BeginPopupModal("New piece", nullptr, ImGuiWindowFlags_AlwaysAutoResize)) {
      ImGui::Text("A ball of clay on a base.");
      ImGui::SliderInt("Grid (cells across)", &new_size, 16, 256);
      ImGui::InputFloat("Cell size", &new_cell, 0.1f, 1.0f, "%.3f");
      const int nz = int(std::ceil(new_size * 44.0 / 48.0));
      ImGui::TextDisabled("%d x %d x %d cells, %.1f MB", new_size, new_size, nz, double(new_size) * new_size * nz * 20.0 / 1e6);
      if (ImGui::Button("Create") && new_cell > 0.0f) {
        Result<Scene> sc = parse_scene(new_piece_json(ball_on_base(new_size, new_cell)), "new piece");
        if (const Scene* scene = std::get_if<Scene>(&sc)) {
          doc_path = o.save_to;
          show_piece(build_state(*scene), scene->params, scene->tools, "");
          say("new piece " + std::to_string(new_size));
        } else {
          message = std::get<InputError>(sc).text();
        }
        ask_new = false;
        ImGui::CloseCurrentPopup();
      }
      ImGui::SameLine();
      if (ImGui::Button("Cancel")) {
        ask_new = false;
        ImGui::CloseCurrentPopup();
      }
      ImGui::EndPopup();
    }
    if (ask_discard) ImGui::OpenPopup("Unsaved changes");
    if (ImGui::BeginPopupModal("Unsaved changes", nullptr, ImGuiWindowFlags_AlwaysAutoResize)) {
      ImGui::Text("There are unsaved changes. Discard them?");
      if (ImGui::Button("Discard")) {
        ask_discard = false;
        ImGui::CloseCurrentPopup();
        if (after_discard) std::exchange(after_discard, nullptr)();
      }
      ImGui::SameLine();
      if (ImGui::Button("Cancel")) {
        ask_discard = false;
        after_discard = nullptr;
        ImGui::CloseCurrentPopup();
      }
      ImGui::EndPopup();
    }
    if (ask_recover && !job.running()) ImGui::OpenPopup("Recover?");
    if (ImGui::BeginPopupModal("Recover?", nullptr, ImGuiWindowFlags_AlwaysAutoResize)) {
      ImGui::Text("Recover the autosave from %s?", format_time(recoverable->time).c_str());
      if (!recoverable->source.empty()) ImGui::TextDisabled("of %s", recoverable->source.c_str());
      ImGui::TextDisabled("vclay did not exit cleanly; this is its last autosave.");
      if (ImGui::Button("Recover")) {
        ask_recover = false;
        ImGui::CloseCurrentPopup();
        recover(*recoverable);
      }
      ImGui::SameLine();
      if (ImGui::Button("Discard")) {
        ask_recover = false;
        ImGui::CloseCurrentPopup();
        remove_autosave(*recoverable);
        say("discarded " + recoverable->path);
      }
      ImGui::EndPopup();
    }
    if (job.running()) {
      // A long operation: its progress, with Cancel when it can stop.
      ImGui::SetNextWindowPos(ImVec2(float(win_w) - 330.0f, float(win_h) - status_h - 80.0f));
      ImGui::SetNextWindowSize(ImVec2(320.0f, 0.0f));
      ImGui::Begin("progress", nullptr, ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoSavedSettings);
      ImGui::TextWrapped("%s", job.label().c_str());
      const float f = job.progress()->fraction.load();
      if (f >= 0.0f) ImGui::ProgressBar(f);
      else ImGui::ProgressBar(float(std::fmod(glfwGetTime(), 1.0)), ImVec2(-1, 0), "working");
      if (job.cancellable() && ImGui::Button("Cancel")) job.progress()->cancel = true;
      ImGui::End();
    }
    if (ask_quit) ImGui::OpenPopup("Quit?");
    if (ImGui::BeginPopupModal("Quit?", nullptr, ImGuiWindowFlags_AlwaysAutoResize)) {
      ImGui::Text("There are unsaved changes.");
      if (ImGui::Button("Quit without saving")) quit = true;
      ImGui::SameLine();
      if (ImGui::Button("Cancel")) {
        ask_quit = false;
        ImGui::CloseCurrentPopup();
      }
      ImGui::EndPopup();
    }
    ImGui::Render();
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());

    if (replay_done && !replay_finished) {
      if (!o.screenshot.empty()) {
        std::vector<std::uint8_t> px(std::size_t(fb_w) * fb_h * 4), flipped(px.size());
        glPixelStorei(GL_PACK_ALIGNMENT, 1);
        glReadBuffer(GL_BACK);
        glReadPixels(0, 0, fb_w, fb_h, GL_RGBA, GL_UNSIGNED_BYTE, px.data());
        const std::size_t row = std::size_t(fb_w) * 4;
        for (int y = 0; y < fb_h; ++y) std::memcpy(&flipped[y * row], &px[(fb_h - 1 - y) * row], row);
        if (std::string e = write_png(o.screenshot, fb_w, fb_h, flipped); !e.empty()) {
          std::fprintf(stderr, "vclay: error: %s\n", e.c_str());
          exit_status = 1;
        }
      }
      if (!o.save_to.empty() && !save_to(o.save_to, true)) exit_status = 1;
      if (realtime) {
        const double seconds = std::chrono::duration<double>(replay_end - replay_start).count();
        const std::size_t inputs = latencies_ms.size();
        const double mean = inputs ? std::accumulate(latencies_ms.begin(), latencies_ms.end(), 0.0) / double(inputs) : 0.0;
        const double median = quantile(latencies_ms, 0.5), p90 = quantile(latencies_ms, 0.9),
                     p99 = quantile(latencies_ms, 0.99), worst = latencies_ms.empty() ? 0.0 : latencies_ms.back();
        const double fps_replay = seconds > 0 ? double(frames_in_replay) / seconds : 0.0;
        const double sps = seconds > 0 ? double(steps_at_end - steps_at_start) / seconds : 0.0;
        // Where the time goes: the simulation's steps and surface updates, the window's frames.
        auto [step_ms, mesh_ms] = sim.timings();
        const std::size_t steps_timed = step_ms.size(), meshes = mesh_ms.size();
        const double step_med = quantile(step_ms, 0.5), step_max = step_ms.empty() ? 0.0 : step_ms.back();
        const double mesh_med = quantile(mesh_ms, 0.5), frame_med = quantile(frame_ms, 0.5);
        char json[1536];
        std::snprintf(json, sizeof json,
                      "{\"grid\": [%d, %d, %d], \"inputs\": %zu, \"unanswered\": %zu, \"seconds\": %.3f, \"frames\": %ld, "
                      "\"fps\": %.2f, \"steps_per_s\": %.2f, \"latency_ms\": {\"mean\": %.2f, \"median\": %.2f, "
                      "\"p90\": %.2f, \"p99\": %.2f, \"max\": %.2f}, \"steps\": %zu, \"step_ms\": {\"median\": %.2f, "
                      "\"max\": %.2f}, \"surface_updates\": %zu, \"surface_ms_median\": %.2f, \"frame_ms_median\": %.2f, "
                      "\"rate\": %.1f, \"window\": [%d, %d]}\n",
                      g.size.x, g.size.y, g.size.z, inputs, waiting.size(), seconds, frames_in_replay, fps_replay, sps, mean,
                      median, p90, p99, worst, steps_timed, step_med, step_max, meshes, mesh_med, frame_med, rate, fb_w, fb_h);
        if (std::string e = write_file_atomic(o.latency_report, json); !e.empty()) {
          std::fprintf(stderr, "vclay: error: %s\n", e.c_str());
          exit_status = 1;
        }
        char line[512];
        std::snprintf(line, sizeof line,
                      "latency over %zu inputs: median %.1f ms, p90 %.1f ms, max %.1f ms; %.1f frames/s, %.1f steps/s "
                      "(grid %dx%dx%d, %dx%d window); step %.1f ms, surface %.1f ms, frame %.1f ms (medians)",
                      inputs, median, p90, worst, fps_replay, sps, g.size.x, g.size.y, g.size.z, fb_w, fb_h, step_med, mesh_med,
                      frame_med);
        say(line);
      }
      if (o.exit_after_replay) quit = true;
      replay_finished = true;
    }
    glfwSwapBuffers(window);
    if (realtime && !replay_done && replay_start != Clock::time_point{}) {
      // Presented: the inputs this frame's surface reflects have their latency.
      glFinish();
      const Clock::time_point shown = Clock::now();
      ++frames_in_replay;
      frame_ms.push_back(std::chrono::duration<double, std::milli>(shown - frame_start).count());
      std::erase_if(waiting, [&](const Waiting& w) {
        if (w.seq > shown_seq) return false;
        latencies_ms.push_back(std::chrono::duration<double, std::milli>(shown - w.input).count());
        return true;
      });
    }
    if (!printed_ready) {
      printed_ready = true;
      say("ready");
    }

    const auto now = Clock::now();
    const double dt = std::chrono::duration<double>(now - last_frame).count();
    last_frame = now;
    fps = fps == 0.0 ? 1.0 / std::max(dt, 1e-6) : 0.9 * fps + 0.1 / std::max(dt, 1e-6);
  }

  job.wait();
  if (std::optional<std::string> r = job.take_result(); r && job_done) job_done(*r);
  sim.stop();
  if (autosaver) autosaver->finish();  // a clean exit: no autosave left to recover
  g_input = nullptr;
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  renderer.reset();
  glfwDestroyWindow(window);
  glfwTerminate();
  return exit_status;
}

}  // namespace vclay::app
