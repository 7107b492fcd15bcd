// Cell boxes around tools and block sets.
#include "core/region.h"

#include <algorithm>
#include <cmath>
#include <glm/mat3x3.hpp>

namespace vclay {

CellBox cells_near_tool(const GridSpec& g, const Tool& t, const Pose& pose, double margin) {
  glm::dvec3 he = shape_half_extent(t.shape);
  glm::dmat3 R = glm::mat3_cast(rotation_of(pose));
  // half extent of the rotated box: Σ |R_ij|·he_j
  glm::dvec3 w{0.0};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) w[r] += std::abs(R[c][r]) * he[c];
  glm::dvec3 lo = (pose.pos - w) / g.cell - margin - 0.5;
  glm::dvec3 hi = (pose.pos + w) / g.cell + margin + 0.5;
  CellBox b;
  for (int a = 0; a < 3; ++a) {
    double l = std::floor(lo[a]), h = std::ceil(hi[a]) + 1;
    b.lo[a] = int(std::clamp(l, 0.0, double(g.size[a])));
    b.hi[a] = int(std::clamp(h, 0.0, double(g.size[a])));
  }
  return b;
}

void flag_blocks(const GridSpec& g, const CellBox& box, std::vector<std::uint8_t>& flag) {
  if (box.empty()) return;
  glm::ivec3 nb = g.blocks();
  glm::ivec3 lo = box.lo / kBlock, hi = (box.hi - 1) / kBlock;
  for (int z = lo.z; z <= hi.z; ++z)
    for (int y = lo.y; y <= hi.y; ++y)
      for (int x = lo.x; x <= hi.x; ++x) flag[std::size_t(x) + std::size_t(nb.x) * (y + std::size_t(nb.y) * z)] = 1;
}

void dilate_blocks(const GridSpec& g, std::vector<std::uint8_t>& flag, std::vector<std::uint8_t>& out) {
  const glm::ivec3 nb = g.blocks();
  out.assign(flag.size(), 0);
  each_flagged(flag, [&](std::size_t b) {
    const glm::ivec3 xyz = block_coords(nb, b);
    const int x = xyz.x, y = xyz.y, z = xyz.z;
    for (int dz = std::max(z - 1, 0); dz <= std::min(z + 1, nb.z - 1); ++dz)
      for (int dy = std::max(y - 1, 0); dy <= std::min(y + 1, nb.y - 1); ++dy)
        for (int dx = std::max(x - 1, 0); dx <= std::min(x + 1, nb.x - 1); ++dx)
          out[std::size_t(dx) + std::size_t(nb.x) * (dy + std::size_t(nb.y) * dz)] = 1;
  });
  flag.swap(out);
}

}  // namespace vclay
