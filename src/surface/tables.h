// Case tables of the dual-cube polygonisers (docs/surface.md), built once on first use.
//
// A dual cube's corners are numbered c = x + 2y + 4z (x, y, z ∈ {0,1}); its case is the
// bitmask of the corners with ρ ≥ ½. A vertex of the mesh lies on an edge of the cube from
// corner `a` toward corner `a + dir` (dir = 1, 2, 4 for the cube edges; 3, 5, 6, 7 for the
// face and body diagonals of marching tetrahedra), packed as a | dir << 3.
#pragma once
#include <cstdint>
#include <vector>

#include "vclay/surface.h"

namespace vclay::surface_internal {

inline int edge_corner(std::uint8_t e) { return e & 7; }
inline int edge_dir(std::uint8_t e) { return e >> 3; }

struct CaseTable {
  // triangles of case c: edges[first[c] .. first[c + 1]), three per triangle, counter-clockwise
  // seen from the side of the corners with ρ < ½
  std::vector<std::uint16_t> first;  // 257 entries
  std::vector<std::uint8_t> edges;
  std::vector<int> dirs;             // the edge directions the method puts vertices on
};

const CaseTable& case_table(SurfaceMethod m);

}  // namespace vclay::surface_internal
