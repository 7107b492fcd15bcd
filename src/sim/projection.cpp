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
// Reads: ρ, ν, fields.phi (cover, Φ), room.dist. Writes: ρ, ν, projection, blocks.wake.
#include <algorithm>
#include <cmath>
#include <tbb/parallel_for.h>

#include "core/grow.h"

#include "sim/layer2.h"

namespace vclay {

namespace {

// The cells with excess above `tol` in the active blocks: their box, the largest excess.
struct Sources {
  CellBox box{glm::ivec3(std::numeric_limits<int>::max()), glm::ivec3(std::numeric_limits<int>::min())};
  double max_e = 0.0, total = 0.0;
  float depth = 0.0f;  // the largest distance from a source to the nearest room (room.dist)
};

Sources find_sources(const State& s, const Workspace& w, double tol) {
  const GridSpec& g = s.grid;
  Sources out;
  for (std::uint32_t b : w.blocks.active.list) {  // block order: deterministic sums
    const BlockRange r = block_range(g, b);
    for (int k = r.lo.z; k < r.hi.z; ++k)
      for (int j = r.lo.y; j < r.hi.y; ++j)
        for (int i = r.lo.x; i < r.hi.x; ++i) {
          const std::size_t c = g.index(i, j, k);
          const double e = double(s.density[c]) - (1.0 - double(cover_of(w, c)));
          if (e <= 0.0) continue;
          out.total += e;
          out.max_e = std::max(out.max_e, e);
          if (e <= tol) continue;
          if (w.room.dist[c] != kInf) out.depth = std::max(out.depth, w.room.dist[c]);
          out.box.lo = glm::min(out.box.lo, glm::ivec3(i, j, k));
          out.box.hi = glm::max(out.box.hi, glm::ivec3(i + 1, j + 1, k + 1));
        }
  }
  return out;
}

}  // namespace

ProjectionResult project_excess(const Params& p, State& s, Workspace& w) {
  ProjectionResult res;
  const GridSpec& g = s.grid;
  const double mass = s.initial_mass + s.added - s.removed;
  const Sources src = find_sources(s, w, std::max(p.excess_tolerance, kProjectionSource));
  if (src.max_e <= p.excess_tolerance && src.total <= p.volume_tolerance * std::max(mass, 1.0)) return res;
  if (src.box.empty()) return res;  // no concentrated excess: the pour's
  // the box reaches the room nearest to the deepest source, and projection_margin beyond
  const int m = int(std::ceil(double(src.depth) + p.projection_margin));
  CellBox box{glm::max(src.box.lo - m, glm::ivec3(0)), glm::min(src.box.hi + m, g.size)};

  // the problem
  ProjectionScratch& ps = w.projection;
  const glm::ivec3 n = box.hi - box.lo;
  PoissonProblem& pb = ps.problem;
  pb.size = n;
  const std::size_t N = std::size_t(n.x) * std::size_t(n.y) * std::size_t(n.z);
  fit(pb.kind, N, std::uint8_t(kPoissonWall));
  fit(pb.rhs, N, 0.0f);
  auto local = [&](int i, int j, int k) {
    return std::size_t(i - box.lo.x) + std::size_t(n.x) * (std::size_t(j - box.lo.y) + std::size_t(n.y) * std::size_t(k - box.lo.z));
  };
  tbb::parallel_for(box.lo.z, box.hi.z, [&](int k) {
    for (int j = box.lo.y; j < box.hi.y; ++j)
      for (int i = box.lo.x; i < box.hi.x; ++i) {
        const std::size_t c = g.index(i, j, k), u = local(i, j, k);
        const double rho = s.density[c], cover = cover_of(w, c);
        const double e = rho - (1.0 - cover);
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
  // clay that no path through the clay joins to the air holds its excess (the pour's)
  std::vector<std::uint32_t>& queue = ps.queue;
  std::vector<std::uint8_t>& joined = ps.joined;
  fit(joined, N, std::uint8_t(0));
  queue.clear();
  if (queue.capacity() < N) queue.reserve(N + N / 2);  // a cell enters at most once
  const long sy = n.x, sz = long(n.x) * n.y;
  for (std::size_t u = 0; u < N; ++u)
    if (pb.kind[u] == kPoissonFixed) queue.push_back(std::uint32_t(u));
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const std::size_t u = queue[head];
    const int i = int(u % std::size_t(n.x)), j = int(u / std::size_t(n.x) % std::size_t(n.y)), k = int(u / std::size_t(sz));
    auto visit = [&](bool inside, long o) {
      if (!inside) return;
      const std::size_t v = std::size_t(long(u) + o);
      if (pb.kind[v] != kPoissonUnknown || joined[v]) return;
      joined[v] = 1;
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
  tbb::parallel_for(box.lo.z, box.hi.z, [&](int k) {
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
  tbb::parallel_for(box.lo.z, box.hi.z, [&](int k) {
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

  const double tol = kGiveFloor;
  const PoissonStats st = ps.solver.solve(pb, ps.phi, tol, 64);
  res.iterations = st.iterations;
  res.cells = std::int64_t(N);
  for (float& v : ps.phi) v = std::max(v, 0.0f);  // φ ≥ 0: no air cell gives

  // the flows φ_c − φ_n across the faces between cells that are not walls
  const std::vector<float>& phi = ps.phi;
  auto open_face = [&](int i, int j, int k, int q, std::size_t& nb, std::size_t& un) {
    return face_cell(i, j, k, q, nb, un) && pb.kind[un] != kPoissonWall;
  };
  // how many equal parts: no clay cell gives more than it holds in one (the thin cells give
  // all in the first, with the weights they were planned with)
  std::vector<double>& slice = ps.slice;
  fit(slice, std::size_t(n.z), 0.0);
  tbb::parallel_for(box.lo.z, box.hi.z, [&](int k) {
    double worst = 0.0;
    for (int j = box.lo.y; j < box.hi.y; ++j)
      for (int i = box.lo.x; i < box.hi.x; ++i) {
        const std::size_t u = local(i, j, k);
        if (pb.kind[u] != kPoissonUnknown) continue;
        double out = 0.0;
        for (int q = 0; q < 6; ++q) {
          std::size_t nb, un;
          if (open_face(i, j, k, q, nb, un)) out += std::max(0.0, double(phi[u]) - double(phi[un]));
        }
        worst = std::max(worst, out / double(s.density[g.index(i, j, k)]));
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

}  // namespace vclay
