// vclay_soak — a long random run of the engine that checks MODEL.md §6's invariants.
//
// A ball of clay on a static base box (a grabbing deform tool that never moves) in a G³ grid
// (G = 64 by default) is worked by random tools drawn from a seeded RNG: every shape, every
// action (deform with grab on and off, add, remove, paint of colour and of fluidity), moves,
// turns, sudden jumps between keys, strokes fast enough to need sub-steps, tools appearing and
// leaving through their active ranges, 0–6 at once. Every --check-every steps (and at the start
// and the end) the clay is checked:
//   1. mass: Σρ = initial + added − removed, relative error ≤ 1e-5;
//   2. every cell: ρ finite and ≥ 0, every property finite, fluidity and colour in [0, 1];
//   3. the health counters of every step since the last check (nonfinite, negative) are zero;
//   4. capacity, when settled (no tool moved in the last step and layer 2 left less than 1e-3
//      of the mass in excess): max ρ outside the deform tools ≤ 1 + 1e-3 and the clay above
//      capacity inside them ≤ 1e-3 of the mass — otherwise only the largest value is recorded;
//   5. fog ≤ 1e-3 of the mass, when settled likewise;
//   6. property mass: Σρν of every component unchanged (≤ 1e-5 of the mass) over a check
//      interval in which no add, remove or paint tool acted.
// One line per check on stdout, each failure as `FAIL step N: …`, then a summary ending with
// `soak: N passed, M failed` (N, M: checks). Exit 0 when M = 0, 1 otherwise, 2 on bad usage.
// Everything but the timings is a function of --seed (and --grid, --check-every): the RNG is
// std::mt19937_64 mapped to numbers by hand, and the engine is deterministic for any thread
// count.
//
//   vclay_soak [--steps N] [--seconds S] [--seed K] [--grid G] [--check-every C] [--threads T]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>
#include <CLI/CLI.hpp>
#include <glm/geometric.hpp>
#include <tbb/global_control.h>

#include "vclay/engine.h"
#include "vclay/measure.h"
#include "vclay/params.h"
#include "vclay/state.h"
#include "vclay/tool.h"

namespace {

using namespace vclay;
using Clock = std::chrono::steady_clock;

// ---- the engine: the only place this program touches it ----

struct Report {  // what the soak reads of a step's report
  int substeps = 0;
  int conserve_iterations = 0;
  double excess_left = 0.0;
  std::int64_t nonfinite = 0, negative = 0, over_capacity = 0;
};

class Sim {
 public:
  Sim(State clay, const Params& params, std::vector<Tool> tools) : e_(std::move(clay), params, std::move(tools)) {}
  void step(std::vector<Tool> tools) {
    e_.set_tools(std::move(tools));
    e_.step();
  }
  const State& clay() const { return e_.clay(); }
  const std::vector<Tool>& tools() const { return e_.tools(); }
  Report report() const {
    const StepReport& r = e_.last();
    return {r.substeps, r.conserve_iterations, r.excess_left, r.health.nonfinite, r.health.negative, r.health.over_capacity};
  }

 private:
  Engine e_;
};

// ---- deterministic random numbers (no std:: distributions: they differ between libraries) ----

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : g_(seed) {}
  double uniform() { return double(g_() >> 11) * 0x1.0p-53; }  // [0, 1)
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  int integer(int a, int b) {  // [a, b]
    return a + int(std::min<std::uint64_t>(std::uint64_t(uniform() * double(b - a + 1)), std::uint64_t(b - a)));
  }
  bool chance(double p) { return uniform() < p; }
  glm::dvec3 unit() {  // uniform on the sphere, by rejection from the cube
    for (;;) {
      glm::dvec3 v(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1));
      double l = glm::dot(v, v);
      if (l > 1e-4 && l <= 1.0) return v / std::sqrt(l);
    }
  }
  int pick(const std::vector<double>& w) {  // an index with probability ∝ w
    double t = 0;
    for (double x : w) t += x;
    double u = uniform() * t;
    for (std::size_t i = 0; i < w.size(); ++i) {
      if (u < w[i]) return int(i);
      u -= w[i];
    }
    for (std::size_t i = w.size(); i-- > 0;)
      if (w[i] > 0) return int(i);
    return 0;
  }

 private:
  std::mt19937_64 g_;
};

