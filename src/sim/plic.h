// Layer 1's transport, geometric face values (docs/model.md, "Transport by the surface's plane").
//
// A cell of the surface band holds its clay as the part of the cell behind a plane (PLIC,
// Youngs 1982): the plane's normal from the neighbourhood's gradient, its offset such that the
// part behind it is the cell's density. What crosses a face in a sub-step is then the clay in
// the slab of the donor next to that face, as thick as the face's displacement: a plane that
// slides along itself keeps every cell's density, and a plane that moves along its normal
// moves by exactly the displacement (along an axis; to second order in the displacement
// otherwise). The engine's transport (transport.cpp) and the reference engine
// (tests/reference) both call these functions; they are pure, so both sides of a face, and any
// thread, compute the same value bit for bit.
#pragma once

#include <algorithm>
#include <cmath>

namespace vclay {

// The unit cube's cut by a plane, normalised: the coefficients m ≥ 0, each floored at 10⁻⁴ of
// their sum (a plane within 10⁻⁴ rad of an axis: the volume below divides by their product),
// scaled to sum 1, with the offset scaled alike.
struct CubeCut {
  double m0, m1, m2, scale;  // scale: the floored sum the offset is divided by
  CubeCut(double a0, double a1, double a2) {
    const double sum = a0 + a1 + a2, floor = 1e-4 * sum;
    m0 = std::max(a0, floor);
    m1 = std::max(a1, floor);
    m2 = std::max(a2, floor);
    scale = m0 + m1 + m2;
    m0 /= scale;
    m1 /= scale;
    m2 /= scale;
  }
  // The volume of {y ∈ [0, 1]³ : m·y ≤ a} (a normalised) for a ≤ ½, by inclusion and
  // exclusion over the cube's corners: Σ_v (−1)^|v| max(0, a − m·v)³ / (6 m₀m₁m₂); with
  // a ≤ ½ the corners past two m's add nothing. Its derivative in a, the cut's area, into da.
  double lower(double a, double& da) const {
    auto p = [](double x) { return x > 0.0 ? x : 0.0; };
    const double t[7] = {a, p(a - m0), p(a - m1), p(a - m2), p(a - m0 - m1), p(a - m0 - m2), p(a - m1 - m2)};
    const double sign[7] = {1, -1, -1, -1, 1, 1, 1};
    double v = 0.0, d = 0.0;
    for (int i = 0; i < 7; ++i) {
      v += sign[i] * t[i] * t[i] * t[i];
      d += sign[i] * t[i] * t[i];
    }
    const double prod = m0 * m1 * m2;
    da = d / (2.0 * prod);
    return v / (6.0 * prod);
  }
  // the volume below m·y = a (normalised), any a; the half with a > ½ from V(a) = 1 − V(1 − a),
  // where the sum's terms cancel least
  double volume(double a) const {
    if (a <= 0.0) return 0.0;
    if (a >= 1.0) return 1.0;
    double da;
    if (a > 0.5) return 1.0 - std::clamp(lower(1.0 - a, da), 0.0, 1.0);
    return std::clamp(lower(a, da), 0.0, 1.0);
  }
  // the offset a (normalised) whose volume below is v ∈ (0, 1): Newton's method kept inside a
  // shrinking bracket (bisecting where a step leaves it), from the corner's a³/(6m₀m₁m₂), until
  // a step no longer moves a (about five steps; a converged step is tested before the bracket,
  // which a step of zero would leave); a fixed rule, so that the result is a function of (m, v)
  // alone
  double offset(double v) const {
    const bool upper = v > 0.5;
    const double w = upper ? 1.0 - v : v;
    double lo = 0.0, hi = 0.5;
    double a = std::clamp(std::cbrt(6.0 * w * m0 * m1 * m2), 0.0, 0.5);
    for (int it = 0; it < 60; ++it) {
      double da;
      const double f = lower(a, da) - w;
      if (f < 0.0) lo = a;
      else hi = a;
      double next = da > 0.0 ? a - f / da : 0.5 * (lo + hi);
      if (f == 0.0 || next == a) break;  // converged: Newton's step no longer moves a
      if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
      if (hi - lo < 1e-15) break;
      a = next;
    }
    return upper ? 1.0 - a : a;
  }
};

// The volume of {y ∈ [0, 1]³ : m·y ≤ a} for m ≥ 0 (a not normalised).
inline double cube_cut(double m0, double m1, double m2, double a) {
  if (!(m0 + m1 + m2 > 0.0)) return a >= 0.0 ? 1.0 : 0.0;
  const CubeCut c(m0, m1, m2);
  return c.volume(a / c.scale);
}

// The clay of the half-space {n·x ≤ alpha} (any n) inside the box [lo, lo + h] of the unit cell
// (h > 0): x = lo + h∘y maps the box onto the unit cube, and an axis whose coefficient is
// negative is mirrored (y → 1 − y). (The exact cover of a plane: the tests build clay with it.)
inline double box_cut(const double n[3], double alpha, const double lo[3], const double h[3]) {
  double m[3], a = alpha;
  for (int i = 0; i < 3; ++i) {
    a -= n[i] * lo[i];
    m[i] = n[i] * h[i];
    if (m[i] < 0.0) {
      a -= m[i];
      m[i] = -m[i];
    }
  }
  return h[0] * h[1] * h[2] * cube_cut(m[0], m[1], m[2], a);
}

// A cell's plane, in the cell's own coordinates mirrored so that the outward normal's components
// are all ≥ 0: y_i = 1 − x_i where flip[i] (n_i < 0), else x_i; the clay is {m·y ≤ alpha}, m = |n|.
// A piece and its mirror image then compute every face value with the same operations on the same
// numbers, so mirrored clay moves as the mirror image, bit for bit.
struct CellPlane {
  double m[3];
  bool flip[3];
  double alpha;
};

// The plane of a surface-band cell from its 3 × 3 × 3 neighbourhood r[dk + 1][dj + 1][di + 1]
// (densities clamped to [0, 1], 0 beyond the grid), or false where the cell is not at a surface
// (it or its neighbourhood not both nearly empty somewhere and nearly full somewhere, or no
// gradient): there the face value is transport's usual one. The normal is Youngs' (1982): minus
// the gradient of the densities weighted 4, 2, 1 across the difference (centre, edge, corner),
// each component summed in mirror pairs (a cell and its mirror give the same sum, negated where
// the axis is mirrored); the offset makes the clay behind the plane the cell's density
// (CubeCut::offset).
inline bool fit_plane(const float r[3][3][3], CellPlane& P) {
  const double rho = r[1][1][1];
  if (!(rho > 1e-6 && rho < 1.0 - 1e-6)) return false;
  double lo = 1.0, hi = 0.0;
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i) {
        lo = std::min(lo, double(r[k][j][i]));
        hi = std::max(hi, double(r[k][j][i]));
      }
  if (lo > 0.05 || hi < 0.95) return false;
  // the component along axis a: over the 3 × 3 offsets (p, q) across it, the weighted
  // differences s(p, q) = w(p)·w(q)·(v(+1) − v(−1)), w(0) = 2, w(±1) = 1, summed as
  // s(0,0) + [s(1,0) + s(−1,0)] + [s(0,1) + s(0,−1)] + [(s(1,1) + s(−1,−1)) + (s(1,−1) + s(−1,1))]
  auto value = [&](int a, int along, int p, int q) {
    int d[3];
    d[a] = along;
    d[(a + 1) % 3] = p;
    d[(a + 2) % 3] = q;
    return double(r[d[2] + 1][d[1] + 1][d[0] + 1]);
  };
  double g[3];
  for (int a = 0; a < 3; ++a) {
    auto sd = [&](int p, int q) { return double((2 - std::abs(p)) * (2 - std::abs(q))) * (value(a, 1, p, q) - value(a, -1, p, q)); };
    g[a] = sd(0, 0) + (sd(1, 0) + sd(-1, 0)) + (sd(0, 1) + sd(0, -1)) + ((sd(1, 1) + sd(-1, -1)) + (sd(1, -1) + sd(-1, 1)));
  }
  const double len = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
  if (!(len > 1e-9)) return false;
  for (int i = 0; i < 3; ++i) {
    P.m[i] = std::abs(g[i]) / len;
    P.flip[i] = g[i] > 0.0;  // the outward normal −g points down axis i
  }
  const CubeCut c(P.m[0], P.m[1], P.m[2]);
  P.alpha = c.offset(rho) * c.scale;
  return true;
}

// The clay that crosses the face of a cell with plane P on axis `axis` (its upper face for
// dir = +1, its lower for −1) for a displacement of magnitude u ≤ 1 cell: the slab of the cell
// next to that face, u thick. In the mirrored coordinates the slab is [1 − u, 1] or [0, u]
// along the axis; a plane along the axis (m = 0) holds the same clay in either, and takes [0, u].
inline double slab_clay(const CellPlane& P, int axis, int dir, double u) {
  const bool upper = P.m[axis] > 0.0 && ((dir > 0) != P.flip[axis]);
  double m[3] = {P.m[0], P.m[1], P.m[2]};
  m[axis] *= u;
  const double a = upper ? P.alpha - P.m[axis] * (1.0 - u) : P.alpha;
  return u * cube_cut(m[0], m[1], m[2], a);
}

}  // namespace vclay
