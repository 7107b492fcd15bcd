// Iso-surface extraction over blocks, and the incremental Mesher (surface.h, docs/surface.md).
//
// The dual grid's corners are the cell centres, padded by one empty layer: corner p ∈ [−1, n]
// per axis. Dual cube m (its lowest corner, m ∈ [−1, n−1]) belongs to the grid block holding
// cell m (block 0 also takes m = −1). A cube owns the edges leaving its lowest corner toward
// +x, +y, +z (and the diagonals for marching tetrahedra), so each vertex has one owner.
//
// First each block is classed from its own cells (all ρ < ½, all ≥ ½, or mixed); a block whose
// cubes reach only blocks of one unmixed class (the padding counting as outside) has no
// surface and is skipped. Per remaining block, serially: (1) copy ρ around the block, (2) make
// the vertices of its own crossing edges, in scan order, (3) emit the triangles of its cubes
// from the case table; a triangle corner on an edge owned by a +x/+y/+z neighbour block is
// kept as (neighbour, edge code) and linked, once every block is extracted, by binary search
// in the neighbour's sorted edge codes. Assembly concatenates the blocks in block order: the
// mesh is the same for any thread count.
#include <algorithm>
#include <bit>
#include <cassert>
#include <cmath>
#include <cstring>
#include <memory>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "surface/tables.h"
#include "vclay/surface.h"

