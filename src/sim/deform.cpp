// Layer 1, displacement (paper eq. 6 and 7, the (1 − f) factor of eq. 1; MODEL.md §3).
//
// For a clay cell reached by at least one grabbing tool, each tool i with finite d_i gets
//   m_i = min_{j≠i} d_j,  e_i = min_{j≠i} d_ij,  k_i = clamp(½·(1 − (d_i − m_i)/e_i), 0, 1)
// (k_i = ½ when e_i = ∞); a tool's own cells follow it alone. The cell then moves by
//   δ = (1 − f) · Σ k_i δ_i / Σ k_i,   δ_i(x) = ω_i × x + v_i  (eq. 7: the screw velocity of the
// tool's rigid motion M_i, whose flow over the step carries x to M_i(x); docs/model.md says why
// not the chord M_i(x) − x).
//
// Reads: layer1.dist, dist_between, owner_*, ρ, f. Writes: layer1.disp (cells), reached, nearest_other.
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
          double ksum = 0.0;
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
            for (int t = 0; t < n; ++t) {
              float d = w.layer1.dist[t][c];
              if (d == kInf) { k[t] = 0.0; continue; }
              double m = (t == i1) ? d2 : d1;
              double kt;
              if (e[t] == kInf) kt = 0.5;
              else if (m == kInf) kt = 1.0;
              else kt = std::clamp(0.5 * (1.0 - (double(d) - m) / double(e[t])), 0.0, 1.0);
              k[t] = kt;
              ksum += kt;
            }
          }
          if (ksum <= 0.0) continue;
          glm::dvec3 x = g.centre(i, j, kk);
          glm::dvec3 delta{0.0};
          for (int t = 0; t < n; ++t)
            if (k[t] > 0.0) delta += k[t] * sub.grabbers[t].motion.velocity(x);
          double dry = 1.0 - double(s.props[kFluidity][c]);
          w.layer1.disp[c] = glm::vec3(delta * (dry / (ksum * g.cell)));
          w.layer1.reached[c] = 1;
        }
  });
}

}  // namespace vclay
