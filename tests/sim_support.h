// Helpers for the tests that drive the engine's stages directly (src/sim/stages.h).
#pragma once
#include <vector>

#include "sim/stages.h"

namespace vclay::test {

inline Key key(int step, glm::dvec3 pos) {
  Key k;
  k.step = step;
  k.pose.pos = pos;
  return k;
}

// A sphere tool of radius r on `path` (grabbing unless told).
inline Tool sphere(double r, std::vector<Key> path, bool grab = true) {
  Tool t;
  t.shape.kind = ShapeKind::Sphere;
  t.shape.radius = r;
  t.path = std::move(path);
  t.grab = grab;
  return t;
}

// A sub-step from step 0 to 1 with every tool a grabber (moving when its pose changes).
inline SubStep grabbers_of(const std::vector<Tool>& tools) {
  SubStep sub;
  for (const Tool& t : tools) {
    ToolFrame f;
    f.tool = &t;
    f.start = pose_at(t, 0);
    f.end = pose_at(t, 1);
    f.motion = motion_between(f.start, f.end);
    f.moving = !f.motion.identity();
    sub.grabbers.push_back(f);
  }
  return sub;
}

// A row of cells along x, holding `rho`, with colour red = `red`.
inline State row(std::vector<float> rho, std::vector<float> red = {}) {
  GridSpec g;
  g.size = {int(rho.size()), 1, 1};
  State s = make_state(g);
  s.density = rho;
  for (std::size_t i = 0; i < red.size(); ++i) s.props[kColour][i] = red[i];
  return s;
}

// Ready the scratch of a stage test on `s`, as an engine's first step has it.
inline void ready(const State& s, Workspace& w) { wake_all(s, w); }

}  // namespace vclay::test
