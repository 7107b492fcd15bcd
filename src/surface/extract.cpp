// Iso-surface extraction over blocks, and the incremental Mesher (surface.h, docs/surface.md).
//
// The dual grid's corners are the cell centres, padded by one empty layer: corner p ∈ [−1, n]
// per axis. Dual cube m (its lowest corner, m ∈ [−1, n−1]) belongs to the grid block holding
// cell m (block 0 also takes m = −1). A cube owns the edges leaving its lowest corner toward
// +x, +y, +z (and the diagonals for marching tetrahedra), so each vertex has one owner.
//
// Per block, serially: (1) copy ρ around the block, (2) make the vertices of its own crossing
// edges, in scan order, (3) emit the triangles of its cubes from the case table; a triangle
// corner on an edge owned by a +x/+y/+z neighbour block is kept as (neighbour, edge code).
// Assembly concatenates the blocks in block order and resolves those references by binary
// search in the neighbour's sorted edge codes: the mesh is the same for any thread count.
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "surface/tables.h"
#include "vclay/surface.h"

namespace vclay {

namespace {

using namespace surface_internal;

constexpr int kSpan = kBlock + 1;       // most cube origins per block axis (block 0 adds the pad cube −1)
constexpr int kLocal = kSpan + 3;       // density copy: corners c0 − 1 … c1 + 1
constexpr std::uint32_t kForeign = 0x80000000u;
// A vertex never sits on a corner (where the distinct vertices of that corner's edges would
// coincide and their triangles touch): vertices are placed on the level set of the density
// with values nearer ½ than kGap pushed to ½ ± kGap. Being one field's level set, the pieces
// of surface around a corner stay consistent (clamping each edge's parameter alone would not).
constexpr float kGap = 1.0f / 64.0f;
float away_from_half(float r) { return r >= 0.5f ? std::max(r, 0.5f + kGap) : std::min(r, 0.5f - kGap); }

struct Vertex {
  glm::vec3 pos, normal, colour;
  float fluidity;
};

struct BlockMesh {
  std::vector<std::uint32_t> keys;  // codes of the owned vertices' edges, ascending
  std::vector<Vertex> verts;        // the owned vertices, in the order of keys
  std::vector<std::uint32_t> tris;  // 3 per triangle: own vertex index, or kForeign | neighbour << 16 | code
  void clear() { keys.clear(); verts.clear(); tris.clear(); }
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
  geo.block = {int(b % std::size_t(nb.x)), int((b / std::size_t(nb.x)) % std::size_t(nb.y)),
               int(b / (std::size_t(nb.x) * std::size_t(nb.y)))};
  geo.c0 = r.lo - glm::ivec3(r.lo.x == 0, r.lo.y == 0, r.lo.z == 0);
  geo.c1 = r.hi;
  return geo;
}

struct Scratch {
  float rho[kLocal * kLocal * kLocal];
  std::uint8_t in[(kSpan + 1) * (kSpan + 1) * (kSpan + 1)];
  std::uint32_t slot[kSpan * kSpan * kSpan * 8];
};

// Extracts block b of state s into out.
void extract_block(const State& s, const CaseTable& table, std::size_t b, BlockMesh& out) {
  out.clear();
  const GridSpec& g = s.grid;
  const BlockGeometry geo = block_geometry(g, b);
  const glm::ivec3 nb = g.blocks();
  // no clay in the blocks the cubes' corners reach: nothing to do
  bool any = false;
  for (int dz = 0; dz < 2 && !any; ++dz)
    for (int dy = 0; dy < 2 && !any; ++dy)
      for (int dx = 0; dx < 2 && !any; ++dx) {
        glm::ivec3 q = geo.block + glm::ivec3(dx, dy, dz);
        if (q.x < nb.x && q.y < nb.y && q.z < nb.z) any = s.occupied.flag[std::size_t(q.x + nb.x * (q.y + nb.y * q.z))];
      }
  if (!any) return;

  thread_local Scratch sc;
  // (1) ρ over corners o … c1 + 1, zero outside the grid
  const glm::ivec3 o = geo.c0 - 1;
  const glm::ivec3 n = geo.c1 - geo.c0 + 3;  // local extent per axis (≤ kLocal)
  auto L = [&](int x, int y, int z) { return (z * kLocal + y) * kLocal + x; };  // local index of corner o + (x,y,z)
  for (int z = 0; z < n.z; ++z)
    for (int y = 0; y < n.y; ++y)
      for (int x = 0; x < n.x; ++x) {
        int i = o.x + x, j = o.y + y, k = o.z + z;
        sc.rho[L(x, y, z)] = g.inside(i, j, k) ? s.density[g.index(i, j, k)] : 0.0f;
      }
  // inside flags over the cubes' corners c0 … c1
  const glm::ivec3 m = n - 2;  // corners per axis
  constexpr int kIn = kSpan + 1;
  auto I = [&](int x, int y, int z) { return (z * kIn + y) * kIn + x; };  // corner c0 + (x,y,z)
  int inside = 0;
  for (int z = 0; z < m.z; ++z)
    for (int y = 0; y < m.y; ++y)
      for (int x = 0; x < m.x; ++x) {
        std::uint8_t f = sc.rho[L(x + 1, y + 1, z + 1)] >= 0.5f;
        sc.in[I(x, y, z)] = f;
        inside += f;
      }
  if (inside == 0 || inside == m.x * m.y * m.z) return;

  const double h = g.cell;
  const std::vector<float>& fl = s.props[std::size_t(kFluidity)];
  const std::vector<float>* col[3] = {&s.props[std::size_t(kColour)], &s.props[std::size_t(kColour + 1)],
                                      &s.props[std::size_t(kColour + 2)]};
  // gradient of ρ at local corner q by central differences (unscaled)
  auto gradient = [&](glm::ivec3 q) {
    return glm::vec3(sc.rho[L(q.x + 1, q.y, q.z)] - sc.rho[L(q.x - 1, q.y, q.z)],
                     sc.rho[L(q.x, q.y + 1, q.z)] - sc.rho[L(q.x, q.y - 1, q.z)],
                     sc.rho[L(q.x, q.y, q.z + 1)] - sc.rho[L(q.x, q.y, q.z - 1)]);
  };

  // (2) vertices of the owned crossing edges, cube by cube in scan order
  const glm::ivec3 cubes = geo.c1 - geo.c0;
  for (int z = 0; z < cubes.z; ++z)
    for (int y = 0; y < cubes.y; ++y)
      for (int x = 0; x < cubes.x; ++x) {
        const int ia = I(x, y, z);
        for (int dir : table.dirs) {
          const glm::ivec3 d = dir_offset(dir);
          if (sc.in[ia] == sc.in[I(x + d.x, y + d.y, z + d.z)]) continue;
          const glm::ivec3 la(x + 1, y + 1, z + 1);  // local ρ coordinates of the edge's ends
          const glm::ivec3 lb = la + d;
          const float ra = sc.rho[L(la.x, la.y, la.z)], rb = sc.rho[L(lb.x, lb.y, lb.z)];
          const float ga = away_from_half(ra), gb = away_from_half(rb);
          const float t = (ga - 0.5f) / (ga - gb);
          const glm::ivec3 pa = geo.c0 + glm::ivec3(x, y, z), pb = pa + d;
          Vertex v;
          const glm::dvec3 fd = glm::dvec3(d) * double(t);
          v.pos = glm::vec3(h * (glm::dvec3(pa) + 0.5 + fd));
          // trilinear interpolation of the corner gradients over cube pa (only corners of
          // non-zero weight: the edge's two ends for a cube edge)
          glm::vec3 grad(0.0f);
          for (int c = 0; c < 8; ++c) {
            float w = 1.0f;
            for (int ax = 0; ax < 3; ++ax) {
              float f = d[ax] ? t : 0.0f;
              w *= ((c >> ax) & 1) ? f : 1.0f - f;
            }
            if (w == 0.0f) continue;
            grad += w * gradient(la + dir_offset(c));
          }
          const float len = std::sqrt(grad.x * grad.x + grad.y * grad.y + grad.z * grad.z);
          if (len > 1e-12f) v.normal = -grad / len;
          else v.normal = glm::vec3(d) * (sc.in[ia] ? 1.0f : -1.0f) / std::sqrt(float(d.x + d.y + d.z));
          // properties, ρ-weighted along the edge (an end outside the grid has ρ = 0)
          const float wa = (1.0f - t) * ra, wb = t * rb, wsum = wa + wb;
          const std::size_t ca = g.inside(pa.x, pa.y, pa.z) ? g.index(pa.x, pa.y, pa.z) : 0;
          const std::size_t cb = g.inside(pb.x, pb.y, pb.z) ? g.index(pb.x, pb.y, pb.z) : 0;
          auto mix = [&](const std::vector<float>& p) {
            float a = wa > 0.0f ? wa * p[ca] : 0.0f, bb = wb > 0.0f ? wb * p[cb] : 0.0f;
            return (a + bb) / wsum;
          };
          v.colour = glm::vec3(mix(*col[0]), mix(*col[1]), mix(*col[2]));
          v.fluidity = mix(fl);
          const std::uint32_t code = edge_code({x, y, z}, dir);
          sc.slot[code] = std::uint32_t(out.verts.size());
          out.keys.push_back(code);
          out.verts.push_back(v);
        }
      }

  // (3) triangles
  for (int z = 0; z < cubes.z; ++z)
    for (int y = 0; y < cubes.y; ++y)
      for (int x = 0; x < cubes.x; ++x) {
        int c = 0;
        for (int q = 0; q < 8; ++q) c |= sc.in[I(x + (q & 1), y + ((q >> 1) & 1), z + ((q >> 2) & 1))] << q;
        if (c == 0 || c == 255) continue;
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
            out.tris.push_back(kForeign | std::uint32_t(over.x | over.y << 1 | over.z << 2) << 16 | edge_code(lp, dir));
          }
        }
      }
}