namespace vclay {

namespace {

using namespace surface_internal;

constexpr int kSpan = kBlock + 1;       // most cube origins per block axis (block 0 adds the pad cube −1)
constexpr int kLocal = kSpan + 3;       // density copy: corners c0 − 1 … c1 + 1
// A vertex never sits on a corner (where the distinct vertices of that corner's edges would
// coincide and their triangles touch): vertices are placed on the level set of the density
// with values nearer ½ than kGap pushed to ½ ± kGap. Being one field's level set, the pieces
// of surface around a corner stay consistent (clamping each edge's parameter alone would not).
constexpr float kGap = 1.0f / 64.0f;
float away_from_half(float r) { return r >= 0.5f ? std::max(r, 0.5f + kGap) : std::min(r, 0.5f - kGap); }

// A triangle corner: the vertex's block as neighbour bits dx | dy << 1 | dz << 2 (0: this
// block) above kSlotShift, the vertex's index in that block below.
constexpr int kSlotShift = 29;
constexpr std::uint32_t kLocalMask = (1u << kSlotShift) - 1;

struct Foreign {
  std::uint32_t at;    // position in BlockMesh::tris
  std::uint32_t code;  // neighbour bits << 16 | edge code in that neighbour
};

struct BlockMesh {
  std::vector<std::uint32_t> keys;     // codes of the owned vertices' edges, ascending
  std::vector<glm::vec3> positions, normals, colours;  // the owned vertices, in the order of keys
  std::vector<float> fluidity;
  std::vector<std::uint32_t> tris;     // 3 per triangle: neighbour bits << kSlotShift | index there
  std::vector<Foreign> foreign;        // the corners owned by neighbours, linked after extraction
  void clear() {
    keys.clear(); positions.clear(); normals.clear(); colours.clear(); fluidity.clear(); tris.clear(); foreign.clear();
  }
  void reserve(std::size_t vertices) {
    keys.reserve(vertices); positions.reserve(vertices); normals.reserve(vertices); colours.reserve(vertices);
    fluidity.reserve(vertices); tris.reserve(6 * vertices); foreign.reserve(vertices);
  }
};

// edge code inside a block: (cube origin − block's first cube origin) linearised, then the direction
std::uint32_t edge_code(glm::ivec3 local, int dir) {
  return std::uint32_t(((local.z * kSpan + local.y) * kSpan + local.x) << 3 | dir);
}

glm::ivec3 dir_offset(int dir) { return {dir & 1, (dir >> 1) & 1, (dir >> 2) & 1}; }

struct BlockGeometry {
  glm::ivec3 block;  // block coordinates
  glm::ivec3 c0, c1; // cube origins [c0, c1)
};

BlockGeometry block_geometry(const GridSpec& g, std::size_t b) {
  BlockRange r = block_range(g, b);
  glm::ivec3 nb = g.blocks();
  BlockGeometry geo;
  geo.block = block_coords(nb, b);
  geo.c0 = r.lo - glm::ivec3(r.lo.x == 0, r.lo.y == 0, r.lo.z == 0);
  geo.c1 = r.hi;
  return geo;
}

constexpr int kCorners = kSpan + 1;  // cube corners per block axis, at most

struct Scratch {
  float rho[kLocal * kLocal * kLocal];
  std::uint16_t row[kCorners * kCorners];  // [z][y]: bit x set when corner c0 + (x,y,z) has ρ ≥ ½
  std::uint32_t slot[kSpan * kSpan * kSpan * 8];
};

// Block classes: no cell with ρ ≥ ½, every cell with ρ ≥ ½, or both kinds.
enum : std::uint8_t { kOutside = 0, kInside = 1, kMixed = 2 };

std::uint8_t block_class(const State& s, std::size_t b) {
  const GridSpec& g = s.grid;
  const BlockRange r = block_range(g, b);
  int in = 0, all = 0;
  for (int k = r.lo.z; k < r.hi.z; ++k)
    for (int j = r.lo.y; j < r.hi.y; ++j) {
      const float* row = &s.density[g.index(0, j, k)];
      for (int i = r.lo.x; i < r.hi.x; ++i) in += row[i] >= 0.5f;
      all += r.hi.x - r.lo.x;
    }
  return in == 0 ? kOutside : in == all ? kInside : kMixed;
}

// Whether block b's cubes can hold surface: their corners reach blocks b + {0,1}³, and the
// padding beyond the grid's faces (outside).
bool may_have_surface(const GridSpec& g, const std::vector<std::uint8_t>& classes, std::size_t b) {
  const BlockGeometry geo = block_geometry(g, b);
  const glm::ivec3 nb = g.blocks();
  std::uint8_t seen = 0;  // bit per class met
  for (int ax = 0; ax < 3; ++ax)
    if (geo.block[ax] == 0 || geo.block[ax] == nb[ax] - 1) seen |= 1 << kOutside;
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) {
        const glm::ivec3 q = geo.block + glm::ivec3(dx, dy, dz);
        if (q.x < nb.x && q.y < nb.y && q.z < nb.z) seen |= 1 << classes[std::size_t(q.x + nb.x * (q.y + nb.y * q.z))];
      }
  return seen != 1 << kOutside && seen != 1 << kInside;
}

Scratch& scratch() {
  thread_local Scratch sc;
  return sc;
}

// Extracts block b of state s into out (its foreign corners still to be linked).
void extract_block(const State& s, const CaseTable& table, std::size_t b, BlockMesh& out) {
  out.clear();
  const GridSpec& g = s.grid;
  const BlockGeometry geo = block_geometry(g, b);
  Scratch& sc = scratch();
  // (1) ρ over corners o … c1 + 1, zero outside the grid
  const glm::ivec3 o = geo.c0 - 1;
  const glm::ivec3 n = geo.c1 - geo.c0 + 3;  // local extent per axis (≤ kLocal)
  auto L = [&](int x, int y, int z) { return (z * kLocal + y) * kLocal + x; };  // local index of corner o + (x,y,z)
  const bool interior = g.inside(o.x, o.y, o.z) && g.inside(o.x + n.x - 1, o.y + n.y - 1, o.z + n.z - 1);
  for (int z = 0; z < n.z; ++z)
    for (int y = 0; y < n.y; ++y) {
      float* row = &sc.rho[L(0, y, z)];
      if (interior) {
        std::memcpy(row, &s.density[g.index(o.x, o.y + y, o.z + z)], sizeof(float) * std::size_t(n.x));
        continue;
      }
      for (int x = 0; x < n.x; ++x) {
        int i = o.x + x, j = o.y + y, k = o.z + z;
        row[x] = g.inside(i, j, k) ? s.density[g.index(i, j, k)] : 0.0f;
      }
    }
  // inside flags over the cubes' corners c0 … c1, one bit mask per row of corners
  const glm::ivec3 m = n - 2;  // corners per axis
  auto R = [&](int y, int z) { return std::uint32_t(sc.row[z * kCorners + y]); };
  const std::uint32_t full_row = (1u << m.x) - 1;
  bool some_in = false, all_in = true;
  for (int z = 0; z < m.z; ++z)
    for (int y = 0; y < m.y; ++y) {
      const float* r = &sc.rho[L(1, y + 1, z + 1)];
      std::uint32_t bits = 0;
      for (int x = 0; x < m.x; ++x) bits |= std::uint32_t(r[x] >= 0.5f) << x;
      sc.row[z * kCorners + y] = std::uint16_t(bits);
      some_in |= bits != 0;
      all_in &= bits == full_row;
    }
  if (!some_in || all_in) return;

  const double h = g.cell;
  const std::vector<float>& fl = s.props[std::size_t(kFluidity)];
  const std::vector<float>* col[3] = {&s.props[std::size_t(kColour)], &s.props[std::size_t(kColour + 1)],
                                      &s.props[std::size_t(kColour + 2)]};
  // gradient of ρ at local corner q (unscaled): central differences along each axis, averaged
  // across it with weights (1, 2, 1) in each of the two other axes (a Sobel gradient: the ρ of a
  // smooth surface is clamped to 0 and 1 a cell away from it, and a plain central difference
  // that reaches a clamped cell turns toward the lattice's axes — the rings a smooth ball
  // showed)
  auto gradient = [&](glm::ivec3 q) {
    glm::vec3 gsum(0.0f);
    for (int b = -1; b <= 1; ++b)
      for (int a = -1; a <= 1; ++a) {
        const float w = float((2 - std::abs(a)) * (2 - std::abs(b)));
        gsum.x += w * (sc.rho[L(q.x + 1, q.y + a, q.z + b)] - sc.rho[L(q.x - 1, q.y + a, q.z + b)]);
        gsum.y += w * (sc.rho[L(q.x + a, q.y + 1, q.z + b)] - sc.rho[L(q.x + a, q.y - 1, q.z + b)]);
        gsum.z += w * (sc.rho[L(q.x + a, q.y + b, q.z + 1)] - sc.rho[L(q.x + a, q.y + b, q.z - 1)]);
      }
    return gsum;
  };
  // the vertex on the edge from corner c0 + (x,y,z) along dir
  auto make_vertex = [&](int x, int y, int z, int dir, bool a_inside) {
    const glm::ivec3 d = dir_offset(dir);
    const glm::ivec3 la(x + 1, y + 1, z + 1);  // local ρ coordinates of the edge's ends
    const glm::ivec3 lb = la + d;
    const float ra = sc.rho[L(la.x, la.y, la.z)], rb = sc.rho[L(lb.x, lb.y, lb.z)];
    const float ga = away_from_half(ra), gb = away_from_half(rb);
    const float t = (ga - 0.5f) / (ga - gb);
    const glm::ivec3 pa = geo.c0 + glm::ivec3(x, y, z), pb = pa + d;
    const glm::dvec3 fd = glm::dvec3(d) * double(t);
    out.positions.push_back(glm::vec3(h * (glm::dvec3(pa) + 0.5 + fd)));
    // trilinear interpolation of the corner gradients over cube pa (only corners of non-zero
    // weight: the edge's two ends for a cube edge)
    glm::vec3 grad(0.0f);
    for (int c = 0; c < 8; ++c) {
      if (c & ~dir) continue;  // a corner off the edge's axes has weight 0
      float w = 1.0f;
      for (int ax = 0; ax < 3; ++ax)
        if (d[ax]) w *= ((c >> ax) & 1) ? t : 1.0f - t;
      grad += w * gradient(la + dir_offset(c));
    }
    const float len = std::sqrt(grad.x * grad.x + grad.y * grad.y + grad.z * grad.z);
    out.normals.push_back(len > 1e-12f ? -grad / len
                                       : glm::vec3(d) * (a_inside ? 1.0f : -1.0f) / std::sqrt(float(d.x + d.y + d.z)));
    // properties, ρ-weighted along the edge (an end outside the grid has ρ = 0)
    const float wa = (1.0f - t) * ra, wb = t * rb, wsum = wa + wb;
    const std::size_t ca = g.inside(pa.x, pa.y, pa.z) ? g.index(pa.x, pa.y, pa.z) : 0;
    const std::size_t cb = g.inside(pb.x, pb.y, pb.z) ? g.index(pb.x, pb.y, pb.z) : 0;
    auto mix = [&](const std::vector<float>& p) {
      float a = wa > 0.0f ? wa * p[ca] : 0.0f, bb = wb > 0.0f ? wb * p[cb] : 0.0f;
      return (a + bb) / wsum;
    };
    out.colours.push_back(glm::vec3(mix(*col[0]), mix(*col[1]), mix(*col[2])));
    out.fluidity.push_back(mix(fl));
    const std::uint32_t code = edge_code({x, y, z}, dir);
    sc.slot[code] = std::uint32_t(out.keys.size());
    out.keys.push_back(code);
  };

  // (2) vertices of the owned crossing edges, cube by cube in scan order, directions ascending
  const glm::ivec3 cubes = geo.c1 - geo.c0;
  const std::uint32_t row_of_cubes = (1u << cubes.x) - 1;
  for (int z = 0; z < cubes.z; ++z)
    for (int y = 0; y < cubes.y; ++y) {
      const std::uint32_t r00 = R(y, z), r10 = R(y + 1, z), r01 = R(y, z + 1), r11 = R(y + 1, z + 1);
      // bit x of cross[dir]: the edge from corner (x,y,z) along dir crosses ½
      std::uint32_t cross[8] = {0, r00 ^ (r00 >> 1), r00 ^ r10, r00 ^ (r10 >> 1), r00 ^ r01, r00 ^ (r01 >> 1), r00 ^ r11, r00 ^ (r11 >> 1)};
      std::uint32_t any = 0;
      for (int dir : table.dirs) any |= cross[dir];
      for (any &= row_of_cubes; any; any &= any - 1) {
        const int x = std::countr_zero(any);
        for (int dir : table.dirs)
          if ((cross[dir] >> x) & 1) make_vertex(x, y, z, dir, (r00 >> x) & 1);
      }
    }

  // (3) triangles of the cubes with corners on both sides
  for (int z = 0; z < cubes.z; ++z)
    for (int y = 0; y < cubes.y; ++y) {
      const std::uint32_t r00 = R(y, z), r10 = R(y + 1, z), r01 = R(y, z + 1), r11 = R(y + 1, z + 1);
      const std::uint32_t ones = r00 & (r00 >> 1) & r10 & (r10 >> 1) & r01 & (r01 >> 1) & r11 & (r11 >> 1);
      const std::uint32_t some = r00 | (r00 >> 1) | r10 | (r10 >> 1) | r01 | (r01 >> 1) | r11 | (r11 >> 1);
      for (std::uint32_t active = some & ~ones & row_of_cubes; active; active &= active - 1) {
        const int x = std::countr_zero(active);
        const int c = int(((r00 >> x) & 3) | ((r10 >> x) & 3) << 2 | ((r01 >> x) & 3) << 4 | ((r11 >> x) & 3) << 6);
        for (int e = table.first[std::size_t(c)]; e < table.first[std::size_t(c + 1)]; ++e) {
          const std::uint8_t edge = table.edges[std::size_t(e)];
          const glm::ivec3 p = glm::ivec3(x, y, z) + dir_offset(edge_corner(edge));  // edge origin, block-local
          const int dir = edge_dir(edge);
          const glm::ivec3 over(p.x >= cubes.x, p.y >= cubes.y, p.z >= cubes.z);
          if (over == glm::ivec3(0)) {
            out.tris.push_back(sc.slot[edge_code(p, dir)]);
          } else {
            // owned by a +x/+y/+z neighbour, whose first cube origin is our c1 on those axes
            const glm::ivec3 lp = p - over * cubes;
            out.foreign.push_back({std::uint32_t(out.tris.size()), std::uint32_t(over.x | over.y << 1 | over.z << 2) << 16 | edge_code(lp, dir)});
            out.tris.push_back(0);
          }
        }
      }
    }
}

// Per block, whether it holds clay (ρ > 0 in some cell).
std::vector<std::uint8_t> occupied_blocks(const State& s) {
  std::vector<std::uint8_t> occ(s.grid.block_count(), 0);
  tbb::parallel_for(std::size_t(0), occ.size(), [&](std::size_t b) { occ[b] = block_holds_clay(s, b); });
  return occ;
}

// Hashes of the blocks flagged in `need` (the others are left as they are) over their density,
// fluidity and colour, the properties counted only where ρ > 0; 0 for a block without clay.
// One FNV-1a lane per x offset in a block, so a row's multiply chains run side by side; rows
// are read whole along x, one layer of blocks per task, so the reads stream.
void hash_blocks(const State& s, const std::vector<std::uint8_t>& need, std::vector<std::uint64_t>& out) {
  const GridSpec& g = s.grid;
  const glm::ivec3 bc = g.blocks();
  auto bits = [](float f) { std::uint32_t u; std::memcpy(&u, &f, 4); return u; };
  const float* prop[4] = {s.props[std::size_t(kFluidity)].data(), s.props[std::size_t(kColour)].data(),
                          s.props[std::size_t(kColour + 1)].data(), s.props[std::size_t(kColour + 2)].data()};
  tbb::parallel_for(0, bc.z * bc.y, [&](int layer) {
    const int bz = layer / bc.y, by = layer % bc.y;
    const std::size_t first = std::size_t(bc.x) * std::size_t(layer);  // block (0, by, bz)
    bool needed = false;
    for (int bx = 0; bx < bc.x; ++bx) needed |= need[first + std::size_t(bx)] != 0;
    if (!needed) return;
    std::vector<std::uint64_t> lane(std::size_t(g.size.x));  // per cell column of the row of blocks
    for (int x = 0; x < g.size.x; ++x) lane[std::size_t(x)] = 0xcbf29ce484222325ull + std::uint64_t(x % kBlock);
    std::vector<std::uint32_t> any(std::size_t(bc.x), 0);
    const int k1 = std::min((bz + 1) * kBlock, g.size.z), j1 = std::min((by + 1) * kBlock, g.size.y);
    for (int k = bz * kBlock; k < k1; ++k)
      for (int j = by * kBlock; j < j1; ++j)
        for (int bx = 0; bx < bc.x; ++bx) {
          if (!need[first + std::size_t(bx)]) continue;
          const int x0 = bx * kBlock, w = std::min(x0 + kBlock, g.size.x) - x0;
          const std::size_t row = g.index(x0, j, k);
          std::uint32_t keep[kBlock] = {}, seen = 0;
          std::uint64_t* h = &lane[std::size_t(x0)];
          for (int x = 0; x < w; ++x) {
            const float rho = s.density[row + std::size_t(x)];
            keep[x] = rho > 0.0f ? ~0u : 0u;
            seen |= keep[x];
            h[x] = (h[x] ^ bits(rho)) * 0x100000001b3ull;
          }
          // word by word across the row: eight independent chains
          for (const float* p : prop)
            for (int x = 0; x < w; ++x) h[x] = (h[x] ^ (bits(p[row + std::size_t(x)]) & keep[x])) * 0x100000001b3ull;
          any[std::size_t(bx)] |= seen;
        }
    for (int bx = 0; bx < bc.x; ++bx) {
      if (!need[first + std::size_t(bx)]) continue;
      std::uint64_t h = 0;
      for (int x = bx * kBlock; x < std::min((bx + 1) * kBlock, g.size.x); ++x)
        h = (h ^ lane[std::size_t(x)]) * 0x9e3779b97f4a7c15ull + std::uint64_t(x);
      out[first + std::size_t(bx)] = any[std::size_t(bx)] ? (h ? h : 1) : 0;
    }
  });
}

bool same_grid(const GridSpec& a, const GridSpec& b) { return a.size == b.size && a.cell == b.cell; }

// The per-block meshes of one grid and their assembly (Mesher's state).
struct BlockMesher {
  SurfaceOptions options;
  GridSpec grid;
  bool started = false;
  std::vector<std::unique_ptr<BlockMesh>> blocks;  // null: no surface (allocated on first use)
  std::vector<std::uint8_t> classes;  // per grid block: kOutside, kInside, kMixed
  std::vector<std::uint64_t> hashes;  // per grid block (Mesher::update only)
  SurfaceMesh mesh;
  std::size_t remeshed = 0;
  // assembly state: where each block's vertices and triangle corners start in `mesh`, and
  // the blocks re-extracted or re-linked since the last assembly
  std::vector<std::size_t> voff, toff;
  std::vector<std::size_t> old_voff, old_toff;  // the previous assembly's (kept: at 256³ each
                                                // is 256 KiB, which a fresh vector would map
                                                // and fault in on every update)
  std::vector<std::uint8_t> touched;

