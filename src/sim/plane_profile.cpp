// The blurred coverage of a plane, tabulated, and its inverse (plane_profile.h).
#include "sim/plane_profile.h"

#include <algorithm>
#include <cmath>

namespace vclay {

void blur_kernel(double sigma, std::vector<double>& ker) {
  const int R = int(std::ceil(2.0 * sigma));
  ker.assign(std::size_t(2 * R + 1), 0.0);
  double tot = 0.0;
  for (int r = -R; r <= R; ++r) tot += ker[std::size_t(r + R)] = std::exp(-0.5 * r * r / (sigma * sigma));
  for (double& v : ker) v /= tot;
}

namespace {
std::vector<double> kernel(double sigma) {
  std::vector<double> ker;
  blur_kernel(sigma, ker);
  return ker;
}

double coverage_sum(const std::vector<double>& ker, const double n[3], double d) {
  const int R = int(ker.size() / 2);
  double acc = 0.0;
  for (int z = -R; z <= R; ++z)
    for (int y = -R; y <= R; ++y) {
      const double wyz = ker[std::size_t(z + R)] * ker[std::size_t(y + R)];
      const double base = 0.5 - d + n[1] * y + n[2] * z;
      for (int x = -R; x <= R; ++x) acc += wyz * ker[std::size_t(x + R)] * std::clamp(base + n[0] * x, 0.0, 1.0);
    }
  return acc;
}
}  // namespace

double PlaneProfile::blurred_coverage(double sigma, const double n[3], double d) {
  const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  const double u[3] = {n[0] / len, n[1] / len, n[2] / len};
  return coverage_sum(kernel(sigma), u, d);
}

void PlaneProfile::build(double sigma) {
  if (sigma == sigma_ && !table_.empty()) return;
  sigma_ = sigma;
  const std::vector<double> ker = kernel(sigma);
  table_.resize(std::size_t(kDirections) * kDirections * kOffsets);
  for (int a = 0; a < kDirections; ++a)
    for (int b = 0; b < kDirections; ++b) {
      const double u = double(a) / (kDirections - 1), v = double(b) / (kDirections - 1);
      const double len = std::sqrt(1.0 + u * u + v * v);
      const double n[3] = {1.0 / len, u / len, v / len};
      double* col = &table_[(std::size_t(a) * kDirections + b) * kOffsets];
      for (int q = 0; q < kOffsets; ++q) col[q] = coverage_sum(ker, n, -0.5 + double(q) / (kOffsets - 1));
    }
}

double PlaneProfile::target(double rb, const double grad[3]) const {
  // the direction in the table's domain: |components| in falling order, u = m1/m0, v = m2/m0
  double m[3] = {std::fabs(grad[0]), std::fabs(grad[1]), std::fabs(grad[2])};
  if (m[0] < m[1]) std::swap(m[0], m[1]);
  if (m[1] < m[2]) std::swap(m[1], m[2]);
  if (m[0] < m[1]) std::swap(m[0], m[1]);
  double fu = 0.0, fv = 0.0;
  if (m[0] > 0.0) {
    fu = m[1] / m[0] * (kDirections - 1);
    fv = m[2] / m[0] * (kDirections - 1);
  }
  const int a = std::min(int(fu), kDirections - 2), b = std::min(int(fv), kDirections - 2);
  fu -= a;
  fv -= b;
  const double w00 = (1 - fu) * (1 - fv), w10 = fu * (1 - fv), w01 = (1 - fu) * fv, w11 = fu * fv;
  const double* c00 = &table_[(std::size_t(a) * kDirections + b) * kOffsets];
  const double* c01 = c00 + kOffsets;
  const double* c10 = c00 + std::size_t(kDirections) * kOffsets;
  const double* c11 = c10 + kOffsets;
  auto col = [&](int q) { return w00 * c00[q] + w10 * c10[q] + w01 * c01[q] + w11 * c11[q]; };
  // G falls in d: ρ̃ at or above G(−½) is a full cell, at or below G(½) an empty one
  if (rb >= col(0)) return 1.0;
  const double gl = col(kOffsets - 1);
  if (rb <= gl) return 0.0;
  int lo = 0, hi = kOffsets - 1;  // col(lo) > rb > col(hi)... kept by bisection
  double glo = col(0), ghi = gl;
  while (hi - lo > 1) {
    const int mid = (lo + hi) / 2;
    const double gm = col(mid);
    if (gm > rb) {
      lo = mid;
      glo = gm;
    } else {
      hi = mid;
      ghi = gm;
    }
  }
  const double d = -0.5 + (lo + (glo - rb) / (glo - ghi)) / (kOffsets - 1);
  return std::clamp(0.5 - d, 0.0, 1.0);
}

}  // namespace vclay
