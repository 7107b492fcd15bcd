// Grid geometry: blocks and the 26-neighbourhood.
#include "vclay/grid.h"

#include <algorithm>
#include <cmath>
#include <glm/common.hpp>

#include "core/region.h"
#include "core/stencil.h"

namespace vclay {

BlockRange block_range(const GridSpec& g, std::size_t b) {
  const glm::ivec3 lo = g.block_coords(b) * kBlock;
  glm::ivec3 hi = glm::min(lo + kBlock, g.size);
  return {lo, hi};
}

namespace {
struct Table {
  Neighbour n[26];
  Table() {
    int c = 0;
    for (int dk = -1; dk <= 1; ++dk)
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          int order = std::abs(di) + std::abs(dj) + std::abs(dk);
          if (order == 0) continue;
          double len = std::sqrt(double(order));
          double s = order == 1 ? 14.0 : order == 2 ? 3.0 : 1.0;
          n[c++] = {di, dj, dk, len, s};
        }
  }
};
const Table kTable;
}  // namespace

const Neighbour* neighbours26() { return kTable.n; }

}  // namespace vclay
