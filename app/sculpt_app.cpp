#include "app/sculpt_app.h"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <thread>
#include <epoxy/gl.h>
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>

#include "app/clay_file.h"
#include "app/offscreen.h"
#include "app/renderer.h"
#include "app/sculpt.h"
#include "vclay/document.h"
#include "vclay/measure.h"
#include "vclay/scene.h"
#include "vclay/surface.h"

namespace vclay::app {
namespace {

using Clock = std::chrono::steady_clock;

// What the simulation shows the window after a tick.
struct Published {
  std::shared_ptr<const SurfaceMesh> mesh;
  std::uint64_t version = 0;
  std::vector<Ghost> ghosts;
  double mass = 0.0;
  int step = 0;
  bool busy = false, dirty = false;
  std::size_t undo = 0, redo = 0;
};

// The simulation: a Sculpt, its mesher, and (live) a thread stepping at a fixed rate while
// there is something to do, idle otherwise. Synchronous for replays: ticks follow event times.
class Simulation {
 public:
  Simulation(Sculpt sculpt, double rate) : sculpt_(std::move(sculpt)), rate_(rate) { publish(true); }
  ~Simulation() { stop(); }

  void start_thread() { thread_ = std::thread([this] { loop(); }); }
  void stop() {
    if (!thread_.joinable()) return;
    {
      std::lock_guard lock(queue_mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }

  // Live: queued for the next tick. Synchronous: applied now.
  void submit(const Command& c) {
    if (!thread_.joinable()) {
      std::lock_guard lock(mutex_);
      apply(c);
      publish(false);
      return;
    }
    {
      std::lock_guard lock(queue_mutex_);
      queue_.push_back(c);
    }
    cv_.notify_all();
  }

  // Synchronous: runs the ticks due by time t (seconds since the start).
  void advance_to(double t) {
    while ((ticks_ + 1) / rate_ <= t + 1e-9) {
      ++ticks_;
      std::lock_guard lock(mutex_);
      tick();
    }
  }
  // Synchronous: runs ticks until the clay rests (at most `limit`); returns the time reached.
  double settle(int limit) {
    for (int i = 0; i < limit; ++i) {
      std::lock_guard lock(mutex_);
      if (!sculpt_.busy()) break;
      ++ticks_;
      tick();
    }
    return ticks_ / rate_;
  }

  Published published() {
    std::lock_guard lock(pub_mutex_);
    return pub_;
  }
  double steps_per_second() const { return sps_.load(); }

  // Runs `f` on the sculpt between ticks.
  template <class F>
  auto with_sculpt(F&& f) {
    std::lock_guard lock(mutex_);
    return f(sculpt_);
  }

 private:
  void apply(const Command& c) {
    const std::uint64_t before = sculpt_.edits();
    sculpt_.apply(c);
    if (sculpt_.edits() != before) mesh_stale_ = true;
  }

  void tick() {
    if (sculpt_.busy()) {
      sculpt_.step();
      mesh_stale_ = true;
      const auto now = Clock::now();
      steps_in_second_++;
      if (now - second_start_ > std::chrono::seconds(1)) {
        sps_ = steps_in_second_ / std::chrono::duration<double>(now - second_start_).count();
        steps_in_second_ = 0;
        second_start_ = now;
      }
    }
    publish(false);
  }

  void publish(bool force) {
    Published p;
    const State& s = sculpt_.state();
    if (mesh_stale_ || force) {
      p.mesh = std::make_shared<SurfaceMesh>(mesher_.update(s));
      mesh_stale_ = false;
      p.mass = total_mass(s);
      std::lock_guard lock(pub_mutex_);
      p.version = pub_.version + 1;
    } else {
      std::lock_guard lock(pub_mutex_);
      p.mesh = pub_.mesh;
      p.version = pub_.version;
      p.mass = pub_.mass;
    }
    for (const Tool& t : sculpt_.fixed_tools()) p.ghosts.push_back({t.shape, pose_at(t, s.step)});
    auto tinted = [&](const Tool& t, float a) {
      Ghost g{t.shape, t.path.front().pose};
      g.colour = glm::vec4(0.55f, 0.75f, 1.0f, a);
      p.ghosts.push_back(g);
    };
    if (auto t = sculpt_.stroke_tool()) tinted(*t, 0.35f);
    else if (auto h = sculpt_.hover_tool()) tinted(*h, 0.18f);
    p.step = s.step;
    p.busy = sculpt_.busy();
    p.dirty = sculpt_.dirty();
    p.undo = sculpt_.undo_depth();
    p.redo = sculpt_.redo_depth();
    std::lock_guard lock(pub_mutex_);
    pub_ = std::move(p);
  }

  void loop() {
    const double period = 1.0 / rate_;
    auto next = Clock::now();
    for (;;) {
      std::deque<Command> cmds;
      {
        std::unique_lock lock(queue_mutex_);
        bool busy;
        {
          std::lock_guard l(mutex_);
          busy = sculpt_.busy();
        }
        if (!busy && queue_.empty()) {
          cv_.wait(lock, [&] { return stop_ || !queue_.empty(); });  // idle at rest
          next = Clock::now();
        } else {
          cv_.wait_until(lock, next, [&] { return stop_; });
        }
        if (stop_) return;
        cmds.swap(queue_);
      }
      std::lock_guard lock(mutex_);
      for (const Command& c : cmds) apply(c);
      if (Clock::now() >= next) {
        tick();
        next += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(period));
        if (Clock::now() > next + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(period)))
          next = Clock::now();  // behind: do not try to catch up
      } else {
        publish(false);
      }
    }
  }

