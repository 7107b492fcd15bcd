// Material tools (MODEL.md §2): add injects rate·cov of clay per step with the tool's
// properties (mixed by eq. 4), remove carves up to rate·cov, paint moves the named
// properties toward the tool's by rate·cov. A sub-step applies its fraction of each rate
// (paint compounds: 1 − (1 − rate·cov)^fraction), so sub-stepping never changes the totals.
//
// Reads: tool end poses, ρ, ν. Writes: ρ, ν, State::added / removed, occupancy.
#include <cmath>

#include "sim/stages.h"

namespace vclay {

bool apply_material_tools(const Params& p, const SubStep& sub, State& s, Workspace& w) {
  (void)p;
  if (sub.material.empty()) return false;
  const GridSpec& g = s.grid;
  bool changed = false;
  for (const ToolFrame& f : sub.material) {
    const Tool& t = *f.tool;
    CellBox box = cells_near_tool(g, t, f.end, 1.0);
    if (box.empty()) continue;
    // per-z-slice sums, added in slice order: deterministic for any thread count
    std::vector<double>& slice = w.material.slice_sum;
    std::vector<std::uint8_t>& slice_changed = w.material.slice_changed;
    slice.assign(std::size_t(box.hi.z - box.lo.z), 0.0);
    slice_changed.assign(slice.size(), 0);
    tbb::parallel_for(box.lo.z, box.hi.z, [&](int k) {
      double moved = 0.0;
      bool ch = false;
      for (int j = box.lo.y; j < box.hi.y; ++j)
        for (int i = box.lo.x; i < box.hi.x; ++i) {
          double cov = coverage(t, f.end, g.centre(i, j, k), g.cell);
          if (cov <= 0.0) continue;
          std::size_t c = g.index(i, j, k);
          double rho = s.density[c];
          switch (t.action) {
            case Action::Add: {
              double a = t.rate * cov * sub.fraction;
              if (a <= 0.0) break;
              double nr = rho + a;
              for (const PropertyValue& v : t.properties) {
                float& nu = s.props[v.component][c];
                nu = float((rho * nu + a * v.value) / nr);
              }
              float stored = float(nr);
              moved += double(stored) - rho;
              s.density[c] = stored;
              ch = true;
              break;
            }
            case Action::Remove: {
              double r = std::min(rho, t.rate * cov * sub.fraction);
              if (r <= 0.0) break;
              float stored = float(rho - r);
              moved += rho - double(stored);
              s.density[c] = stored;
              ch = true;
              break;
            }
            case Action::Paint: {
              double a = 1.0 - std::pow(1.0 - std::min(1.0, t.rate * cov), sub.fraction);
              if (a <= 0.0) break;
              for (const PropertyValue& v : t.properties) {
                float& nu = s.props[v.component][c];
                float nv = float(nu + a * (v.value - nu));
                if (nv != nu) { nu = nv; ch = true; }
              }
              break;
            }
            case Action::Deform: break;
          }
        }
      slice[std::size_t(k - box.lo.z)] = moved;
      slice_changed[std::size_t(k - box.lo.z)] = ch;
    });
    double total = 0.0;
    for (double v : slice) total += v;
    if (t.action == Action::Add) s.added += total;
    if (t.action == Action::Remove) s.removed += total;
    bool tool_changed = false;
    for (auto c : slice_changed) tool_changed |= c != 0;
    if (tool_changed) flag_blocks(g, box, w.blocks.changed_now);
    changed |= tool_changed;
    if (t.action == Action::Add) flag_blocks(g, box, w.blocks.occupied.flag);
  }
  w.blocks.occupied.rebuild_list();
  return changed;
}

}  // namespace vclay