  void start(const GridSpec& g) {
    grid = g;
    started = true;
    blocks.clear();
    blocks.resize(g.block_count());
    voff.assign(g.block_count() + 1, 0);
    toff.assign(g.block_count() + 1, 0);
    touched.assign(g.block_count(), 1);
    classes.assign(g.block_count(), kOutside);
    hashes.assign(g.block_count(), 0);
  }

  std::size_t neighbour(std::size_t b, int over) const {
    const glm::ivec3 bc = grid.blocks();
    return b + std::size_t(over & 1) + std::size_t(bc.x) * (std::size_t((over >> 1) & 1) + std::size_t(bc.y) * std::size_t(over >> 2));
  }

  // Re-classes the changed blocks (all of them when `all`), re-extracts the blocks that read
  // them, links the corners that point into re-extracted blocks, and reassembles the mesh.
  void rebuild(const State& s, const std::vector<std::uint8_t>& changed, bool all) {
    const CaseTable& table = case_table(options.method);
    const std::size_t nb = blocks.size();
    if (!all && std::find(changed.begin(), changed.end(), std::uint8_t(1)) == changed.end()) {
      remeshed = 0;  // nothing changed: the mesh stands (the passes below would do nothing)
      return;
    }
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nb, 8), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t b = r.begin(); b < r.end(); ++b)
        if (all || changed[b]) classes[b] = block_class(s, b);
    });
    const std::vector<std::uint32_t> dirty = all ? every_block() : around(changed, -1, 1);
    std::vector<std::uint32_t> work;  // the dirty blocks that may hold surface
    for (std::uint32_t b : dirty) {
      if (may_have_surface(grid, classes, b)) work.push_back(b);
      else if (blocks[b]) blocks[b]->clear();
    }
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, work.size(), 1), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t q = r.begin(); q < r.end(); ++q) {
        std::unique_ptr<BlockMesh>& bm = blocks[work[q]];
        if (!bm) bm = std::make_unique<BlockMesh>();
        extract_block(s, table, work[q], *bm);
      }
    });
    for (std::uint32_t b : dirty) touched[b] = 1;
    remeshed = dirty.size();
    // a block's foreign corners point into its +x/+y/+z neighbours
    std::vector<std::uint32_t> relink;
    if (all) {
      relink = dirty;
    } else {
      std::vector<std::uint8_t> flag(nb, 0);
      for (std::uint32_t b : dirty) flag[b] = 1;
      relink = around(flag, -1, 0);
    }
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, relink.size(), 16), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t q = r.begin(); q < r.end(); ++q) link(relink[q]);
    });
    for (std::uint32_t b : relink) touched[b] = 1;
    assemble();
  }

  void link(std::size_t b) {
    if (!blocks[b]) return;
    BlockMesh& bm = *blocks[b];
    for (const Foreign& f : bm.foreign) {
      const std::uint32_t over = f.code >> 16, code = f.code & 0xffffu;
      const std::vector<std::uint32_t>& keys = blocks[neighbour(b, int(over))]->keys;
      auto it = std::lower_bound(keys.begin(), keys.end(), code);
      assert(it != keys.end() && *it == code);
      bm.tris[f.at] = over << kSlotShift | std::uint32_t(it - keys.begin());
    }
  }

  // Concatenates the blocks in block order. A block that was not touched, and whose own
  // offsets and its neighbours' vertex offsets did not move, is already in place.
  void assemble() {
    const std::size_t nb = blocks.size();
    old_voff.assign(voff.begin(), voff.end());
    old_toff.assign(toff.begin(), toff.end());
    for (std::size_t b = 0; b < nb; ++b) {
      voff[b + 1] = voff[b] + (blocks[b] ? blocks[b]->keys.size() : 0);
      toff[b + 1] = toff[b] + (blocks[b] ? blocks[b]->tris.size() : 0);
    }
    // room to grow by half before a reallocation (untouched capacity costs no page faults)
    auto fit = [](auto& v, std::size_t n) {
      if (n > v.capacity()) v.reserve(n + n / 2);
      v.resize(n);
    };
    fit(mesh.positions, voff[nb]);
    fit(mesh.normals, voff[nb]);
    fit(mesh.colours, voff[nb]);
    fit(mesh.fluidity, voff[nb]);
    fit(mesh.indices, toff[nb]);
    const glm::ivec3 bc = grid.blocks();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nb, 32), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t b = r.begin(); b < r.end(); ++b) {
        if (!blocks[b] || (blocks[b]->tris.empty() && blocks[b]->keys.empty())) continue;
        const BlockMesh& bm = *blocks[b];
        // the first vertex of this block and of each +x/+y/+z neighbour
        std::uint32_t first[8] = {};
        bool moved = touched[b] || voff[b] != old_voff[b] || toff[b] != old_toff[b];
        const glm::ivec3 at = block_geometry(grid, b).block;
        for (int over = 0; over < 8; ++over) {
          const glm::ivec3 q = at + dir_offset(over);
          if (q.x >= bc.x || q.y >= bc.y || q.z >= bc.z) continue;
          const std::size_t o = neighbour(b, over);
          first[over] = std::uint32_t(voff[o]);
          moved |= voff[o] != old_voff[o];
        }
        if (!moved) continue;
        const std::size_t nv = bm.keys.size();
        std::copy_n(bm.positions.data(), nv, mesh.positions.data() + voff[b]);
        std::copy_n(bm.normals.data(), nv, mesh.normals.data() + voff[b]);
        std::copy_n(bm.colours.data(), nv, mesh.colours.data() + voff[b]);
        std::copy_n(bm.fluidity.data(), nv, mesh.fluidity.data() + voff[b]);
        std::uint32_t* out = mesh.indices.data() + toff[b];
        for (std::size_t q = 0; q < bm.tris.size(); ++q) out[q] = first[bm.tris[q] >> kSlotShift] + (bm.tris[q] & kLocalMask);
      }
    });
    std::fill(touched.begin(), touched.end(), 0);
  }

  std::vector<std::uint32_t> every_block() const {
    std::vector<std::uint32_t> all(blocks.size());
    for (std::size_t b = 0; b < all.size(); ++b) all[b] = std::uint32_t(b);
    return all;
  }

  // The blocks within [lo, hi] blocks (per axis) of a flagged block, ascending.
  std::vector<std::uint32_t> around(const std::vector<std::uint8_t>& flagged, int lo, int hi) const {
    const glm::ivec3 bc = grid.blocks();
    std::vector<std::uint8_t> flag(blocks.size(), 0);
    for (int k = 0; k < bc.z; ++k)
      for (int j = 0; j < bc.y; ++j)
        for (int i = 0; i < bc.x; ++i) {
          if (!flagged[std::size_t(i + bc.x * (j + bc.y * k))]) continue;
          for (int c = std::max(k + lo, 0); c <= std::min(k + hi, bc.z - 1); ++c)
            for (int b = std::max(j + lo, 0); b <= std::min(j + hi, bc.y - 1); ++b)
              for (int a = std::max(i + lo, 0); a <= std::min(i + hi, bc.x - 1); ++a) flag[std::size_t(a + bc.x * (b + bc.y * c))] = 1;
        }
    std::vector<std::uint32_t> list;
    for (std::size_t b = 0; b < flag.size(); ++b)
      if (flag[b]) list.push_back(std::uint32_t(b));
    return list;
  }
};

}  // namespace