  Sculpt sculpt_;
  Mesher mesher_;
  double rate_;
  long ticks_ = 0;
  bool mesh_stale_ = true;
  std::mutex mutex_;        // the sculpt and the mesher
  std::mutex queue_mutex_;  // the commands
  std::condition_variable cv_;
  std::deque<Command> queue_;
  bool stop_ = false;
  std::thread thread_;
  std::mutex pub_mutex_;
  Published pub_;
  std::atomic<double> sps_{0.0};
  int steps_in_second_ = 0;
  Clock::time_point second_start_ = Clock::now();
};

// The window's input, turned into events (time since the start) unless ImGui takes it.
struct WindowInput {
  std::vector<InputEvent> pending;
  double t0 = 0.0;
  bool held = false;  // a button is down in the 3D view
};
WindowInput* g_input = nullptr;

double now_s() { return glfwGetTime() - (g_input ? g_input->t0 : 0.0); }

void on_cursor(GLFWwindow*, double x, double y) {
  if (!g_input) return;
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
  if (!g_input || ImGui::GetIO().WantCaptureMouse) return;
  InputEvent e;
  e.type = InputEvent::Wheel;
  e.t = now_s();
  e.x = dx;
  e.y = dy;
  g_input->pending.push_back(e);
}
void on_key(GLFWwindow*, int key, int, int action, int mods) {
  if (!g_input || ImGui::GetIO().WantCaptureKeyboard) return;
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

const char* kToolLabels[] = {"Grab", "Press", "Paint colour", "Add", "Carve"};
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
  glfwSwapInterval(replay ? 0 : 1);

  WindowInput input;
  input.t0 = glfwGetTime();
  g_input = &input;
  glfwSetCursorPosCallback(window, on_cursor);
  glfwSetMouseButtonCallback(window, on_button);
  glfwSetScrollCallback(window, on_scroll);
  glfwSetKeyCallback(window, on_key);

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

  const glm::dvec3 extent = glm::dvec3(state.grid.size) * state.grid.cell;
  ViewOptions view;
  view.floor_centre = 0.5 * extent;
  view.floor_spacing = kBlock * state.grid.cell;
  view.floor_extent = 1.5 * std::max({extent.x, extent.y, extent.z});

  const GridSpec g = state.grid;
  Controller ctl;
  {
    glm::dvec3 lo, hi;
    clay_bounds(state, lo, hi);
    ctl.camera.frame(lo, hi);
  }
  Simulation sim(Sculpt(std::move(state), params, std::move(tools)), rate);
  if (!replay) sim.start_thread();
  if (record.is_open()) {
    int w, h;
    glfwGetWindowSize(window, &w, &h);
    record << events_header(w, h, rate) << "\n";
  }

  std::uint64_t shown_version = 0;
  std::size_t next_event = 0;
  double replay_clock = 0.0;
  bool replay_done = false, replay_finished = false, quit = false, ask_quit = false, ask_save = false;
  std::string save_path_input = doc_path.empty() ? "sculpt.vdb" : doc_path;
  std::string message;
  double fps = 0.0;
  auto last_frame = Clock::now();
  const glm::dvec3 extent_lo(0.0);

  auto save_to = [&](const std::string& path) {
    const std::string err = sim.with_sculpt([&](Sculpt& s) {
      std::string e = save_document(s.state(), path);
      if (e.empty()) s.mark_saved();
      return e;
    });
    message = err.empty() ? "saved " + path : "save failed: " + err;
    if (err.empty()) doc_path = path;
    else std::fprintf(stderr, "vclay: error: %s\n", err.c_str());
    return err.empty();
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
    glfwPollEvents();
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
      if (!replay_done) {
        replay_clock += 1.0 / rate;
        while (next_event < replay->events.size() && replay->events[next_event].t <= replay_clock)
          events.push_back(replay->events[next_event++]);
      }
    } else {
      events.swap(input.pending);
    }
    for (const InputEvent& e : events) {
      if (replay) sim.advance_to(e.t);
      if (record.is_open()) record << event_to_json(e) << "\n" << std::flush;
      const Requests r = ctl.handle(e, ray_w, ray_h, [&](const Command& c) { sim.submit(c); });
      if (r.frame) frame_all();
      if (r.toggle_look) view.look = view.look == Look::Studio ? Look::Matcap : Look::Studio;
      if (r.save) {
        if (!doc_path.empty()) save_to(doc_path);
        else if (!replay) ask_save = true;
      }
      if (r.quit) {
        if (!replay && sim.published().dirty) ask_quit = true;
        else quit = true;
      }
    }
    if (replay && !replay_done) {
      sim.advance_to(replay_clock);
      if (next_event == replay->events.size()) {
        sim.settle(1000);
        replay_done = true;
      }
    }

    // Draw.
    const Published pub = sim.published();
    if (pub.version != shown_version && pub.mesh) {
      renderer->set_mesh(*pub.mesh);
      shown_version = pub.version;
    }
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    renderer->draw(ctl.camera, fb_w, fb_h, view, pub.ghosts);

    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    const float panel_w = 250.0f, status_h = 28.0f;
    ImGui::SetNextWindowPos(ImVec2(0, 0));
    ImGui::SetNextWindowSize(ImVec2(panel_w, float(win_h) - status_h));
    ImGui::Begin("Tools", nullptr, ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse);
    ToolSettings s = ctl.settings;
    int kind = int(s.kind), shape = int(s.shape);
    ImGui::Text("Tool");
    for (int i = 0; i < 5; ++i) ImGui::RadioButton(kToolLabels[i], &kind, i);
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
    if (!(s == ctl.settings) && !replay) {
      InputEvent e;
      e.type = InputEvent::Set;
      e.t = now_s();
      e.settings = s;
      if (record.is_open()) record << event_to_json(e) << "\n" << std::flush;
      ctl.handle(e, ray_w, ray_h, [&](const Command& c) { sim.submit(c); });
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
        "Left drag: tool. Middle drag or Alt+left: orbit, Shift: pan. Wheel: zoom. F: frame all. [ ]: size. 1-5: tools. "
        "M: look. Ctrl+Z / Ctrl+Shift+Z: undo / redo. Ctrl+S: save. Ctrl+Q: quit.");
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

    if (ask_save) ImGui::OpenPopup("Save as");
    if (ImGui::BeginPopupModal("Save as", nullptr, ImGuiWindowFlags_AlwaysAutoResize)) {
      char buf[1024];
      std::snprintf(buf, sizeof buf, "%s", save_path_input.c_str());
      if (ImGui::InputText("Path (.vdb)", buf, sizeof buf)) save_path_input = buf;
      if (ImGui::Button("Save")) {
        if (save_to(save_path_input)) ImGui::CloseCurrentPopup();
        ask_save = false;
      }
      ImGui::SameLine();
      if (ImGui::Button("Cancel")) {
        ask_save = false;
        ImGui::CloseCurrentPopup();
      }
      ImGui::EndPopup();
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
      if (!o.save_to.empty() && !save_to(o.save_to)) exit_status = 1;
      if (o.exit_after_replay) quit = true;
      replay_finished = true;
    }
    glfwSwapBuffers(window);

    const auto now = Clock::now();
    const double dt = std::chrono::duration<double>(now - last_frame).count();
    last_frame = now;
    fps = fps == 0.0 ? 1.0 / std::max(dt, 1e-6) : 0.9 * fps + 0.1 / std::max(dt, 1e-6);
  }

  sim.stop();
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
