// Internal: the gather skeleton every clay-moving pass shares (transport, tension, the pour,
// the dilation). A pass plans (what each cell gives, in GatherPlan), then gathers: each cell
// of an active block computes what it gives and sums what its neighbours give it, with their
// properties (eq. 4: property mass ρν travels with its clay), and its next state is written
// block by block (gather_commit). Each cell writes only itself, so the result does not depend
// on the thread count.
#pragma once
#include <algorithm>
#include <bit>
#include <vector>

#include "sim/workspace.h"

namespace vclay {

// The six face offsets in the gathers' face order (+x, −x, +y, −y, +z, −z): face q lies along
// axis q / 2, kFace[q][q / 2] = ±1 (transport, the smoothing).
inline constexpr int kFace[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};

// The sum of one term per face in transport's order (+x, −x, +y, −y, +z, −z), paired as
// mirror_sum26 pairs them (the same value as mirror_sum26 with the faces in their slots):
// mirrored fields give it bit for bit mirrored.
inline double mirror_sum6(const double* t) { return ((t[0] + t[1]) + (t[2] + t[3])) + (t[4] + t[5]); }

// What flows into one cell during a gather: Σf and Σf·ν_n over the neighbours n that give it f,
// one term per neighbour slot (N = 26: neighbours26(); N = 6: transport's faces), summed so
// that a mirrored field gives bit for bit the mirrored result (mirror_sum26, mirror_sum6).
template <int N>
class InflowOf {
 public:
  InflowOf(const State& s, std::vector<double>& nu) : s_(s), nu_(nu) {}
  // what neighbour n, in slot q, gives this cell: once per slot
  void add(int q, double f, std::size_t n) {
    f_[q] = f;
    n_[q] = n;
    set_ |= std::uint32_t(1) << q;
  }
  double total() const { return sum(f_); }
  // Σf·ν_n for each property (into the scratch given at construction)
  const std::vector<double>& property_mass() const {
    for (std::size_t v = 0; v < nu_.size(); ++v) {
      if (set_ == 0) { nu_[v] = 0.0; continue; }
      double t[N] = {};
      const float* prop = s_.props[v].data();
      for (std::uint32_t bits = set_; bits; bits &= bits - 1) {
        const int q = std::countr_zero(bits);
        t[q] = f_[q] * double(prop[n_[q]]);
      }
      nu_[v] = sum(t);
    }
    return nu_;
  }

 private:
  static double sum(const double* t) {
    if constexpr (N == 6) return mirror_sum6(t);
    else return mirror_sum26(t);
  }
  const State& s_;
  std::vector<double>& nu_;
  double f_[N] = {};
  std::size_t n_[N];  // read only where set_ has the slot's bit
  std::uint32_t set_ = 0;
};
using Inflow = InflowOf<26>;

// The gather of block b (range r): for each cell c = (i,j,k) where near(i, j, k) holds,
// out = cell(i, j, k, c, inflow) adds what flows in and returns what the cell gives; its next
// state is then kept − out + inflow (write_cell). A cell where near is false has no flow in or
// out and keeps its content. Returns true (a gather_commit block function's "written").
template <int N = 26, class Near, class Cell>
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
        InflowOf<N> in(s, nu);
        const double out = cell(i, j, k, c, in);
        write_cell(s, w, c, x, out, in.total(), in.property_mass());
      }
  return true;
}

}  // namespace vclay