// A hash of block b's cells with ρ > 0 (their index in the block, density, fluidity, colour);
// 0 for a block without clay.
std::uint64_t block_hash(const State& s, std::size_t b) {
  const GridSpec& g = s.grid;
  BlockRange r = block_range(g, b);
  std::uint64_t hsh = 0xcbf29ce484222325ull;
  bool any = false;
  auto mix = [&](std::uint32_t w) { hsh = (hsh ^ w) * 0x100000001b3ull; };
  auto bits = [](float f) { std::uint32_t u; std::memcpy(&u, &f, 4); return u; };
  for (int k = r.lo.z; k < r.hi.z; ++k)
    for (int j = r.lo.y; j < r.hi.y; ++j)
      for (int i = r.lo.x; i < r.hi.x; ++i) {
        std::size_t c = g.index(i, j, k);
        float rho = s.density[c];
        if (!(rho > 0.0f)) continue;
        any = true;
        mix(std::uint32_t(i - r.lo.x) | std::uint32_t(j - r.lo.y) << 8 | std::uint32_t(k - r.lo.z) << 16);
        mix(bits(rho));
        mix(bits(s.props[std::size_t(kFluidity)][c]));
        for (int q = 0; q < 3; ++q) mix(bits(s.props[std::size_t(kColour + q)][c]));
      }
  if (!any) return 0;
  return hsh ? hsh : 1;
}