// ---- the random tools ----

enum Kind { Grab, Press, Add, Remove, PaintColour, PaintFluidity, kKinds };
const char* kKindName[kKinds] = {"grab", "press", "add", "remove", "paint-colour", "paint-fluidity"};

struct Live {  // a random tool and when it is in the list given to the engine
  Tool tool;
  Kind kind;
  int listed_from, listed_to;  // in the list for steps [listed_from, listed_to)
};

class Driver {
 public:
  Driver(std::uint64_t seed, int grid) : rng_(seed), g_(grid) {}

  // The tools of step n (the clay as it is before the step).
  std::vector<Tool> tools_for(int n, const State& clay, double mass_ratio) {
    // phases: busy ones spawn tools (up to a random count), quiet ones let the clay settle
    if (n >= phase_end_) {
      busy_ = !busy_;
      phase_end_ = n + (busy_ ? rng_.integer(100, 500) : rng_.integer(30, 200));
      target_ = rng_.integer(1, 6);
    }
    live_.erase(std::remove_if(live_.begin(), live_.end(), [&](const Live& l) { return n >= l.listed_to; }), live_.end());
    int alive = 0;
    for (const Live& l : live_) alive += l.tool.active_to > n;
    if (busy_ && alive < std::min(target_, 6) && rng_.chance(0.08)) spawn(n, clay, mass_ratio);
    std::vector<Tool> out{base_};
    for (const Live& l : live_)
      if (n >= l.listed_from) out.push_back(l.tool);
    return out;
  }
  const Tool& base() const { return base_; }
  void set_base(const Tool& t) { base_ = t; }
  int alive_at(int n) const {
    int a = 0;
    for (const Live& l : live_) a += l.tool.active_at(n);
    return a;
  }

 private:
  // A point near the clay's surface: from the centre of mass along a random direction to where
  // ρ falls below ½.
  glm::dvec3 surface_point(const State& clay, const glm::dvec3& com, const glm::dvec3& dir) const {
    double reach = 0.0;
    for (double r = 0.0; r < 2.0 * g_; r += 0.5) {
      glm::dvec3 x = com + r * dir;
      if (x.x < 0 || x.y < 0 || x.z < 0 || x.x > g_ || x.y > g_ || x.z > g_) break;
      if (sample_density(clay, x) >= 0.5) reach = r;
    }
    return com + reach * dir;
  }
  glm::dvec3 clamp_in(glm::dvec3 p) const {
    return glm::clamp(p, glm::dvec3(1.0), glm::dvec3(g_ - 1.0));
  }

