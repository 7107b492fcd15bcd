// Layer 2's projection (docs/model.md, "Layer 2's projection"): the excess the pour's first
// iterations left, carried to the free surface by one Poisson solve whatever the depth of clay
// it has to cross; the pour and the dilation then settle what is left near the surface.
//
// Over a box (the cells with more excess than kProjectionSource, grown by the room distance of
// the deepest of them and by projection_margin):
//   - unknowns: the clay (ρ ≥ ½) but the band's under-full cells;
//   - fixed at 0: the air no tool covers (ρ < ½) and the band's under-full clay (room left, a
//     face neighbour in that air): the surface fills from inside before clay goes out;
//   - walls: the rest (the tools' inside), the box's outside, and the clay no path through
//     the clay joins to a fixed cell (its excess waits for the pour);
//   - thin tool cells (ρ < ½ over capacity, walls) give their excess through their faces to
//     the cells next to them that are not walls, with the pour's weights away from the tools,
//     and what they give joins the receivers' excess in the solve.
// φ solves (Aφ)_c = max(0, e_c) (vclay/poisson.h) to a residual of kGiveFloor: the flow through
// each face is the drop of φ across it, so each cell's net outflow is its excess and what
// leaves the clay enters the fixed cells. The flows, antisymmetric by face, move the clay and
// its properties (eq. 4: ρν travels with the clay) in one gather, or in several equal parts
// where a cell would give more than it holds in one: mass is exact whatever the residual.
// The box's blocks where clay can flow wake first (unknowns, givers, fixed cells next to them).
//
// The void (project_void, docs/model.md "The void's projection") goes the other way, by the
// same problem and flows: the sources are the deep deficits (draws_void), (Aφ)_c = −deficit_c
// there, the kept band (kept_band) is fixed at 0 and gives the clay, the air is a wall; a band
// cell asked for more than it holds gives all it holds and the solve is taken again
// (kVoidSolves), then every flow is scaled so that none overdraws; the box grows until it
// reaches kVoidBoxDepths times the deepest source's depth (kVoidMaxCells at most).
//
// Reads: ρ, ν, fields.phi (cover, Φ), room.dist. Writes: ρ, ν, projection, blocks.wake.
#include <algorithm>
#include <cmath>
#include <tbb/parallel_for.h>

#include "core/grow.h"

#include "sim/layer2.h"