struct Mesher::Impl : BlockMesher {};

Mesher::Mesher(const SurfaceOptions& options) : impl_(std::make_unique<Impl>()) { impl_->options = options; }
Mesher::~Mesher() = default;
Mesher::Mesher(Mesher&&) noexcept = default;
Mesher& Mesher::operator=(Mesher&&) noexcept = default;

const SurfaceMesh& Mesher::mesh() const { return impl_->mesh; }
std::size_t Mesher::last_remeshed_blocks() const { return impl_->remeshed; }

const SurfaceMesh& Mesher::update(const State& s) {
  Impl& m = *impl_;
  const bool fresh = !m.started || !same_grid(m.grid, s.grid);
  if (fresh) m.start(s.grid);
  // hash the blocks that hold clay now or held it at the last update
  const std::size_t nb = m.blocks.size();
  std::vector<std::uint8_t> need = occupied_blocks(s), changed(nb, 0);
  for (std::size_t b = 0; b < nb; ++b) need[b] |= m.hashes[b] != 0;
  std::vector<std::uint64_t> before = m.hashes;
  hash_blocks(s, need, m.hashes);
  for (std::size_t b = 0; b < nb; ++b) changed[b] = m.hashes[b] != before[b];
  m.rebuild(s, changed, fresh);
  return m.mesh;
}

const SurfaceMesh& Mesher::update(const State& s, const std::vector<std::uint32_t>& changed_blocks) {
  Impl& m = *impl_;
  const bool fresh = !m.started || !same_grid(m.grid, s.grid);
  if (fresh) m.start(s.grid);
  std::vector<std::uint8_t> changed(m.blocks.size(), 0);
  for (std::uint32_t b : changed_blocks)
    if (b < changed.size()) changed[b] = 1;
  // keep the hashes current for a later update(s)
  hash_blocks(s, fresh ? occupied_blocks(s) : changed, m.hashes);
  m.rebuild(s, changed, fresh);
  return m.mesh;
}

SurfaceMesh extract_surface(const State& s, const SurfaceOptions& options) {
  BlockMesher m;
  m.options = options;
  m.start(s.grid);
  m.rebuild(s, {}, true);
  return std::move(m.mesh);
}

}  // namespace vclay
