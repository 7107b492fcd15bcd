// Internal: cell boxes around tools and the blocks stages visit.
#pragma once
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

// Grow a block set by one block in each of the 26 directions.
void dilate_blocks(const GridSpec& g, std::vector<std::uint8_t>& flag);

}  // namespace vclay
