// Layer 3's surface smoothing (docs/model.md, "Layer 3 — surface smoothing"): where a sub-step
// worked the clay, the surface band relaxes toward the profile of its own smoothed surface,
// moving clay along the band from bumps to hollows, mass and properties conserved (eq. 4).
//
// ρ̃ is ρ blurred by the Gaussian of σ = dilation_sigma (blur.cpp); its ½ surface is the clay's
// surface smoothed (the blur-and-threshold of mean curvature flow). A cell's share of that
// smoothed surface, with the profile coverage gives a plane, is t: the coverage of the plane
// whose blur gives the cell its ρ̃, with its normal along ∇ρ̃ (central differences; the inverse of
// the plane's blurred coverage, tabulated: plane_profile.h). μ = ρ − t is the clay the cell holds
// above that profile: positive on a bump, negative in a hollow, 0 on a plane at any sub-cell
// offset and, up to curvature, on a sphere. Through each face between two band cells (below) at least one of
// which the sub-step worked, λ·(μ_a − μ_b) flows from a to b
// (λ = Params::smoothing), at most a sixth of what a holds and of the room b has, so no cell
// leaves [0, 1]. The flow is antisymmetric by construction, so mass is exact.
//
// Only worked cells open faces: in a step where a tool works the clay (a deform tool moves, or
// clay is added or removed), a gather of this sub-step (transport, tension, the pour, the
// dilation) changed their density by more than excess_tolerance (commit_block stamps them).
// Clay at rest, and clay whose tools have stopped, is never smoothed, so it keeps its shape
// (MODEL.md §5) and comes to rest as before: like real clay, it yields where it is worked.
//
// The grip's contact: the clay a moving grabbing tool holds is no free surface, so ρ̃ is the blur
// of the clay and those tools together — ρ plus the tool's contact cover clamp(kGripContact − Φ,
// 0, 1), at most 1. Their union's smoothed surface runs over the tool, and the clay that joins
// the tool is a neck (a hollow), not a bump: the smoothing fills it instead of drawing the clay
// off the tool (four tools' arms follow their tools; docs/model.md, "The grip's contact").
//
// Band cells: 0.01 < ρ̃ < 0.99, outside every deform tool, touching the surface (cells on both
// sides of ½ in the 3×3×3 cube around the cell), and inside the ramp of one of the two surfaces
// (0 < ρ < 1 or 0 < t < 1). The last condition keeps the band as thick as it is: a convex band's
// μ is positive (the smoothed surface lies inside it), so without it clay would flow out into
// the empty cells beyond the band (and in from the full cells behind it), thickening the band
// and leaving mass outside the ½ surface (the bend's settled volume fell 4 % short).
//
// Reads: ρ, ν, fields.phi (cover), smooth.stamp/block. Writes: ρ, ν, blur, smooth.mu/band.
#include <algorithm>
#include <cmath>

#include "sim/layer2.h"
#include "sim/stages.h"