  void spawn(int n, const State& clay, double mass_ratio) {
    Live l;
    // the action, biased back when the clay has run low or filled up
    std::vector<double> w = {22, 20, 13, 13, 16, 16};
    double r = std::max(mass_ratio, 1e-6);
    w[Add] *= std::clamp(1.0 / r, 0.5, 2.0);
    w[Remove] *= std::clamp(r, 0.5, 2.0);
    if (mass_ratio < 0.3) w[Remove] = 0, w[Add] *= 3;
    if (mass_ratio > 2.0) w[Add] = 0, w[Remove] *= 3;
    l.kind = Kind(rng_.pick(w));
    Tool& t = l.tool;
    t.name = std::string(kKindName[l.kind]) + "-" + std::to_string(++count_);
    // the shape: sizes (diameters, box edges, lengths) 2–10 cells
    const double h = clay.grid.cell;
    switch (rng_.integer(0, 3)) {
      case 0: t.shape.kind = ShapeKind::Sphere; t.shape.radius = h * rng_.uniform(1.0, 5.0); break;
      case 1: t.shape.kind = ShapeKind::Box; t.shape.half = h * glm::dvec3(rng_.uniform(1.0, 5.0), rng_.uniform(1.0, 5.0), rng_.uniform(1.0, 5.0)); break;
      case 2: t.shape.kind = ShapeKind::Capsule; t.shape.radius = h * rng_.uniform(1.0, 3.0); t.shape.half_length = h * rng_.uniform(0.0, 3.0); break;
      default: t.shape.kind = ShapeKind::Cylinder; t.shape.radius = h * rng_.uniform(1.0, 4.0); t.shape.half_length = h * rng_.uniform(1.0, 5.0); break;
    }
    const double size = glm::length(shape_half_extent(t.shape)) / std::sqrt(3.0);
    auto colour = [&] {
      return std::vector<PropertyValue>{{kColour + 0, float(rng_.uniform())}, {kColour + 1, float(rng_.uniform())}, {kColour + 2, float(rng_.uniform())}};
    };
    switch (l.kind) {
      case Grab: t.action = Action::Deform; t.grab = true; break;
      case Press: t.action = Action::Deform; t.grab = false; break;
      case Add:
        t.action = Action::Add;
        t.rate = rng_.uniform(0.02, 0.3);
        t.properties = colour();
        t.properties.push_back({kFluidity, float(rng_.chance(0.5) ? 0.0 : rng_.uniform(0.0, 0.9))});
        break;
      case Remove: t.action = Action::Remove; t.rate = rng_.uniform(0.02, 0.5); break;
      case PaintColour: t.action = Action::Paint; t.rate = rng_.uniform(0.05, 0.5); t.properties = colour(); break;
      default:
        t.action = Action::Paint;
        t.rate = rng_.uniform(0.05, 0.5);
        t.properties = {{kFluidity, float(rng_.chance(0.3) ? 0.0 : rng_.uniform(0.0, 0.9))}};
        break;
    }
    // when it acts and when it is listed: sometimes listed before it acts, or after it stops;
    // it leaves before the busy phase ends, so that the quiet phase lets the clay settle
    t.active_from = n + (rng_.chance(0.2) ? rng_.integer(1, 10) : 0);
    const int life = std::min(rng_.integer(5, 200), phase_end_ - t.active_from);
    if (life < 5) return;
    t.active_to = t.active_from + life;
    if (l.kind == Add || l.kind == Remove) {
      // one tool adds or carves at most a tenth of the initial mass (in cells of the tool)
      const double pi = 3.141592653589793, r = t.shape.radius, hl = t.shape.half_length;
      double volume = 0.0;
      switch (t.shape.kind) {
        case ShapeKind::Sphere: volume = 4.0 / 3.0 * pi * r * r * r; break;
        case ShapeKind::Box: volume = 8.0 * t.shape.half.x * t.shape.half.y * t.shape.half.z; break;
        case ShapeKind::Capsule: volume = pi * r * r * 2.0 * hl + 4.0 / 3.0 * pi * r * r * r; break;
        case ShapeKind::Cylinder: volume = pi * r * r * 2.0 * hl; break;
      }
      volume /= h * h * h;
      t.rate = std::min(t.rate, 0.1 * clay.initial_mass / (volume * life));
    }
    l.listed_from = n;
    l.listed_to = t.active_to + (rng_.chance(0.2) ? rng_.integer(1, 10) : 0);
    // the path: from a point near the clay, segments of holds, slides, fast strokes, jumps,
    // pushes and pulls, turns; sometimes it is already moving when it appears
    const glm::dvec3 com = centre_of_mass(clay);
    glm::dvec3 dir = rng_.unit();
    auto near_clay = [&](const glm::dvec3& d) {
      return clamp_in(surface_point(clay, com, d) + d * (size * rng_.uniform(-1.2, 0.8)));
    };
    Pose pose{near_clay(dir), glm::dvec3(rng_.uniform(-180, 180), rng_.uniform(-180, 180), rng_.uniform(-180, 180))};
    int time = std::max(0, t.active_from - (rng_.chance(0.15) ? rng_.integer(1, 8) : 0));  // keys at steps ≥ 0
    t.path.push_back({time, pose});
    while (time < t.active_to) {
      int dt = 1;
      Pose next = pose;
      switch (rng_.pick({15, 40, 12, 6, 15, 12})) {
        case 0:  // hold
          dt = rng_.integer(3, 30);
          break;
        case 1: {  // slide to another point of the surface nearby, 0.05–0.6 cells per step
          glm::dvec3 d = glm::normalize(dir + 0.6 * rng_.unit());
          dir = d;
          next.pos = near_clay(d);
          next.rot += rng_.unit() * rng_.uniform(0, 45);
          dt = std::max(1, int(std::ceil(glm::length(next.pos - pose.pos) / rng_.uniform(0.05, 0.6))));
          break;
        }
        case 2: {  // fast stroke: 1–6 cells per step (sub-steps)
          glm::dvec3 d = glm::normalize(dir + rng_.unit());
          dir = d;
          next.pos = near_clay(d);
          next.rot += rng_.unit() * rng_.uniform(0, 90);
          dt = std::max(1, int(std::ceil(glm::length(next.pos - pose.pos) / rng_.uniform(1.0, 6.0))));
          break;
        }
        case 3: {  // sudden jump: up to 20 cells (and a turn of up to 180°) in one step
          glm::dvec3 d = rng_.unit();
          glm::dvec3 to = near_clay(d);
          glm::dvec3 jump = to - pose.pos;
          double len = glm::length(jump);
          if (len > 20.0 * h) to = pose.pos + jump * (20.0 * h / len), d = glm::normalize(to - com + 1e-9);
          dir = d;
          next.pos = clamp_in(to);
          next.rot += rng_.unit() * rng_.uniform(0, 180);
          dt = 1;
          break;
        }
        case 4: {  // push in or pull out along the direction to the centre, 2–8 cells
          double depth = h * rng_.uniform(2.0, 8.0) * (rng_.chance(0.6) ? -1.0 : 1.0);
          next.pos = clamp_in(pose.pos + dir * depth);
          dt = std::max(1, int(std::ceil(std::abs(depth) / rng_.uniform(0.05, 0.5))));
          break;
        }
        default:  // turn in place: 30–180° over 5–60 steps
          next.rot += rng_.unit() * rng_.uniform(30, 180);
          dt = rng_.integer(5, 60);
          break;
      }
      if (l.kind == Grab) {
        // a grabbing tool turns the clay it holds with it, whose lever arm is the whole piece:
        // at most 2° per step (20° in a jump), and strokes of at most 3 cells per step, or one
        // step costs hundreds of sub-steps
        glm::dvec3 turn = next.rot - pose.rot;
        const double most = dt == 1 ? 20.0 : 2.0 * dt, len = glm::length(turn);
        if (len > most) next.rot = pose.rot + turn * (most / len);
        const double moved = glm::length(next.pos - pose.pos);
        if (dt > 1 && moved > 3.0 * h * dt) dt = int(std::ceil(moved / (3.0 * h)));
      }
      time += dt;
      pose = next;
      t.path.push_back({time, pose});
    }
    live_.push_back(std::move(l));
  }

