// The deform tools' fields at a sub-step's end pose: Φ, the smallest signed distance to them
// (cells), from which cover = clamp(½ − Φ, 0, 1) and layer 2's capacity 1 − cover; layer 3
// reads the cover too, and the moving grabbing tools' own Φ (grab_phi: layer 3 smooths the clay
// and these tools together, the grip's contact). Reads: the deform tools' end poses. Writes: phi, static_phi, grab_phi and the boxes
// where they were written.
#include <algorithm>
#include <bit>
#include <cmath>
#include <tbb/blocked_range.h>
#include <type_traits>

#include "sim/layer2.h"

namespace vclay {

// ---- the deform tools' fields at the end pose ----

// Φ = the smallest signed distance to the deform tools at the end pose. The tools that do
// not move in this sub-step are kept in static_phi for as long as they stay placed the same;
// phi is then static_phi with the moving tools' distances taken in (min is exact, so the
// order in which tools are taken does not matter).
void update_tool_fields(const Params& p, const SubStep& sub, State& s, Workspace& w) {
  (void)p;
  const GridSpec& g = s.grid;
  auto each_cell = [&](const CellBox& box, auto&& fn) {
    tbb::parallel_for(box.lo.z, box.hi.z, [&](int k) {
      for (int j = box.lo.y; j < box.hi.y; ++j)
        for (int i = box.lo.x; i < box.hi.x; ++i) fn(g.index(i, j, k), i, j, k);
    });
  };
  // (into `also` as well, when given: a moving grabbing tool's Φ goes into phi and grab_phi)
  auto take_in = [&](LazyInfFloats& field, const ToolFrame& f, const CellBox& box, LazyInfFloats* also = nullptr) {
    each_cell(box, [&](std::size_t c, int i, int j, int k) {
      const float d = float(tool_sdf(*f.tool, f.end, g.centre(i, j, k)) / g.cell);
      field.set(c, std::min(field[c], d));
      if (also) also->set(c, std::min((*also)[c], d));
    });
  };
  std::vector<Placement>& key = w.fields.static_now;
  std::vector<const ToolFrame*>& moving = w.fields.moving_now;
  key.clear();
  moving.clear();
  for (const ToolFrame& f : sub.deform) {
    if (f.moving) moving.push_back(&f);
    else key.push_back({f.tool->shape, f.tool->grab, f.end});
  }
  if (key != w.fields.static_key) {  // the static tools changed: rebuild static_phi and all of phi
    for (const auto* boxes : {&w.fields.static_boxes, &w.fields.boxes})
      for (const CellBox& b : *boxes) each_cell(b, [&](std::size_t c, int, int, int) { w.fields.phi.set(c, kInf); });
    for (const CellBox& b : w.fields.static_boxes) each_cell(b, [&](std::size_t c, int, int, int) { w.fields.static_phi.set(c, kInf); });
    w.fields.static_boxes.clear();
    w.fields.boxes.clear();
    for (const ToolFrame& f : sub.deform) {
      if (f.moving) continue;
      CellBox box = cells_near_tool(g, *f.tool, f.end, 2.0);
      w.fields.static_boxes.push_back(box);
      take_in(w.fields.static_phi, f, box);
    }
    for (const CellBox& b : w.fields.static_boxes) each_cell(b, [&](std::size_t c, int, int, int) { w.fields.phi.set(c, w.fields.static_phi[c]); });
    w.fields.static_key = key;
  } else {  // undo the moving tools' last boxes: the static tools' Φ there (+∞ elsewhere)
    for (const CellBox& b : w.fields.boxes) each_cell(b, [&](std::size_t c, int, int, int) { w.fields.phi.set(c, w.fields.static_phi[c]); });
    w.fields.boxes.clear();
  }
  for (const CellBox& b : w.fields.grab_boxes) each_cell(b, [&](std::size_t c, int, int, int) { w.fields.grab_phi.set(c, kInf); });
  w.fields.grab_boxes.clear();
  for (const ToolFrame* f : moving) {
    CellBox box = cells_near_tool(g, *f->tool, f->end, 2.0);
    w.fields.boxes.push_back(box);
    if (f->tool->grab) w.fields.grab_boxes.push_back(box);
    take_in(w.fields.phi, *f, box, f->tool->grab ? &w.fields.grab_phi : nullptr);
  }
}

}  // namespace vclay
