// The blurred coverage of a plane, and its inverse: what layer 3's smoothing takes for the
// profile a smooth surface has in the density grid (docs/model.md, "Layer 3 — surface smoothing").
//
// Coverage gives the cells near a plane with unit normal n the densities clamp(½ − d, 0, 1), d
// the cell centre's signed distance to the plane (cells). Blurred by the separable Gaussian the
// smoothing uses (blur.cpp: σ = dilation_sigma, taps at integer offsets k within R = ⌈2σ⌉), the
// cell holds ρ̃ = G(n, d) = Σ_k K(k) clamp(½ − d + n·k, 0, 1), a function of n and d alone, falling
// in d. So from a cell's ρ̃ and n the plane through it is known exactly, and with it the density
// coverage gives the cell, t = clamp(½ − d, 0, 1): a plane's band cells hold ρ = t at any sub-cell
// offset. (The linear estimate ½ + (ρ̃ − ½)/|∇ρ̃| is off by up to ±0.1 as the offset goes through
// a cell, which on a sphere makes rings around the grid-parallel poles.)
//
// G is symmetric in the signs and the order of n's components, so it is tabulated on the
// directions (1, u, v)/|·|, u, v ∈ [0, 1] (17 × 17 nodes) at d ∈ [−½, ½] (65 nodes), and read
// bilinearly in (u, v), linearly in d: planes at any direction and offset come back within 0.004.
#pragma once

#include <vector>

namespace vclay {

// The blur's 1-D Gaussian of σ cells, taps at −R … R with R = ⌈2σ⌉, normalised (blur.cpp's ρ̃).
void blur_kernel(double sigma, std::vector<double>& ker);

class PlaneProfile {
 public:
  static constexpr int kDirections = 17;  // nodes of u and of v
  static constexpr int kOffsets = 65;     // nodes of d over [−½, ½]

  PlaneProfile() = default;
  explicit PlaneProfile(double sigma) { build(sigma); }

  // tabulates G for the blur of this σ (cells, as Params::dilation_sigma); nothing when it has already
  void build(double sigma);
  double sigma() const { return sigma_; }

  // G(n, d) summed over the taps (what the table holds at its nodes); n need not be unit length
  static double blurred_coverage(double sigma, const double n[3], double d);

  // t = clamp(½ − d, 0, 1) for the plane whose blur gives ρ̃ = rb at the cell and whose normal
  // is along grad (the sign is irrelevant; grad = 0 reads as an axis)
  double target(double rb, const double grad[3]) const;

 private:
  double sigma_ = 0.0;
  std::vector<double> table_;  // [u][v][q]: G((1, u, v)/|·|, −½ + q/(kOffsets − 1))
};

}  // namespace vclay