  Rng rng_;
  double g_;
  Tool base_;
  std::vector<Live> live_;
  bool busy_ = false;
  int phase_end_ = 0, target_ = 0, count_ = 0;
};

// ---- the checks ----

struct Tally {  // accumulated over the steps since the last check
  std::int64_t nonfinite = 0, negative = 0, over_capacity = 0;
  bool material = false;  // an add, remove or paint tool acted
  double step_ms = 0;
  int steps = 0;
};

struct Record {  // the worst values seen over the run
  double mass_err = 0, max_rho = 0, max_rho_settled = 0, fog = 0, fog_settled = 0, tool_mass = 0, tool_mass_settled = 0;
  int settled_checks = 0;
  std::int64_t over_capacity = 0;
};

bool moved_last_step(const State& clay, const std::vector<Tool>& tools) {
  const int n = clay.step - 1;
  if (n < 0) return false;
  for (const Tool& t : tools) {
    if (!t.active_at(n)) continue;
    Pose a = pose_at(t, n), b = pose_at(t, n + 1);
    if (a.pos != b.pos || a.rot != b.rot) return true;
  }
  return false;
}

struct CellScan {
  std::int64_t bad_density = 0, bad_prop = 0, fluidity_range = 0, colour_range = 0;
  std::size_t first_bad = std::numeric_limits<std::size_t>::max();
  std::string first_what;
};

