// app/ghost.h — a translucent shape drawn over the clay (a tool, a base, the cursor's tool):
// what the simulation publishes for the renderer (app/renderer.h) to draw. No GL here.
#pragma once
#include <glm/vec4.hpp>

#include "vclay/tool.h"

namespace vclay::app {

struct Ghost {
  Shape shape;
  Pose pose;
  glm::vec4 colour{0.85f, 0.87f, 0.90f, 0.28f};
};

}  // namespace vclay::app