bool same_grid(const GridSpec& a, const GridSpec& b) { return a.size == b.size && a.cell == b.cell; }

// The per-block meshes of one grid and their assembly (Mesher's state).
struct BlockMesher {
  SurfaceOptions options;
  GridSpec grid;
  bool started = false;
  std::vector<BlockMesh> blocks;
  std::vector<std::uint64_t> hashes;  // per grid block, with_hashes only
  SurfaceMesh mesh;
  std::size_t remeshed = 0;

  void start(const GridSpec& g) {
    grid = g;
    started = true;
    blocks.assign(g.block_count(), BlockMesh{});
    hashes.assign(g.block_count(), 0);
  }

  // Re-extracts the listed blocks (ascending, no repeats) and reassembles the mesh.
  void rebuild(const State& s, const std::vector<std::uint32_t>& dirty) {
    const CaseTable& table = case_table(options.method);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, dirty.size(), 1), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t q = r.begin(); q < r.end(); ++q) extract_block(s, table, dirty[q], blocks[dirty[q]]);
    });
    remeshed = dirty.size();
    assemble();
  }

  void assemble() {
    const std::size_t nb = blocks.size();
    std::vector<std::size_t> voff(nb + 1, 0), toff(nb + 1, 0);
    for (std::size_t b = 0; b < nb; ++b) {
      voff[b + 1] = voff[b] + blocks[b].verts.size();
      toff[b + 1] = toff[b] + blocks[b].tris.size();
    }
    mesh.positions.resize(voff[nb]);
    mesh.normals.resize(voff[nb]);
    mesh.colours.resize(voff[nb]);
    mesh.fluidity.resize(voff[nb]);
    mesh.indices.resize(toff[nb]);
    const glm::ivec3 bc = grid.blocks();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nb, 16), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t b = r.begin(); b < r.end(); ++b) {
        const BlockMesh& bm = blocks[b];
        for (std::size_t v = 0; v < bm.verts.size(); ++v) {
          const Vertex& x = bm.verts[v];
          mesh.positions[voff[b] + v] = x.pos;
          mesh.normals[voff[b] + v] = x.normal;
          mesh.colours[voff[b] + v] = x.colour;
          mesh.fluidity[voff[b] + v] = x.fluidity;
        }
        for (std::size_t q = 0; q < bm.tris.size(); ++q) {
          const std::uint32_t t = bm.tris[q];
          std::size_t index;
          if (!(t & kForeign)) {
            index = voff[b] + t;
          } else {
            const int over = int(t >> 16) & 7;
            const std::size_t owner = b + std::size_t(over & 1) + std::size_t(bc.x) * (std::size_t((over >> 1) & 1) +
                                                                                   std::size_t(bc.y) * std::size_t(over >> 2));
            const std::vector<std::uint32_t>& keys = blocks[owner].keys;
            auto it = std::lower_bound(keys.begin(), keys.end(), t & 0xffffu);
            assert(it != keys.end() && *it == (t & 0xffffu));
            index = voff[owner] + std::size_t(it - keys.begin());
          }
          mesh.indices[toff[b] + q] = std::uint32_t(index);
        }
      }
    });
  }

  std::vector<std::uint32_t> all_blocks() const {
    std::vector<std::uint32_t> all(blocks.size());
    for (std::size_t b = 0; b < all.size(); ++b) all[b] = std::uint32_t(b);
    return all;
  }

  // The blocks whose cubes read a cell of a changed block: its 27 neighbours (ascending).
  std::vector<std::uint32_t> readers_of(const std::vector<std::uint8_t>& changed) const {
    const glm::ivec3 bc = grid.blocks();
    std::vector<std::uint8_t> flag(blocks.size(), 0);
    for (int k = 0; k < bc.z; ++k)
      for (int j = 0; j < bc.y; ++j)
        for (int i = 0; i < bc.x; ++i) {
          if (!changed[std::size_t(i + bc.x * (j + bc.y * k))]) continue;
          for (int c = std::max(k - 1, 0); c <= std::min(k + 1, bc.z - 1); ++c)
            for (int b = std::max(j - 1, 0); b <= std::min(j + 1, bc.y - 1); ++b)
              for (int a = std::max(i - 1, 0); a <= std::min(i + 1, bc.x - 1); ++a) flag[std::size_t(a + bc.x * (b + bc.y * c))] = 1;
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
  std::vector<std::uint8_t> changed(m.blocks.size(), 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, m.blocks.size(), 8), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t b = r.begin(); b < r.end(); ++b) {
      if (!s.occupied.flag[b] && m.hashes[b] == 0) continue;
      std::uint64_t hsh = block_hash(s, b);
      changed[b] = hsh != m.hashes[b];
      m.hashes[b] = hsh;
    }
  });
  m.rebuild(s, fresh ? m.all_blocks() : m.readers_of(changed));
  return m.mesh;
}

const SurfaceMesh& Mesher::update(const State& s, const std::vector<std::uint32_t>& changed_blocks) {
  Impl& m = *impl_;
  const bool fresh = !m.started || !same_grid(m.grid, s.grid);
  if (fresh) m.start(s.grid);
  std::vector<std::uint8_t> changed(m.blocks.size(), 0);
  for (std::uint32_t b : changed_blocks)
    if (b < changed.size()) changed[b] = 1;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, m.blocks.size(), 8), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t b = r.begin(); b < r.end(); ++b)
      if (fresh || changed[b]) m.hashes[b] = block_hash(s, b);
  });
  m.rebuild(s, fresh ? m.all_blocks() : m.readers_of(changed));
  return m.mesh;
}

SurfaceMesh extract_surface(const State& s, const SurfaceOptions& options) {
  BlockMesher m;
  m.options = options;
  m.start(s.grid);
  m.rebuild(s, m.all_blocks());
  return std::move(m.mesh);
}

}  // namespace vclay
