// Layer 1, displacement (paper eq. 6 and 7, the (1 − f) factor of eq. 1; MODEL.md §3).
//
// For a clay cell reached by at least one grabbing tool, each tool i with finite d_i gets
//   m_i = min_{j≠i} d_j,  e_i = min_{j≠i} d_ij,  k_i = clamp(½·(1 − (d_i − m_i)/e_i), 0, 1)
// (k_i = ½ when e_i = ∞); a tool's own cells follow it alone.
//
// The body (docs/model.md, "Layer 1's body"): where three tools or more that may move (static
// regions, a base or a pin, do not count) reach a cell, a virtual tool B joins the sum. Its
// cells are the clay beyond half-way from every tool to its nearest other one (d_i ≥ h_i =
// ½ e_i for all i), so its pseudo-distance is
//   d_B = max(0, max_i (h_i − d_i)),  d_iB = h_i
// (max and min over those tools), and it moves with their mean motion δ_B = mean_i δ_i:
//   k_i = clamp(½·(1 − (d_i − min(m_i, d_B))/h_i), 0, 1),
//   k_B = clamp(½·(1 − (d_B − min_i d_i)/min_i h_i), 0, 1).
// Four tools pulling a ball apart then draw four arms from a body that stays (δ_B = 0), and
// tools moving together still carry it all (δ_B = their motion). With one or two such tools
// there is no body: eq. 6 (with two tools, eq. 2) as the paper writes it.
//
// The cell then moves by
//   δ = (1 − f) · Σ k_i δ_i / Σ k_i,   δ_i(x) = ω_i × x + v_i  (eq. 7: the screw velocity of the
// tool's rigid motion M_i, whose flow over the step carries x to M_i(x); docs/model.md says why
// not the chord M_i(x) − x).
//
// Reads: layer1.dist, dist_between, owner_*, ρ, f. Writes: layer1.disp (cells), reached, nearest_other,
// free_tool.
#include <algorithm>
#include <cmath>

#include "sim/stages.h"

namespace vclay {

void displacement_field(const Params& p, const SubStep& sub, State& s, Workspace& w) {
  const GridSpec& g = s.grid;
  const int n = int(sub.grabbers.size());
  // e_i = min_{j≠i} d_ij
  std::vector<float>& e = w.layer1.nearest_other;
  e.assign(std::size_t(n), kInf);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      if (i != j) e[i] = std::min(e[i], w.layer1.dist_between[i][j]);

  // the tools that may move (static regions, a base or a pin, are no votes for the body)
  std::vector<std::uint8_t>& free_tool = w.layer1.free_tool;
  free_tool.assign(std::size_t(n), 0);
  for (int i = 0; i < n; ++i) free_tool[std::size_t(i)] = sub.grabbers[std::size_t(i)].tool->is_fixed() ? 0 : 1;

  // whether tool t counts for the body at cell c: it may move, reaches c, and reaches another tool
  auto votes = [&](int t, std::size_t c) {
    return free_tool[std::size_t(t)] != 0 && w.layer1.dist[t][c] != kInf && e[std::size_t(t)] != kInf;
  };

  update_active(s, w);
  for_active_blocks(g, w, [&](std::size_t, BlockRange r) {
    std::vector<double>& k = thread_scratch(std::size_t(n));
    for (int kk = r.lo.z; kk < r.hi.z; ++kk)
      for (int j = r.lo.y; j < r.hi.y; ++j)
        for (int i = r.lo.x; i < r.hi.x; ++i) {
          std::size_t c = g.index(i, j, kk);
          w.layer1.reached[c] = 0;
          w.layer1.disp[c] = glm::vec3(0.0f);
          if (s.density[c] < p.rho_empty) continue;
          // weights
          double ksum = 0.0, kB = 0.0;
          bool body = false;
          int reach = 0;  // the tools that count for the body here
          if (std::int32_t slot = w.layer1.owner_slot[c]; slot != 0) {
            std::fill(k.begin(), k.end(), 0.0);
            for (int t : w.layer1.owner_list[std::size_t(slot - 1)]) k[t] = 1.0;
            ksum = double(w.layer1.owner_list[std::size_t(slot - 1)].size());
          } else {
            // the two smallest distances give m_i for every i
            float d1 = kInf, d2 = kInf;
            int i1 = -1;
            for (int t = 0; t < n; ++t) {
              float d = w.layer1.dist[t][c];
              if (d < d1) { d2 = d1; d1 = d; i1 = t; }
              else if (d < d2) d2 = d;
            }
            if (i1 < 0) continue;  // no tool reaches this cell
            // the body: with three tools or more on the clay, a virtual tool whose cells are the
            // clay beyond half-way from every tool to its nearest other one, moving with the
            // tools' mean motion (docs/model.md)
            double dB = 0.0, hB = kInf;
            for (int t = 0; t < n; ++t) {
              if (!votes(t, c)) continue;
              const float d = w.layer1.dist[t][c];
              ++reach;
              dB = std::max(dB, 0.5 * double(e[t]) - double(d));
              hB = std::min(hB, 0.5 * double(e[t]));
            }
            body = reach >= 3;
            for (int t = 0; t < n; ++t) {
              float d = w.layer1.dist[t][c];
              if (d == kInf) { k[t] = 0.0; continue; }
              double m = (t == i1) ? d2 : d1;
              double kt;
              if (e[t] == kInf) kt = 0.5;
              else if (body) kt = std::clamp(0.5 * (1.0 - (double(d) - std::min(m, dB)) / (0.5 * double(e[t]))), 0.0, 1.0);
              else if (m == kInf) kt = 1.0;
              else kt = std::clamp(0.5 * (1.0 - (double(d) - m) / double(e[t])), 0.0, 1.0);
              k[t] = kt;
              ksum += kt;
            }
            if (body) {
              kB = std::clamp(0.5 * (1.0 - (dB - double(d1)) / hB), 0.0, 1.0);
              ksum += kB;
            }
          }
          if (ksum <= 0.0) continue;
          glm::dvec3 x = g.centre(i, j, kk);
          glm::dvec3 delta{0.0}, mean{0.0};
          for (int t = 0; t < n; ++t) {
            if (k[t] > 0.0) delta += k[t] * sub.grabbers[t].motion.velocity(x);
            // the body's motion: the mean over the `reach` tools that counted for it
            if (body && votes(t, c)) mean += sub.grabbers[t].motion.velocity(x);
          }
          if (body && kB > 0.0) delta += kB * (mean / double(reach));
          double dry = 1.0 - double(s.props[kFluidity][c]);
          w.layer1.disp[c] = glm::vec3(delta * (dry / (ksum * g.cell)));
          w.layer1.reached[c] = 1;
        }
  });
}

}  // namespace vclay
