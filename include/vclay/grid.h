// vclay/grid.h — the regular cell grid and its 8³ blocks.
//
// Cell (i,j,k) has its centre at h·(i+½, j+½, k+½) in world units; the origin is world (0,0,0).
// Cells are stored x-fastest: index = i + nx·(j + ny·k). The grid is tiled by blocks of
// kBlock³ cells (the last block of an axis may be partial); stages process only the blocks
// where something can change (see docs/architecture.md).
#pragma once
#include <cstdint>
#include <cstddef>
#include <vector>
#include <glm/vec3.hpp>

namespace vclay {

inline constexpr int kBlock = 8;  // block edge (cells)
// The most cells per grid axis that scenes, documents, imports and the engine accept: it
// bounds a grid's memory (512³ cells, 128 M) and keeps cell indices within 32 bits.
inline constexpr int kMaxGridAxis = 512;

struct GridSpec {
  glm::ivec3 size{0};  // cells per axis (nx, ny, nz), each ≥ 1
  double cell = 1.0;   // cell edge h (world units), > 0

  std::size_t cells() const { return std::size_t(size.x) * size.y * size.z; }
  std::size_t index(int i, int j, int k) const {
    return std::size_t(i) + std::size_t(size.x) * (std::size_t(j) + std::size_t(size.y) * k);
  }
  bool inside(int i, int j, int k) const {
    return i >= 0 && j >= 0 && k >= 0 && i < size.x && j < size.y && k < size.z;
  }
  glm::dvec3 centre(int i, int j, int k) const { return cell * (glm::dvec3(i, j, k) + 0.5); }
  glm::ivec3 blocks() const {
    return {(size.x + kBlock - 1) / kBlock, (size.y + kBlock - 1) / kBlock, (size.z + kBlock - 1) / kBlock};
  }
  std::size_t block_count() const { glm::ivec3 b = blocks(); return std::size_t(b.x) * b.y * b.z; }
  // the coordinates (bx, by, bz) of block b (block index x-fastest)
  glm::ivec3 block_coords(std::size_t b) const;
  // the block holding cell (i, j, k)
  std::size_t block_of(int i, int j, int k) const {
    glm::ivec3 b = blocks();
    return std::size_t(i / kBlock) + std::size_t(b.x) * (std::size_t(j / kBlock) + std::size_t(b.y) * std::size_t(k / kBlock));
  }
};

// The coordinates (bx, by, bz) of block b in a grid of `blocks` blocks per axis (x-fastest).
inline glm::ivec3 block_coords(const glm::ivec3& blocks, std::size_t b) {
  const std::size_t nx = std::size_t(blocks.x), ny = std::size_t(blocks.y);
  return {int(b % nx), int(b / nx % ny), int(b / (nx * ny))};
}
inline glm::ivec3 GridSpec::block_coords(std::size_t b) const { return vclay::block_coords(blocks(), b); }

// The cell range [lo, hi) of block b (block index x-fastest).
struct BlockRange { glm::ivec3 lo, hi; };
BlockRange block_range(const GridSpec& g, std::size_t b);

}  // namespace vclay