CellScan scan_cells(const State& s) {
  CellScan c;
  auto note = [&](std::size_t cell, const std::string& what) {
    if (c.first_bad == std::numeric_limits<std::size_t>::max()) c.first_bad = cell, c.first_what = what;
  };
  constexpr float kTol = 1e-5f;
  for (std::size_t i = 0; i < s.density.size(); ++i) {
    float r = s.density[i];
    if (!std::isfinite(r) || r < 0.0f) ++c.bad_density, note(i, "density " + std::to_string(r));
  }
  for (int p = 0; p < s.components(); ++p) {
    const bool range = p == kFluidity || (p >= kColour && p < kColour + 3);
    for (std::size_t i = 0; i < s.props[std::size_t(p)].size(); ++i) {
      float v = s.props[std::size_t(p)][i];
      if (!std::isfinite(v)) {
        ++c.bad_prop, note(i, "property " + std::to_string(p) + " = " + std::to_string(v));
      } else if (range && (v < -kTol || v > 1.0f + kTol)) {
        ++(p == kFluidity ? c.fluidity_range : c.colour_range);
        note(i, "property " + std::to_string(p) + " = " + std::to_string(v) + " (outside [0, 1])");
      }
    }
  }
  return c;
}

std::string cell_name(const GridSpec& g, std::size_t c) {
  int i = int(c % std::size_t(g.size.x)), j = int((c / std::size_t(g.size.x)) % std::size_t(g.size.y));
  int k = int(c / (std::size_t(g.size.x) * std::size_t(g.size.y)));
  return "(" + std::to_string(i) + "," + std::to_string(j) + "," + std::to_string(k) + ")";
}

}  // namespace