namespace vclay {

namespace {

// The cells with excess above `tol` (or, for the void, deficit above it) in the active blocks:
// their box, the largest amount.
struct Sources {
  CellBox box{glm::ivec3(std::numeric_limits<int>::max()), glm::ivec3(std::numeric_limits<int>::min())};
  double max_e = 0.0, total = 0.0;
  float depth = 0.0f;  // the excess: the largest distance from a source to the nearest room (room.dist)
};

// A void source: a cell the dilation fills (void_source) with a deficit above kVoidSource
// that lies deep: the kVoidDepth cells along each axis on either side hold
// clay (ρ ≥ ½; the grid's outside does not). The void in the band, next to a tool where the clay
// meets it, or in a piece thinner than 2 kVoidDepth + 1 (an arm a tool draws, which would give
// its sides to its core and neck) is the dilation's.
bool draws_void(const Params& p, const State& s, const Workspace& w, int i, int j, int k) {
  const GridSpec& g = s.grid;
  if (!void_source(p, s, w, i, j, k) || 1.0 - double(s.density[g.index(i, j, k)]) <= kVoidSource) return false;
  for (int q = 0; q < 6; ++q)
    for (int d = 1; d <= kVoidDepth; ++d) {
      const int x = i + d * kFace[q][0], y = j + d * kFace[q][1], z = k + d * kFace[q][2];
      if (x < 0 || y < 0 || z < 0 || x >= g.size.x || y >= g.size.y || z >= g.size.z || s.density[g.index(x, y, z)] < 0.5f) return false;
    }
  return true;
}

Sources find_sources(const State& s, const Workspace& w, double tol, bool void_mode, const Params& p) {
  const GridSpec& g = s.grid;
  Sources out;
  for (std::uint32_t b : w.blocks.active.list) {  // block order: deterministic sums
    const BlockRange r = block_range(g, b);
    for (int k = r.lo.z; k < r.hi.z; ++k)
      for (int j = r.lo.y; j < r.hi.y; ++j)
        for (int i = r.lo.x; i < r.hi.x; ++i) {
          const std::size_t c = g.index(i, j, k);
          double e = double(s.density[c]) - (1.0 - double(cover_of(w, c)));
          if (void_mode) {
            if (!draws_void(p, s, w, i, j, k)) continue;
            e = -e;
          }
          if (e <= 0.0) continue;
          out.total += e;
          out.max_e = std::max(out.max_e, e);
          if (e <= tol) continue;
          if (!void_mode && w.room.dist[c] != kInf) out.depth = std::max(out.depth, w.room.dist[c]);
          out.box.lo = glm::min(out.box.lo, glm::ivec3(i, j, k));
          out.box.hi = glm::max(out.box.hi, glm::ivec3(i + 1, j + 1, k + 1));
        }
  }
  return out;
}

}  // namespace

namespace {

ProjectionResult project(const Params& p, State& s, Workspace& w, bool void_mode) {
  ProjectionResult res;
  const GridSpec& g = s.grid;
  const double mass = s.initial_mass + s.added - s.removed;
  const Sources src = find_sources(s, w, std::max(p.excess_tolerance, kProjectionSource), void_mode, p);
  if (!void_mode && src.max_e <= p.excess_tolerance && src.total <= p.volume_tolerance * std::max(mass, 1.0)) return res;
  if (src.box.empty()) return res;  // no concentrated excess (void): the pour's (the dilation's)
  if (void_mode && src.max_e <= kVoidTrigger) return res;  // the void is left to build up to kVoidTrigger
  // the excess: the box reaches the room nearest to the deepest source, and projection_margin
  // beyond; the void: kVoidReach and projection_margin at first (it grows below)
  double reach = void_mode ? double(kVoidReach) : double(src.depth);
  CellBox box;
  glm::ivec3 n(0);
  std::size_t N = 0;
  long sy = 0, sz = 0;
  ProjectionScratch& ps = w.projection;
  PoissonProblem& pb = ps.problem;
  auto local = [&](int i, int j, int k) {
    return std::size_t(i - box.lo.x) + std::size_t(n.x) * (std::size_t(j - box.lo.y) + std::size_t(n.y) * std::size_t(k - box.lo.z));
  };
  auto build = [&] {
    const int m = int(std::ceil(reach + p.projection_margin));
    box = CellBox{glm::max(src.box.lo - m, glm::ivec3(0)), glm::min(src.box.hi + m, g.size)};
    n = box.hi - box.lo;
    pb.size = n;
    N = std::size_t(n.x) * std::size_t(n.y) * std::size_t(n.z);
    sy = n.x;
    sz = long(n.x) * n.y;
    fit(pb.kind, N, std::uint8_t(kPoissonWall));
    fit(pb.rhs, N, 0.0f);
    tbb::parallel_for(box.lo.z, box.hi.z, [&](int k) {
      for (int j = box.lo.y; j < box.hi.y; ++j)
        for (int i = box.lo.x; i < box.hi.x; ++i) {
          const std::size_t c = g.index(i, j, k), u = local(i, j, k);
          const double rho = s.density[c], cover = cover_of(w, c);
          const double e = rho - (1.0 - cover);
          if (void_mode) {  // the clay no tool covers: the kept band gives, the sources take
            if (cover > 0.0 || rho < 0.5) continue;
            if (kept_band(s, w, i, j, k)) {
              pb.kind[u] = kPoissonFixed;
            } else {
              pb.kind[u] = kPoissonUnknown;
              pb.rhs[u] = draws_void(p, s, w, i, j, k) ? float(e) : 0.0f;
            }
            continue;
          }
          // the band's under-full clay (a face neighbour in the air) takes the excess as the
          // air does: the surface fills from inside before clay goes out into the air
          bool band = false;
          if (rho >= 0.5 && cover == 0.0 && e < -p.excess_tolerance)
            for (int q = 0; q < 6 && !band; ++q) {
              const int x = i + kFace[q][0], y = j + kFace[q][1], z = k + kFace[q][2];
              if (x < 0 || y < 0 || z < 0 || x >= g.size.x || y >= g.size.y || z >= g.size.z) continue;
              const std::size_t nc = g.index(x, y, z);
              band = s.density[nc] < 0.5f && cover_of(w, nc) == 0.0f;
            }
          if (rho >= 0.5 && !band) {
            pb.kind[u] = kPoissonUnknown;
            pb.rhs[u] = float(std::max(e, 0.0));
          } else if (cover == 0.0) {
            pb.kind[u] = kPoissonFixed;
          }
        }
    });
  };
  // clay that no path through the clay joins to the air (the band) holds its excess (void):
  // the pour's (the dilation's)
  std::vector<std::uint32_t>& queue = ps.queue;
  std::vector<std::uint8_t>& joined = ps.joined;
  auto wall_unjoined = [&] {
    fit(joined, N, std::uint8_t(0));
    queue.clear();
    if (queue.capacity() < N) queue.reserve(N + N / 2);  // a cell enters at most once
    for (std::size_t u = 0; u < N; ++u)
      if (pb.kind[u] == kPoissonFixed) {
        joined[u] = 1;  // and each unknown one more than the cell it was reached from: its depth
        queue.push_back(std::uint32_t(u));
      }
    for (std::size_t head = 0; head < queue.size(); ++head) {
      const std::size_t u = queue[head];
      const int i = int(u % std::size_t(n.x)), j = int(u / std::size_t(n.x) % std::size_t(n.y)), k = int(u / std::size_t(sz));
      auto visit = [&](bool inside, long o) {
        if (!inside) return;
        const std::size_t v = std::size_t(long(u) + o);
        if (pb.kind[v] != kPoissonUnknown || joined[v]) return;
        joined[v] = std::uint8_t(std::min(int(joined[u]), 254) + 1);
        queue.push_back(std::uint32_t(v));
      };
      visit(i + 1 < n.x, 1);
      visit(i > 0, -1);
      visit(j + 1 < n.y, sy);
      visit(j > 0, -sy);
      visit(k + 1 < n.z, sz);
      visit(k > 0, -sz);
    }
    for (std::size_t u = 0; u < N; ++u)
      if (pb.kind[u] == kPoissonUnknown && !joined[u]) pb.kind[u] = kPoissonWall;
  };
  // how many void sources are joined to the band, and the deepest's depth (faces; 255 and more
  // read 254, an unjoined one counts as deeper)
  auto joined_sources = [&](int& deepest) {
    std::int64_t count = 0;
    deepest = 0;
    for (std::size_t u = 0; u < N; ++u) {
      if (pb.rhs[u] >= 0.0f) continue;
      if (pb.kind[u] != kPoissonUnknown) { deepest = 255; continue; }
      ++count;
      deepest = std::max(deepest, int(joined[u]) - 1);
    }
    return count;
  };
  for (;;) {
    build();
    wall_unjoined();
    if (!void_mode || (box.lo == glm::ivec3(0) && box.hi == g.size)) break;
    // the void's box reaches kVoidBoxDepths times as far as the deepest source lies under the
    // band: the band on every side of it gives, not only the part the box would cut out
    // (but no further than kVoidMaxCells: what lies deeper is the dilation's)
    int deepest = 0;
    joined_sources(deepest);
    if (reach >= kVoidBoxDepths * double(deepest)) break;
    const double next = std::max(2.0 * reach, kVoidBoxDepths * double(std::min(deepest, 128)));
    const int m = int(std::ceil(next + p.projection_margin));
    const glm::ivec3 size = glm::min(src.box.hi + m, g.size) - glm::max(src.box.lo - m, glm::ivec3(0));
    if (double(size.x) * double(size.y) * double(size.z) > double(kVoidMaxCells)) break;
    reach = next;
  }
  // the thin clay in a tool's cells (ρ < ½ above its capacity) is no path for the flow: it
  // gives its excess through its faces to the clay and air next to it, away from the tools
  // and into clay before air (the pour's weights, docs/model.md "Layer 2"), and what it gives
  // joins their excess in the solve
  auto face_cell = [&](int i, int j, int k, int q, std::size_t& nb, std::size_t& un) {
    const int x = i + kFace[q][0], y = j + kFace[q][1], z = k + kFace[q][2];
    if (x < box.lo.x || y < box.lo.y || z < box.lo.z || x >= box.hi.x || y >= box.hi.y || z >= box.hi.z) return false;
    un = local(x, y, z);
    nb = g.index(x, y, z);
    return true;
  };
  auto away = [&](std::size_t from, std::size_t to) {
    return std::max(0.0, double(w.fields.phi[to]) - double(w.fields.phi[from])) * std::max(double(s.density[to]), 1e-3);
  };
  std::vector<double>& give = ps.give;   // the thin cell's excess over its weights' sum
  fit(give, N, 0.0);
  if (!void_mode) tbb::parallel_for(box.lo.z, box.hi.z, [&](int k) {
    for (int j = box.lo.y; j < box.hi.y; ++j)
      for (int i = box.lo.x; i < box.hi.x; ++i) {
        const std::size_t c = g.index(i, j, k), u = local(i, j, k);
        const double rho = s.density[c], e = rho - (1.0 - double(cover_of(w, c)));
        if (pb.kind[u] != kPoissonWall || rho >= 0.5 || e <= 0.0) continue;
        double wt[6] = {};
        for (int q = 0; q < 6; ++q) {
          std::size_t nb, un;
          if (face_cell(i, j, k, q, nb, un) && pb.kind[un] != kPoissonWall) wt[q] = away(c, nb);
        }
        const double sum = mirror_sum6(wt);
        if (sum > 0.0) give[u] = e / sum;
      }
  });
  if (!void_mode) tbb::parallel_for(box.lo.z, box.hi.z, [&](int k) {
    for (int j = box.lo.y; j < box.hi.y; ++j)
      for (int i = box.lo.x; i < box.hi.x; ++i) {
        const std::size_t c = g.index(i, j, k), u = local(i, j, k);
        if (pb.kind[u] != kPoissonUnknown) continue;
        double in[6] = {};
        for (int q = 0; q < 6; ++q) {
          std::size_t nb, un;
          if (face_cell(i, j, k, q, nb, un) && give[un] > 0.0) in[q] = give[un] * away(nb, c);
        }
        pb.rhs[u] = float(double(pb.rhs[u]) + mirror_sum6(in));
      }
  });

  // wake the blocks where clay can flow: those holding an unknown or a thin cell that gives,
  // or an air cell next to one
  {
    std::vector<std::uint8_t>& f = w.blocks.scratch2;
    f.assign(g.block_count(), 0);
    flag_blocks(g, box, f);
    std::vector<std::uint32_t>& list = ps.blocks;
    list.clear();
    if (list.capacity() < f.size()) list.reserve(f.size());
    for (std::size_t b = 0; b < f.size(); ++b)
      if (f[b]) list.push_back(std::uint32_t(b));
    tbb::parallel_for(std::size_t(0), list.size(), [&](std::size_t t) {
      const std::size_t b = list[t];
      const BlockRange r = block_range(g, b);
      const glm::ivec3 lo = glm::max(r.lo, box.lo), hi = glm::min(r.hi, box.hi);
      bool flows = false;
      for (int k = lo.z; k < hi.z && !flows; ++k)
        for (int j = lo.y; j < hi.y && !flows; ++j)
          for (int i = lo.x; i < hi.x && !flows; ++i) {
            const std::size_t u = local(i, j, k);
            if (pb.kind[u] == kPoissonUnknown || give[u] > 0.0) { flows = true; break; }
            if (pb.kind[u] != kPoissonFixed) continue;
            for (int q = 0; q < 6; ++q) {
              std::size_t nb, un;
              if (face_cell(i, j, k, q, nb, un) && (pb.kind[un] == kPoissonUnknown || give[un] > 0.0)) { flows = true; break; }
            }
          }
      f[b] = flows;
    });
    ps.wake_before.resize(list.size());
    ps.changed_before.resize(list.size());
    for (std::size_t t = 0; t < list.size(); ++t) {
      const std::uint32_t b = list[t];
      ps.wake_before[t] = w.blocks.wake[b];
      ps.changed_before[t] = w.blocks.changed_now[b];
      w.blocks.change[b] = 0.0f;
      w.blocks.wake[b] |= f[b];
    }
    update_active(s, w);
  }

  const double tol = void_mode ? kVoidFloor : kGiveFloor;
  std::vector<float>& phi = ps.phi;
  auto open_face = [&](int i, int j, int k, int q, std::size_t& nb, std::size_t& un) {
    return face_cell(i, j, k, q, nb, un) && pb.kind[un] != kPoissonWall;
  };
  // what fixed cell u gives (the void's band: φ ≤ 0 around its φ = 0)
  auto given = [&](int i, int j, int k) {
    double out = 0.0;
    for (int q = 0; q < 6; ++q) {
      std::size_t nb, un;
      if (open_face(i, j, k, q, nb, un)) out += std::max(0.0, -double(phi[un]));
    }
    return out;
  };
  res.cells = std::int64_t(N);
  double scale = 1.0;  // the void: the share of the solve's flows that the band can give
  for (int solve = 0;; ++solve) {
    const PoissonStats st = ps.solver.solve(pb, phi, tol, 64);
    res.iterations += st.iterations;
    if (!void_mode) {
      for (float& v : phi) v = std::max(v, 0.0f);  // φ ≥ 0: no air cell gives
      break;
    }
    for (float& v : phi) v = std::min(v, 0.0f);  // φ ≤ 0: no source gives
    // the band cells that would give more than they hold give all they hold (an unknown whose
    // net outflow is its clay), and the band around them the rest: solve again
    const bool convert = solve + 1 < kVoidSolves;
    if (convert) ps.kind_before = pb.kind;
    bool over = false;
    double least = 1.0;
    for (int k = box.lo.z; k < box.hi.z; ++k)
      for (int j = box.lo.y; j < box.hi.y; ++j)
        for (int i = box.lo.x; i < box.hi.x; ++i) {
          const std::size_t u = local(i, j, k);
          if (pb.kind[u] != kPoissonFixed) continue;
          const double out = given(i, j, k), hold = double(s.density[g.index(i, j, k)]);
          if (out <= hold) continue;
          least = std::min(least, hold / out);
          if (convert) {
            pb.kind[u] = kPoissonUnknown;
            pb.rhs[u] = float(hold);
            over = true;
          }
        }
    if (!over) {
      scale = least;  // after the last solve: every flow scaled so that no band cell overdraws
      break;
    }
    int deepest = 0;
    const std::int64_t before = joined_sources(deepest);
    wall_unjoined();
    if (joined_sources(deepest) < before) {
      // the band left would not reach every source: keep this solve, scaled
      for (std::size_t u = 0; u < N; ++u)
        if (pb.kind[u] != ps.kind_before[u] && ps.kind_before[u] == kPoissonFixed) pb.rhs[u] = 0.0f;
      pb.kind.swap(ps.kind_before);
      scale = least;
      break;
    }
  }
  if (scale < 1.0)
    for (float& v : phi) v = float(double(v) * scale);

  // the flows φ_c − φ_n across the faces between cells that are not walls
  // how many equal parts: no clay cell gives more than it holds in one (the thin cells give
  // all in the first, with the weights they were planned with)
  std::vector<double>& slice = ps.slice;
  fit(slice, std::size_t(n.z), 0.0);
  tbb::parallel_for(box.lo.z, box.hi.z, [&](int k) {
    double worst = 0.0;
    for (int j = box.lo.y; j < box.hi.y; ++j)
      for (int i = box.lo.x; i < box.hi.x; ++i) {
        const std::size_t u = local(i, j, k);
        if (pb.kind[u] == kPoissonWall) continue;
        double out = 0.0;
        for (int q = 0; q < 6; ++q) {
          std::size_t nb, un;
          if (open_face(i, j, k, q, nb, un)) out += std::max(0.0, double(phi[u]) - double(phi[un]));
        }
        if (out > 0.0) worst = std::max(worst, out / double(s.density[g.index(i, j, k)]));
      }
    slice[std::size_t(k - box.lo.z)] = worst;
  });
  double worst = 0.0;
  for (double v : slice) worst = std::max(worst, v);
  const int parts = std::clamp(int(std::ceil(worst)), 1, 8);
  const double share = 1.0 / double(parts);
  w.blocks.measure_change = true;
  for (int part = 0; part < parts; ++part) {
    res.changed |= gather_commit(s, w, [&](std::size_t b, BlockRange r) {
      const glm::ivec3 lo = glm::max(r.lo, box.lo), hi = glm::min(r.hi, box.hi);
      if (lo.x >= hi.x || lo.y >= hi.y || lo.z >= hi.z) return false;
      return gather_block<6>(
          s, w, b, r,
          [&](int i, int j, int k) {
            if (i < box.lo.x || j < box.lo.y || k < box.lo.z || i >= box.hi.x || j >= box.hi.y || k >= box.hi.z) return false;
            const std::size_t u = local(i, j, k);
            return pb.kind[u] != kPoissonWall || (part == 0 && give[u] > 0.0);
          },
          [&](int i, int j, int k, std::size_t c, InflowOf<6>& in) {
            const std::size_t u = local(i, j, k);
            if (pb.kind[u] == kPoissonWall)  // a thin cell giving its excess, all in the first part
              return double(s.density[c]) - (1.0 - double(cover_of(w, c)));
            double out[6] = {};
            for (int q = 0; q < 6; ++q) {
              std::size_t nb, un;
              if (!face_cell(i, j, k, q, nb, un)) continue;
              if (pb.kind[un] == kPoissonWall) {
                if (part == 0 && give[un] > 0.0) in.add(q, give[un] * away(nb, c), nb);
                continue;
              }
              const double d = (double(phi[un]) - double(phi[u])) * share;
              if (d > 0.0) in.add(q, d, nb);
              else out[q] = -d;
            }
            return mirror_sum6(out);
          });
    });
  }
  w.blocks.measure_change = false;
  // The blocks the flows only crossed (each cell's in and out the same, to the solve's floor:
  // the clay between the excess and the surface) go back to sleep for the rest of the step if
  // nothing else woke or changed them: what changed there is below the pour's floor
  // (kGiveFloor), which no later pass would move. They count as changed all the same
  // (blocks.quiet: Engine::changed lists them), but do not keep themselves awake.
  bool slept = false;
  for (std::size_t t = 0; t < ps.blocks.size(); ++t) {
    const std::uint32_t b = ps.blocks[t];
    if (!w.blocks.wake[b] || ps.wake_before[t] || ps.changed_before[t] || double(w.blocks.change[b]) > kGiveFloor) continue;
    w.blocks.wake[b] = 0;
    if (w.blocks.changed_now[b]) w.blocks.quiet[b] = 1;
    w.blocks.changed_now[b] = 0;
    slept = true;
  }
  if (slept) update_active(s, w);
  return res;
}

}  // namespace

ProjectionResult project_excess(const Params& p, State& s, Workspace& w) { return project(p, s, w, false); }
ProjectionResult project_void(const Params& p, State& s, Workspace& w) { return project(p, s, w, true); }

}  // namespace vclay
