#include "app/piece_view.h"

#include <algorithm>
#include <glm/gtc/matrix_transform.hpp>

#include "app/clay_file.h"

namespace vclay::app {

void PieceView::follow(glm::ivec3 size, double cell) {
  grid.size = size;
  grid.cell = cell;
  extent = glm::dvec3(grid.size) * grid.cell;
  view.floor_centre = 0.5 * extent;
  view.floor_spacing = kBlock * grid.cell;
  view.floor_extent = 1.5 * std::max({extent.x, extent.y, extent.z});
}

void PieceView::adopt(const State& st, Camera& camera) {
  grid = st.grid;
  follow(st.grid.size, st.grid.cell);
  glm::dvec3 lo, hi;
  clay_bounds(st, lo, hi);
  camera.frame(lo, hi);
}

void PieceView::frame_all(const Published& p, Camera& camera, double left, double width, double height) const {
  glm::dvec3 lo(1e300), hi(-1e300);
  if (p.mesh && p.mesh->vertex_count() > 0) {
    for (const glm::vec3& v : p.mesh->positions) {
      lo = glm::min(lo, glm::dvec3(v));
      hi = glm::max(hi, glm::dvec3(v));
    }
  } else {
    lo = glm::dvec3(0.0);
    hi = extent;
  }
  camera.frame(lo, hi, left, width, height);
}

void PieceView::turn_preview(const Published& p) {
  view.clay_model = glm::mat4(1.0f);
  if (p.turn != 0.0) {
    const glm::vec3 axis(float(p.turn_axis.x), float(p.turn_axis.y), 0.0f);
    view.clay_model = glm::translate(glm::mat4(1.0f), axis) *
                      glm::rotate(glm::mat4(1.0f), float(p.turn * 3.14159265358979323846 / 180.0), glm::vec3(0, 0, 1)) *
                      glm::translate(glm::mat4(1.0f), -axis);
  }
}

}  // namespace vclay::app
