// The Poisson solver of layer 2's projection (vclay/poisson.h, src/core/poisson.cpp).
#include <gtest/gtest.h>
#include <cmath>
#include <random>
#include <tbb/global_control.h>

#include "vclay/poisson.h"

namespace vclay::test {
namespace {

std::size_t at(const PoissonProblem& pb, int i, int j, int k) {
  return std::size_t(i) + std::size_t(pb.size.x) * (std::size_t(j) + std::size_t(pb.size.y) * std::size_t(k));
}

// max |b − Aφ| over the unknowns, from the definition (independent of the solver's loops)
double residual(const PoissonProblem& pb, const std::vector<float>& phi) {
  double worst = 0.0;
  for (int k = 0; k < pb.size.z; ++k)
    for (int j = 0; j < pb.size.y; ++j)
      for (int i = 0; i < pb.size.x; ++i) {
        const std::size_t c = at(pb, i, j, k);
        if (pb.kind[c] != kPoissonUnknown) continue;
        double a = 0.0;
        const int d[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
        for (const auto& o : d) {
          const int x = i + o[0], y = j + o[1], z = k + o[2];
          if (x < 0 || y < 0 || z < 0 || x >= pb.size.x || y >= pb.size.y || z >= pb.size.z) continue;
          const std::size_t n = at(pb, x, y, z);
          if (pb.kind[n] == kPoissonWall) continue;
          a += double(phi[c]) - (pb.kind[n] == kPoissonUnknown ? double(phi[n]) : 0.0);
        }
        worst = std::max(worst, std::fabs(double(pb.rhs[c]) - a));
      }
  return worst;
}

// A ball of unknowns of radius r centred in a box of air (fixed), a source at its centre.
PoissonProblem ball(int n, double r, float source) {
  PoissonProblem pb;
  pb.size = {n, n, n};
  pb.kind.assign(std::size_t(n) * n * n, kPoissonFixed);
  pb.rhs.assign(pb.kind.size(), 0.0f);
  const double c = 0.5 * (n - 1);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        if ((i - c) * (i - c) + (j - c) * (j - c) + (k - c) * (k - c) <= r * r) pb.kind[at(pb, i, j, k)] = kPoissonUnknown;
  pb.rhs[at(pb, n / 2, n / 2, n / 2)] = source;
  return pb;
}

TEST(Poisson, SolvesToTheToleranceInFewIterations) {
  // random walls and sources in clay with air on two faces of the box; the residual is checked
  // from the definition, and multigrid keeps the iterations low for a 48³ box
  PoissonProblem pb;
  pb.size = {48, 40, 36};
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  pb.kind.assign(std::size_t(48) * 40 * 36, kPoissonUnknown);
  pb.rhs.assign(pb.kind.size(), 0.0f);
  for (int k = 0; k < pb.size.z; ++k)
    for (int j = 0; j < pb.size.y; ++j)
      for (int i = 0; i < pb.size.x; ++i) {
        const std::size_t c = at(pb, i, j, k);
        if (k == pb.size.z - 1 || i == 0) pb.kind[c] = kPoissonFixed;
        else if (u(rng) < 0.1f) pb.kind[c] = kPoissonWall;
        else if (u(rng) < 0.05f) pb.rhs[c] = u(rng);
      }
  PoissonSolver solver;
  std::vector<float> phi;
  const PoissonStats st = solver.solve(pb, phi, 1e-4, 100);
  EXPECT_TRUE(st.converged);
  EXPECT_LE(st.iterations, 25);
  EXPECT_LE(residual(pb, phi), 2e-4);  // the solver's running residual drifts from the true one in floats
  std::printf("48x40x36 with walls: %d iterations, residual %.2g\n", st.iterations, residual(pb, phi));
  // φ ≥ 0 for a non-negative source (the maximum principle): no flow leaves the air
  float lowest = 0.0f;
  for (std::size_t c = 0; c < phi.size(); ++c) lowest = std::min(lowest, phi[c]);
  EXPECT_GE(lowest, -1e-4f);
}

TEST(Poisson, DeeperClayDoesNotNeedManyMoreIterations) {
  // a source at the centre of balls of radius 6, 12 and 24: plain conjugate gradients would need
  // about 4× the iterations at 4× the radius; the multigrid-preconditioned solver stays near flat
  int its[3];
  const double radii[3] = {6, 12, 24};
  for (int n = 0; n < 3; ++n) {
    const PoissonProblem pb = ball(int(2 * radii[n]) + 6, radii[n], 10.0f);
    PoissonSolver solver;
    std::vector<float> phi;
    const PoissonStats st = solver.solve(pb, phi, 1e-5, 200);
    ASSERT_TRUE(st.converged);
    EXPECT_LE(residual(pb, phi), 2e-5);
    its[n] = st.iterations;
    std::printf("ball of radius %.0f: %d iterations\n", radii[n], st.iterations);
  }
  EXPECT_LE(its[2], 2 * its[0] + 2);
}

TEST(Poisson, APointSourceFlowsOutOfABallEvenlyInEveryDirection) {
  // what leaves a ball of radius 14 through its surface, by direction: along the axes and
  // along the diagonals alike (a 6-connected distance would send it to the six poles)
  const PoissonProblem pb = ball(34, 14.0, 100.0f);
  PoissonSolver solver;
  std::vector<float> phi;
  ASSERT_TRUE(solver.solve(pb, phi, 1e-5, 200).converged);
  const double c = 0.5 * (pb.size.x - 1);
  double axis = 0.0, diagonal = 0.0, total = 0.0;
  for (int k = 0; k < pb.size.z; ++k)
    for (int j = 0; j < pb.size.y; ++j)
      for (int i = 0; i < pb.size.x; ++i) {
        const std::size_t u = at(pb, i, j, k);
        if (pb.kind[u] != kPoissonFixed) continue;
        double in = 0.0;  // what flows into this air cell
        const int d[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
        for (const auto& o : d) {
          const int x = i + o[0], y = j + o[1], z = k + o[2];
          if (x < 0 || y < 0 || z < 0 || x >= pb.size.x || y >= pb.size.y || z >= pb.size.z) continue;
          if (pb.kind[at(pb, x, y, z)] == kPoissonUnknown) in += phi[at(pb, x, y, z)];
        }
        if (in == 0.0) continue;
        total += in;
        const double dx = std::fabs(i - c), dy = std::fabs(j - c), dz = std::fabs(k - c), len = std::sqrt(dx * dx + dy * dy + dz * dz);
        const double cos_axis = std::max({dx, dy, dz}) / len, cos_diag = (dx + dy + dz) / (std::sqrt(3.0) * len);
        if (cos_axis > std::cos(0.35)) axis += in;       // within 20° of an axis (6 caps)
        if (cos_diag > std::cos(0.35)) diagonal += in;   // within 20° of a diagonal (8 caps)
      }
  EXPECT_NEAR(total, 100.0, 1e-2);
  // per cap: 6 axis caps, 8 diagonal caps of the same solid angle
  const double per_axis = axis / 6.0, per_diagonal = diagonal / 8.0;
  std::printf("per cap: along an axis %.3f, along a diagonal %.3f (of %.1f)\n", per_axis, per_diagonal, total);
  EXPECT_NEAR(per_axis / per_diagonal, 1.0, 0.1);
}

TEST(Poisson, AMirroredProblemGivesTheMirroredSolutionBitForBit) {
  // random walls and sources (no symmetry of its own) in boxes of odd and even sizes, mirrored
  // along x, y and z: the app's symmetric strokes rely on an exact mirror
  for (const glm::ivec3 size : {glm::ivec3(21, 18, 15), glm::ivec3(24, 17, 20)}) {
    PoissonProblem pb;
    pb.size = size;
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    const std::size_t N = std::size_t(size.x) * size.y * size.z;
    pb.kind.assign(N, kPoissonUnknown);
    pb.rhs.assign(N, 0.0f);
    for (std::size_t c = 0; c < N; ++c) {
      const float v = u(rng);
      pb.kind[c] = v < 0.15f ? kPoissonFixed : v < 0.25f ? kPoissonWall : kPoissonUnknown;
      if (pb.kind[c] == kPoissonUnknown && u(rng) < 0.2f) pb.rhs[c] = u(rng);
    }
    PoissonSolver solver;
    std::vector<float> phi, mphi;
    solver.solve(pb, phi, 1e-6, 100);
    for (int axis = 0; axis < 3; ++axis) {
      auto mirror = [&](int i, int j, int k) {
        glm::ivec3 x(i, j, k);
        x[axis] = size[axis] - 1 - x[axis];
        return at(pb, x.x, x.y, x.z);
      };
      PoissonProblem m = pb;
      for (int k = 0; k < size.z; ++k)
        for (int j = 0; j < size.y; ++j)
          for (int i = 0; i < size.x; ++i) {
            m.kind[mirror(i, j, k)] = pb.kind[at(pb, i, j, k)];
            m.rhs[mirror(i, j, k)] = pb.rhs[at(pb, i, j, k)];
          }
      solver.solve(m, mphi, 1e-6, 100);
      std::size_t differ = 0;
      for (int k = 0; k < size.z; ++k)
        for (int j = 0; j < size.y; ++j)
          for (int i = 0; i < size.x; ++i) differ += mphi[mirror(i, j, k)] != phi[at(pb, i, j, k)];
      EXPECT_EQ(differ, 0u) << "box " << size.x << "x" << size.y << "x" << size.z << ", mirrored along axis " << axis;
    }
  }
}

TEST(Poisson, TheSameProblemGivesTheSameSolutionOnAnyThreadCount) {
  const PoissonProblem pb = ball(40, 17.0, 30.0f);
  std::vector<float> one, two;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    PoissonSolver solver;
    solver.solve(pb, one, 1e-6, 100);
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 4);
    PoissonSolver solver;
    solver.solve(pb, two, 1e-6, 100);
  }
  EXPECT_EQ(one, two);
}

}  // namespace
}  // namespace vclay::test
