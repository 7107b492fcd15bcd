// Internal: cell boxes around tools and the blocks stages visit.
#pragma once
#include <cstdint>
#include <cstring>
#include <vector>
#include "vclay/grid.h"
#include "vclay/tool.h"

namespace vclay {

// A box of cells [lo, hi), clipped to the grid (empty when lo ≥ hi on some axis).
struct CellBox {
  glm::ivec3 lo{0}, hi{0};
  bool empty() const { return lo.x >= hi.x || lo.y >= hi.y || lo.z >= hi.z; }
};

// The cells whose centres may lie within `margin` cells of the tool at `pose` (its rotated
// bounding box grown by the margin), clipped to the grid.
CellBox cells_near_tool(const GridSpec& g, const Tool& t, const Pose& pose, double margin);

// Flag every block that meets `box`.
void flag_blocks(const GridSpec& g, const CellBox& box, std::vector<std::uint8_t>& flag);

// fn(b) for each b with flag[b] ≠ 0, ascending. Eight flags are tested at once: a block set
// of a large grid is mostly zeros, and the stages walk theirs several times an iteration.
template <class Fn>
inline void each_flagged(const std::vector<std::uint8_t>& flag, Fn&& fn) {
  const std::size_t n = flag.size();
  std::size_t b = 0;
  for (; b + 8 <= n; b += 8) {
    std::uint64_t word;
    std::memcpy(&word, flag.data() + b, 8);
    if (word == 0) continue;
    for (std::size_t i = b; i < b + 8; ++i)
      if (flag[i]) fn(i);
  }
  for (; b < n; ++b)
    if (flag[b]) fn(b);
}

// Grow a block set by one block in each of the 26 directions.
// `scratch` holds the result while it is made (its memory is reused: no allocation once sized).
void dilate_blocks(const GridSpec& g, std::vector<std::uint8_t>& flag, std::vector<std::uint8_t>& scratch);

}  // namespace vclay