namespace vclay {

namespace {

// The clay that flows from cell a to its face neighbour b (0 when μ_a ≤ μ_b): the same
// arithmetic wherever it is computed, so what one cell gives is exactly what the other takes.
inline double face_flow(const Params& p, const State& s, const Workspace& w, std::size_t a, std::size_t b) {
  const double d = double(w.smooth.mu[a]) - double(w.smooth.mu[b]);
  if (!(d > 0.0)) return 0.0;
  const double cap = std::min(double(s.density[a]), std::max(0.0, 1.0 - double(s.density[b]))) / 6.0;
  return std::min(p.smoothing * d, cap);
}

enum : std::uint8_t { kMixed = 0, kDeep = 1, kVoid = 2 };

// sm.kind of every block within one block of the flagged ones: kDeep when all its cells hold
// ρ > 0.995, kVoid when all hold ρ < 0.005. The blur's taps reach ⌈2σ⌉ ≤ 8 cells (σ ≤ 4), inside
// the 27 blocks around a cell's block: where those are all deep, ρ̃ > 0.99, all void, ρ̃ < 0.01,
// so no cell of the block is a band cell.
void classify_blocks(const State& s, Workspace& w, const std::vector<std::uint8_t>& flagged) {
  const GridSpec& g = s.grid;
  SmoothScratch& sm = w.smooth;
  std::vector<std::uint8_t>& near = w.blocks.scratch;
  near = flagged;
  dilate_blocks(g, near, sm.scratch);
  sm.list.clear();
  for (std::size_t b = 0; b < near.size(); ++b)
    if (near[b]) sm.list.push_back(std::uint32_t(b));
  for_blocks(g, sm.list, [&](std::size_t b, BlockRange r) {
    if (!w.blocks.occupied.flag[b]) { sm.kind[b] = kVoid; return; }
    bool deep = true, none = true;
    for (int k = r.lo.z; k < r.hi.z; ++k)
      for (int j = r.lo.y; j < r.hi.y; ++j) {
        const float* row = &s.density[g.index(r.lo.x, j, k)];
        for (int i = 0; i < r.hi.x - r.lo.x; ++i) {
          deep &= row[i] > 0.995f;
          none &= row[i] < 0.005f;
        }
      }
    sm.kind[b] = deep ? kDeep : none ? kVoid : kMixed;
  });
}
// ρ̃ of the clay with the moving grabbing tools' contact cover added (the header's "grip's
// contact"): ρ is raised in those cells for the blur and put back after it, bit for bit, and
// their blocks count as holding clay (the blur skips blocks that hold none).
void blur_with_contact(const Params& p, State& s, Workspace& w) {
  const GridSpec& g = s.grid;
  SmoothScratch& sm = w.smooth;
  sm.contact.clear();
  sm.contact_block.assign(g.block_count(), 0);
  for (const CellBox& b : w.fields.grab_boxes)
    for (int k = b.lo.z; k < b.hi.z; ++k)
      for (int j = b.lo.y; j < b.hi.y; ++j)
        for (int i = b.lo.x; i < b.hi.x; ++i) {
          const std::size_t c = g.index(i, j, k);
          if (!(w.fields.grab_phi[c] < kGripContact)) continue;
          sm.contact.emplace_back(std::uint32_t(c), s.density[c]);  // (a cell of two boxes: its own ρ twice)
          sm.contact_block[g.block_of(i, j, k)] = 1;
        }
  for (const auto& [c, rho] : sm.contact) s.density[c] = std::min(1.0f, rho + std::clamp(kGripContact - w.fields.grab_phi[c], 0.0f, 1.0f));
  blur_density(p, s, w, sm.contact.empty() ? nullptr : &sm.contact_block);
  for (auto it = sm.contact.rbegin(); it != sm.contact.rend(); ++it) s.density[it->first] = it->second;
}
}  // namespace

void begin_work_record(const Params& p, bool works, Workspace& w) {
  SmoothScratch& sm = w.smooth;
  sm.record = works && p.smoothing > 0.0;
  sm.tolerance = p.excess_tolerance;
  ++sm.epoch;
  if (sm.epoch == 0) ++sm.epoch;  // 0 means never (after 2³² sub-steps a stale stamp could match)
  std::fill(sm.block.begin(), sm.block.end(), 0);
}

bool smooth_surface(const Params& p, State& s, Workspace& w) {
  SmoothScratch& sm = w.smooth;
  sm.record = false;  // its own flow, and the fog pass after it, are not work
  if (p.smoothing <= 0.0) return false;
  const GridSpec& g = s.grid;
  // the blocks it visits: the active blocks at or next to a worked block (every open face has
  // both cells there: a worked cell's block changed, so its neighbours are active), but those
  // whose 27 blocks are all deep clay or all void: no cell of theirs can be a band cell
  std::vector<std::uint8_t>& f = w.blocks.scratch2;
  f = sm.block;
  bool any = false;
  for (std::uint8_t v : f) any |= v != 0;
  if (!any) return false;  // nothing worked (or no tool works the clay this step)
  update_active(s, w);
  dilate_blocks(g, f, w.blocks.scratch);
  for (std::size_t b = 0; b < f.size(); ++b) f[b] &= w.blocks.active.flag[b];
  classify_blocks(s, w, f);
  const glm::ivec3 nbk = g.blocks();
  sm.saved = w.blocks.active;
  for (std::size_t b = 0; b < f.size(); ++b) {
    std::uint8_t& on = w.blocks.active.flag[b];
    on = f[b];
    if (!on) continue;
    const glm::ivec3 at = g.block_coords(b);
    bool deep = true, none = true;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const glm::ivec3 x = at + glm::ivec3(dx, dy, dz);
          if (x.x < 0 || x.y < 0 || x.z < 0 || x.x >= nbk.x || x.y >= nbk.y || x.z >= nbk.z) { deep = false; continue; }  // the blur reads 0 there
          const std::uint8_t kind = sm.kind[std::size_t(x.x) + std::size_t(nbk.x) * (std::size_t(x.y) + std::size_t(nbk.y) * x.z)];
          deep &= kind == kDeep;
          none &= kind == kVoid;
        }
    if (deep || none) on = 0;
  }
  rebuild_active(g, w);
  if (w.blocks.active.list.empty()) {
    w.blocks.active = sm.saved;
    rebuild_active(g, w);
    return false;
  }