int main(int argc, char** argv) {
  long long steps = 100000;
  double seconds = 0;  // 0: unlimited
  std::uint64_t seed = 1;
  int grid = 64, check_every = 100, threads = 0;
  CLI::App app{"vclay_soak: random tools on a ball of clay, MODEL.md §6's invariants checked as it runs"};
  app.add_option("--steps", steps, "steps to run (default 100000)")->check(CLI::NonNegativeNumber);
  app.add_option("--seconds", seconds, "stop after S seconds of wall clock (default unlimited)")->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "seed of the random tools (default 1)");
  app.add_option("--grid", grid, "cells per axis (default 64)")->check(CLI::Range(24, 512));
  app.add_option("--check-every", check_every, "steps between checks (default 100)")->check(CLI::PositiveNumber);
  app.add_option("--threads", threads, "worker threads (default: all cores)")->check(CLI::PositiveNumber);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  std::optional<tbb::global_control> limit;
  if (threads > 0) limit.emplace(tbb::global_control::max_allowed_parallelism, threads);

  // the clay: a ball of radius 18 (for G = 64) resting on a static base box
  const double G = grid, sc = G / 64.0;
  State clay = make_state(GridSpec{glm::ivec3(grid), 1.0});
  const double radius = 18.0 * sc;
  const glm::dvec3 centre(G / 2, G / 2, 8.0 * sc + 2.0 * 3.0 * sc + radius);  // base top at 14·sc
  Tool ball;
  ball.name = "ball";
  ball.shape.kind = ShapeKind::Sphere;
  ball.shape.radius = radius;
  ball.path = {{0, {centre, glm::dvec3(0.0)}}};
  blend_shape(clay, ball, {});
  reset_accounting(clay);
  Tool base;
  base.name = "base";
  base.shape.kind = ShapeKind::Box;
  base.shape.half = glm::dvec3(12.0 * sc, 12.0 * sc, 3.0 * sc);
  base.action = Action::Deform;
  base.grab = true;
  // its top face touches the ball's bottom cells
  base.path = {{0, {glm::dvec3(G / 2, G / 2, centre.z - radius - 3.0 * sc), glm::dvec3(0.0)}}};

  Params params;
  const double m0 = clay.initial_mass;
  std::printf("soak: seed %llu, grid %d^3, ball radius %.1f, initial mass %.6f, %lld steps%s\n", (unsigned long long)seed, grid,
              radius, m0, steps, seconds > 0 ? (" or " + std::to_string(seconds) + " s").c_str() : "");

  Driver driver(seed, grid);
  driver.set_base(base);
  std::optional<Sim> sim;
  try {
    sim.emplace(std::move(clay), params, std::vector<Tool>{base});
  } catch (const std::exception& e) {
    std::printf("FAIL step 0: the engine rejected the setup: %s\nsoak: 0 passed, 1 failed\n", e.what());
    return 1;
  }

  int passed = 0, failed = 0;
  Tally tally;
  Record rec;
  std::vector<double> prop_before = property_mass(sim->clay());

  auto check = [&]() {
    const State& s = sim->clay();
    const std::vector<Tool>& tools = sim->tools();
    const int n = s.step;
    std::vector<std::string> fails;
    char buf[512];
    // 1. mass
    const double mass = total_mass(s);
    const double expect = s.initial_mass + s.added - s.removed;
    const double err = std::abs(mass - expect) / std::max(std::abs(expect), 1e-12);
    rec.mass_err = std::max(rec.mass_err, err);
    if (!(err <= 1e-5)) {
      std::snprintf(buf, sizeof buf, "mass %.9g, expected %.9g (initial %.9g + added %.9g - removed %.9g): relative error %.3e > 1e-5", mass,
                    expect, s.initial_mass, s.added, s.removed, err);
      fails.push_back(buf);
    }
    // 2. every cell
    CellScan cs = scan_cells(s);
    if (cs.bad_density || cs.bad_prop || cs.fluidity_range || cs.colour_range) {
      std::snprintf(buf, sizeof buf, "cells: %lld with a NaN/inf/negative density, %lld with a NaN/inf property, %lld fluidity and %lld colour outside [0,1]; first %s: %s",
                    (long long)cs.bad_density, (long long)cs.bad_prop, (long long)cs.fluidity_range, (long long)cs.colour_range,
                    cell_name(s.grid, cs.first_bad).c_str(), cs.first_what.c_str());
      fails.push_back(buf);
    }
    // 3. health since the last check
    if (tally.nonfinite || tally.negative) {
      std::snprintf(buf, sizeof buf, "health over the last %d steps: %lld nonfinite, %lld negative cells repaired", tally.steps,
                    (long long)tally.nonfinite, (long long)tally.negative);
      fails.push_back(buf);
    }
    rec.over_capacity += tally.over_capacity;
    // 4, 5. capacity and fog, strict when settled
    const Report r = sim->report();
    const bool moved = moved_last_step(s, tools);
    const bool settled = n > 0 && !moved && r.excess_left <= 1e-3 * mass;
    const double max_rho = max_density_outside_tools(s, tools);
    const double tmass = tool_mass(s, tools) / std::max(mass, 1e-12);
    const double fog = fog_mass(s) / std::max(mass, 1e-12);
    rec.max_rho = std::max(rec.max_rho, max_rho);
    rec.fog = std::max(rec.fog, fog);
    rec.tool_mass = std::max(rec.tool_mass, tmass);
    if (settled) {
      ++rec.settled_checks;
      rec.max_rho_settled = std::max(rec.max_rho_settled, max_rho);
      rec.fog_settled = std::max(rec.fog_settled, fog);
      rec.tool_mass_settled = std::max(rec.tool_mass_settled, tmass);
      const bool capped = r.conserve_iterations >= params.volume_iterations * std::max(r.substeps, 1);
      std::snprintf(buf, sizeof buf, " (settled: excess_left %.3e, %d layer-2 iterations in %d sub-steps%s)", r.excess_left, r.conserve_iterations,
                    r.substeps, capped ? ", budget spent" : "");
      const std::string why = buf;
      if (!(max_rho <= 1.0 + 1e-3)) {
        std::snprintf(buf, sizeof buf, "capacity: max density outside tools %.6f > 1.001", max_rho);
        fails.push_back(buf + why);
      }
      if (!(tmass <= 1e-3)) {
        std::snprintf(buf, sizeof buf, "capacity: clay above capacity in tools %.3e of the mass > 1e-3", tmass);
        fails.push_back(buf + why);
      }
      if (!(fog <= 1e-3)) {
        std::snprintf(buf, sizeof buf, "fog: %.3e of the mass > 1e-3", fog);
        fails.push_back(buf + why);
      }
    }
    // 6. property mass over an interval without material tools
    std::vector<double> prop_now = property_mass(s);
    if (!tally.material && n > 0) {
      for (std::size_t p = 0; p < prop_now.size(); ++p) {
        double d = std::abs(prop_now[p] - prop_before[p]) / std::max(mass, 1e-12);
        if (!(d <= 1e-5)) {
          std::snprintf(buf, sizeof buf, "property mass of component %zu changed by %.3e of the mass (%.9g -> %.9g) over %d steps without material tools",
                        p, d, prop_before[p], prop_now[p], tally.steps);
          fails.push_back(buf);
        }
      }
    }
    prop_before = prop_now;

    const double ms = tally.steps ? tally.step_ms / tally.steps : 0.0;
    std::printf("step %7d  mass %.3f  mass_err %+.3e  max_rho %.6f  tool_mass %.3e  fog %.3e  excess %.3e  tools %d  substeps %3d%s  ms/step %.2f%s\n", n, mass,
                (mass - expect) / std::max(std::abs(expect), 1e-12), max_rho, tmass, fog, r.excess_left, driver.alive_at(std::max(n - 1, 0)), r.substeps, settled ? "  settled" : "  moving ", ms,
                fails.empty() ? "" : "  FAILED");
    for (const std::string& f : fails) std::printf("FAIL step %d: %s\n", n, f.c_str());
    std::fflush(stdout);
    (fails.empty() ? passed : failed) += 1;
    tally = Tally{};
  };

  check();
  const Clock::time_point t0 = Clock::now();
  double total_ms = 0;
  long long done = 0;
  for (long long k = 0; k < steps; ++k) {
    if (seconds > 0 && std::chrono::duration<double>(Clock::now() - t0).count() >= seconds) break;
    const State& s = sim->clay();
    const int n = s.step;
    const double ratio = (s.initial_mass + s.added - s.removed) / m0;
    std::vector<Tool> tools = driver.tools_for(n, s, ratio);
    for (const Tool& t : tools)
      if (!t.is_deform() && t.active_at(n)) tally.material = true;
    const Clock::time_point a = Clock::now();
    try {
      sim->step(std::move(tools));
    } catch (const std::exception& e) {
      std::printf("FAIL step %d: the engine threw: %s\n", n, e.what());
      ++failed;
      break;
    }
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - a).count();
    tally.step_ms += ms, total_ms += ms, ++tally.steps, ++done;
    const Report r = sim->report();
    tally.nonfinite += r.nonfinite, tally.negative += r.negative, tally.over_capacity += r.over_capacity;
    if (sim->clay().step % check_every == 0) check();
  }
  if (tally.steps > 0) check();  // the last steps, when they did not end on a check

  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  std::printf("soak: %lld steps in %.1f s (%.1f steps/s, %.2f ms/step in the engine); worst mass error %.3e; max density %.6f (settled %.6f), "
              "tool mass %.3e (settled %.3e), fog %.3e (settled %.3e) of the mass; %d settled checks; %lld over-capacity cells reported\n",
              done, wall, done / std::max(wall, 1e-9), done ? total_ms / done : 0.0, rec.mass_err, rec.max_rho, rec.max_rho_settled, rec.tool_mass,
              rec.tool_mass_settled, rec.fog, rec.fog_settled, rec.settled_checks, (long long)rec.over_capacity);
  std::printf("soak: %d passed, %d failed\n", passed, failed);
  return failed == 0 ? 0 : 1;
}
