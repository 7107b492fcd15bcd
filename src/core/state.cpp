// The clay state: channels, building the initial clay, block occupancy.
#include "vclay/state.h"

#include <algorithm>
#include <cmath>
#include <tbb/parallel_for.h>

#include "core/region.h"

namespace vclay {

const Channel* State::channel(const std::string& name) const {
  for (const Channel& c : channels)
    if (c.name == name) return &c;
  return nullptr;
}

State make_state(const GridSpec& grid, const std::vector<Channel>& extra) {
  State s;
  s.grid = grid;
  s.density.assign(grid.cells(), 0.0f);
  s.channels.push_back({"fluidity", 1, {0.0f}, 0});
  s.channels.push_back({"colour", 3, {kClayColour[0], kClayColour[1], kClayColour[2]}, 0});
  for (const Channel& c : extra) s.channels.push_back(c);
  int first = 0;
  for (Channel& c : s.channels) {
    c.first = first;
    first += c.components;
    for (int k = 0; k < c.components; ++k) s.props.emplace_back(grid.cells(), c.default_value[k]);
  }
  return s;
}

void blend_shape(State& s, const Tool& shape, const std::vector<PropertyValue>& values) {
  const GridSpec& g = s.grid;
  const Pose pose = pose_at(shape, 0.0);
  CellBox box = cells_near_tool(g, shape, pose, 1.0);
  tbb::parallel_for(box.lo.z, box.hi.z, [&](int k) {
    for (int j = box.lo.y; j < box.hi.y; ++j)
      for (int i = box.lo.x; i < box.hi.x; ++i) {
        double cov = coverage(shape, pose, g.centre(i, j, k), g.cell);
        if (cov <= 0.0) continue;
        std::size_t c = g.index(i, j, k);
        double old = s.density[c];
        double w_old = (1.0 - cov) * old;
        double rho = cov + w_old;
        for (const PropertyValue& v : values) {
          float& nu = s.props[v.component][c];
          nu = float((cov * v.value + w_old * nu) / rho);
        }
        s.density[c] = float(rho);
      }
  });
}

bool block_holds_clay(const State& s, std::size_t b) {
  const GridSpec& g = s.grid;
  const BlockRange r = block_range(g, b);
  for (int k = r.lo.z; k < r.hi.z; ++k)
    for (int j = r.lo.y; j < r.hi.y; ++j) {
      const float* row = s.density.data() + g.index(0, j, k);
      for (int i = r.lo.x; i < r.hi.x; ++i)
        if (row[i] > 0.0f) return true;
    }
  return false;
}

void reset_accounting(State& s) {
  double m = 0.0;
  for (float v : s.density) m += v;
  s.initial_mass = m;
  s.added = s.removed = 0.0;
}

}  // namespace vclay