  // ρ̃ over these blocks and the blocks around them, of the clay and the grip's contact
  blur_with_contact(p, s, w);
  sm.profile.build(p.dilation_sigma);
  const long stride[3] = {1, long(g.size.x), long(g.size.x) * g.size.y};
  const std::uint32_t epoch = sm.epoch;

  // pass 1: μ and the band
  for_active_blocks(g, w, [&](std::size_t, BlockRange r) {
    for (int k = r.lo.z; k < r.hi.z; ++k)
      for (int j = r.lo.y; j < r.hi.y; ++j)
        for (int i = r.lo.x; i < r.hi.x; ++i) {
          const std::size_t c = g.index(i, j, k);
          const float rb = w.blur.density[c];
          bool band = rb > 0.01f && rb < 0.99f && cover_of(w, c) == 0.0f;
          if (band) {  // and it touches the surface: its 3×3×3 cube holds cells on both sides of ½
            bool in = s.density[c] >= 0.5f, out = !in;
            each_neighbour(g, i, j, k, [&](int, std::size_t n) { (s.density[n] >= 0.5f ? in : out) = true; });
            band = in && out;
          }
          sm.band[c] = band;
          if (!band) continue;
          // central differences; a tap outside the grid reads 0, as the blur's do
          const int ijk[3] = {i, j, k};
          double grad[3];
          for (int a = 0; a < 3; ++a) {
            const double hi = ijk[a] + 1 < g.size[a] ? double(w.blur.density[std::size_t(long(c) + stride[a])]) : 0.0;
            const double lo = ijk[a] > 0 ? double(w.blur.density[std::size_t(long(c) - stride[a])]) : 0.0;
            grad[a] = 0.5 * (hi - lo);
          }
          const double t = sm.profile.target(rb, grad);
          const double rho = s.density[c];
          if (!((rho > 0.0 && rho < 1.0) || (t > 0.0 && t < 1.0))) {  // beyond both surfaces' ramps
            sm.band[c] = 0;
            continue;
          }
          sm.mu[c] = float(rho - t);
        }
  });

  // pass 2: gather through the open faces
  // (a neighbour outside the visited blocks is no band cell: its band flag may be stale)
  auto open_face = [&](const int x[3], std::size_t c, std::size_t n) {
    return active_at(g, w, x[0], x[1], x[2]) && sm.band[n] && (sm.stamp[c] == epoch || sm.stamp[n] == epoch);
  };
  const bool changed = gather_commit(s, w, [&](std::size_t b, BlockRange r) {
    return gather_block<6>(
        s, w, b, r, [&](int i, int j, int k) { return sm.band[g.index(i, j, k)] != 0; },
        [&](int i, int j, int k, std::size_t c, InflowOf<6>& in) {
          double outs[6] = {};
          const int ijk[3] = {i, j, k};
          for (int q = 0; q < 6; ++q) {
            const int a = q / 2, d = kFace[q][a];
            const int m = ijk[a] + d;
            if (m < 0 || m >= g.size[a]) continue;
            const std::size_t n = std::size_t(long(c) + d * stride[a]);
            int x[3] = {i, j, k};
            x[a] = m;
            if (!open_face(x, c, n)) continue;
            outs[q] = face_flow(p, s, w, c, n);
            const double inflow = face_flow(p, s, w, n, c);
            if (inflow > 0.0) in.add(q, inflow, n);
          }
          return mirror_sum6(outs);
        });
  });

  w.blocks.active = sm.saved;
  rebuild_active(g, w);
  return changed;
}

}  // namespace vclay
