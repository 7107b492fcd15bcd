// Internal: the 26-neighbourhood stencil shared by the stages and the measures, and the sums
// over it that mirrored fields give bit for bit mirrored.
#pragma once

namespace vclay {

// The 26 neighbour offsets, with their length ℓ (1, √2, √3) and the isotropic stencil weight
// s (14, 3, 1 for face, edge and corner neighbours).
struct Neighbour { int di, dj, dk; double length; double stencil; };
const Neighbour* neighbours26();  // 26 entries, fixed order: dk, then dj, then di from −1 to 1

// The sum of one term per neighbour (t[q] for slot q of neighbours26()) that a mirror image of
// the field gives bit for bit: floating-point addition is commutative but not associative, so
// the terms are added in a tree that pairs each offset with its mirror image, along x first,
// then the rows along y, then the planes along z:
//   S = P₀ + (P₋ + P₊),  P = R₀ + (R₋ + R₊),  R = t₀ + (t₋ + t₊)
// (subscripts: the offset along that axis). A reflection x ↦ −x (or y, or z) only swaps the
// operands of some additions, so the sum does not change. Offset (di,dj,dk) is slot
// p − (p > 13) with p = 9(dk+1) + 3(dj+1) + (di+1); the middle (p = 13) counts as 0.
inline double mirror_sum26(const double* t) {
  auto at = [t](int p) { return p == 13 ? 0.0 : t[p - (p > 13)]; };
  auto row = [&](int p) { return at(p + 1) + (at(p) + at(p + 2)); };
  auto plane = [&](int p) { return row(p + 3) + (row(p) + row(p + 6)); };
  return plane(9) + (plane(0) + plane(18));
}

// An accumulator of one term per neighbour slot, summed by mirror_sum26.
class MirrorSum {
 public:
  void add(int q, double v) { t_[q] += v; }
  double value() const { return mirror_sum26(t_); }

 private:
  double t_[26] = {};
};

}  // namespace vclay
