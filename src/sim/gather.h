// Internal: the gather skeleton every clay-moving pass shares (transport, tension, the pour,
// the dilation). A pass plans (what each cell gives, in GatherPlan), then gathers: each cell
// of an active block computes what it gives and sums what its neighbours give it, with their
// properties (eq. 4: property mass ρν travels with its clay), and its next state is written
// block by block (gather_commit). Each cell writes only itself, so the result does not depend
// on the thread count.
#pragma once
#include <algorithm>
#include <vector>

#include "sim/workspace.h"

namespace vclay {

// What flows into one cell during a gather: Σf and Σf·ν_n over the neighbours n that give it f.
class Inflow {
 public:
  Inflow(const State& s, std::vector<double>& nu) : s_(s), nu_(nu) { std::fill(nu_.begin(), nu_.end(), 0.0); }
  void add(double f, std::size_t n) {
    in_ += f;
    for (std::size_t v = 0; v < nu_.size(); ++v) nu_[v] += f * s_.props[v][n];
  }
  double total() const { return in_; }
  const std::vector<double>& property_mass() const { return nu_; }

 private:
  const State& s_;
  std::vector<double>& nu_;
  double in_ = 0.0;
};

// The gather of block b (range r): for each cell c = (i,j,k) where near(i, j, k) holds,
// out = cell(i, j, k, c, inflow) adds what flows in and returns what the cell gives; its next
// state is then kept − out + inflow (write_cell). A cell where near is false has no flow in or
// out and keeps its content. Returns true (a gather_commit block function's "written").
template <class Near, class Cell>
[[gnu::always_inline]] inline bool gather_block(State& s, Workspace& w, std::size_t b, const BlockRange& r, Near&& near, Cell&& cell) {
  const GridSpec& g = s.grid;
  std::vector<double>& nu = thread_scratch(std::size_t(s.components()));
  for (int k = r.lo.z; k < r.hi.z; ++k)
    for (int j = r.lo.y; j < r.hi.y; ++j)
      for (int i = r.lo.x; i < r.hi.x; ++i) {
        const std::size_t c = g.index(i, j, k), x = w.next.index(b, i, j, k);
        if (!near(i, j, k)) {  // nothing gives here, this cell gives nothing: the commit leaves it
          w.next.kept[x] = 1;
          continue;
        }
        Inflow in(s, nu);
        const double out = cell(i, j, k, c, in);
        write_cell(s, w, c, x, out, in.total(), nu);
      }
  return true;
}

}  // namespace vclay
