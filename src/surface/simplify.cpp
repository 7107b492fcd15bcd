// Simplification of a surface mesh by meshoptimizer's edge collapses (surface.h), checked
// afterwards: a collapse sequence can pinch a thin part into a non-manifold edge, fold a
// triangle through another or leave a vertex lying on a triangle it does not belong to (the
// collapses along a straight crease of a marching-cubes surface do); the checks catch both and
// a milder reduction avoids them.
//
// The self-intersection check is Open3D's criterion (TriangleMesh::IsSelfIntersecting): two
// triangles that share no vertex must not meet, touching included. Triangles are binned by
// their bounding boxes into a uniform grid of cells about two mean edges wide, so only
// neighbours are compared; a pair meets when an edge of one meets the other (closed sets,
// a relative tolerance on the orientation tests so near-contacts count as contacts).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_map>
#include <glm/geometric.hpp>
#include <meshoptimizer.h>

#include "vclay/surface.h"

namespace vclay {

namespace {

// the vertices `indices` uses, in their original order, with indices renumbered
SurfaceMesh compact(const SurfaceMesh& m, const std::vector<std::uint32_t>& indices) {
  std::vector<std::uint32_t> remap(m.vertex_count(), ~0u);
  for (std::uint32_t v : indices) remap[v] = 0;
  SurfaceMesh out;
  for (std::size_t v = 0; v < m.vertex_count(); ++v) {
    if (remap[v] != 0) continue;
    remap[v] = std::uint32_t(out.positions.size());
    out.positions.push_back(m.positions[v]);
    out.normals.push_back(m.normals[v]);
    out.colours.push_back(m.colours[v]);
    out.fluidity.push_back(m.fluidity[v]);
  }
  out.indices.reserve(indices.size());
  for (std::uint32_t v : indices) out.indices.push_back(remap[v]);
  return out;
}

// Collapses along a straight crease leave needles: triangles whose three corners lie on one
// line, the middle corner touching the triangles across the crease. Each such needle is
// removed by flipping its longest edge (a, b) with the triangle (b, a, d) on the other side:
// (a, b, c), (b, a, d) become (c, a, d), (c, d, b), both with area when d is off the line.
// Orientation is kept; a flip that would duplicate an edge (c, d) is skipped.
void flip_needles(SurfaceMesh& m) {
  auto edge_key = [](std::uint32_t a, std::uint32_t b) { return (std::uint64_t(a) << 32) | b; };
  for (int round = 0; round < 4; ++round) {
    const std::size_t n = m.triangle_count();
    std::unordered_map<std::uint64_t, std::uint32_t> half;  // directed edge → triangle
    half.reserve(3 * n);
    for (std::uint32_t t = 0; t < n; ++t)
      for (int e = 0; e < 3; ++e) half[edge_key(m.indices[3 * t + e], m.indices[3 * t + (e + 1) % 3])] = t;
    std::vector<bool> touched(n, false);
    bool flipped = false;
    for (std::uint32_t t = 0; t < n; ++t) {
      if (touched[t]) continue;
      std::uint32_t* v = &m.indices[3 * std::size_t(t)];
      const glm::dvec3 p[3] = {glm::dvec3(m.positions[v[0]]), glm::dvec3(m.positions[v[1]]), glm::dvec3(m.positions[v[2]])};
      double longest = 0.0;
      int e = 0;
      for (int k = 0; k < 3; ++k) {
        const double l = glm::length(p[(k + 1) % 3] - p[k]);
        if (l > longest) longest = l, e = k;
      }
      if (longest == 0.0 || glm::length(glm::cross(p[1] - p[0], p[2] - p[0])) > 1e-6 * longest * longest) continue;
      const std::uint32_t a = v[e], b = v[(e + 1) % 3], c = v[(e + 2) % 3];
      const auto other = half.find(edge_key(b, a));
      if (other == half.end() || touched[other->second]) continue;
      const std::uint32_t u = other->second;
      std::uint32_t* w = &m.indices[3 * std::size_t(u)];
      std::uint32_t d = w[0] + w[1] + w[2] - a - b;
      if (d == c || half.count(edge_key(c, d)) || half.count(edge_key(d, c))) continue;
      v[0] = c, v[1] = a, v[2] = d;
      w[0] = c, w[1] = d, w[2] = b;
      touched[t] = touched[u] = true;
      flipped = true;
    }
    if (!flipped) return;
  }
}

// ---- triangle–triangle contact ----

using dvec3 = glm::dvec3;

// 6 × the signed volume of (a, b, c, d): > 0 when d lies on the side the normal (b−a)×(c−a) points to
double orient(const dvec3& a, const dvec3& b, const dvec3& c, const dvec3& d) {
  return glm::dot(glm::cross(b - a, c - a), d - a);
}

// sign with a tolerance: 0 within ±eps
int sign(double v, double eps) { return v > eps ? 1 : (v < -eps ? -1 : 0); }

double cross2(const glm::dvec2& a, const glm::dvec2& b, const glm::dvec2& c) {
  return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
}

// closed segments pq and ab in the plane meet
bool segments_meet_2d(const glm::dvec2& p, const glm::dvec2& q, const glm::dvec2& a, const glm::dvec2& b, double eps) {
  const int d1 = sign(cross2(a, b, p), eps), d2 = sign(cross2(a, b, q), eps);
  const int d3 = sign(cross2(p, q, a), eps), d4 = sign(cross2(p, q, b), eps);
  if (d1 * d2 < 0 && d3 * d4 < 0) return true;
  auto on = [&](const glm::dvec2& u, const glm::dvec2& v, const glm::dvec2& w, int d) {
    return d == 0 && std::min(u.x, v.x) - eps <= w.x && w.x <= std::max(u.x, v.x) + eps && std::min(u.y, v.y) - eps <= w.y &&
           w.y <= std::max(u.y, v.y) + eps;
  };
  return on(a, b, p, d1) || on(a, b, q, d2) || on(p, q, a, d3) || on(p, q, b, d4);
}

// the closed segment pq and the closed triangle abc meet (3D; coplanar cases in 2D)
bool segment_meets_triangle(const dvec3& p, const dvec3& q, const dvec3& a, const dvec3& b, const dvec3& c, double eps3) {
  const int sp = sign(orient(a, b, c, p), eps3), sq = sign(orient(a, b, c, q), eps3);
  if (sp * sq > 0) return false;
  if (sp == 0 && sq == 0) {
    // coplanar: drop the axis the normal leans on most
    const dvec3 n = glm::abs(glm::cross(b - a, c - a));
    const int drop = n.x >= n.y && n.x >= n.z ? 0 : (n.y >= n.z ? 1 : 2);
    auto flat = [&](const dvec3& v) { return drop == 0 ? glm::dvec2(v.y, v.z) : drop == 1 ? glm::dvec2(v.x, v.z) : glm::dvec2(v.x, v.y); };
    const glm::dvec2 P = flat(p), Q = flat(q), A = flat(a), B = flat(b), C = flat(c);
    const double eps2 = std::cbrt(eps3) * std::cbrt(eps3);
    const int s0 = sign(cross2(A, B, P), eps2), s1 = sign(cross2(B, C, P), eps2), s2 = sign(cross2(C, A, P), eps2);
    if ((s0 >= 0 && s1 >= 0 && s2 >= 0) || (s0 <= 0 && s1 <= 0 && s2 <= 0)) return true;  // p inside
    return segments_meet_2d(P, Q, A, B, eps2) || segments_meet_2d(P, Q, B, C, eps2) || segments_meet_2d(P, Q, C, A, eps2);
  }
  // pq reaches the plane: does the line through it pass through the triangle?
  const int s0 = sign(orient(p, q, a, b), eps3), s1 = sign(orient(p, q, b, c), eps3), s2 = sign(orient(p, q, c, a), eps3);
  return (s0 >= 0 && s1 >= 0 && s2 >= 0) || (s0 <= 0 && s1 <= 0 && s2 <= 0);
}

bool triangles_meet(const dvec3 (&t)[3], const dvec3 (&u)[3], double eps3) {
  for (int e = 0; e < 3; ++e) {
    if (segment_meets_triangle(t[e], t[(e + 1) % 3], u[0], u[1], u[2], eps3)) return true;
    if (segment_meets_triangle(u[e], u[(e + 1) % 3], t[0], t[1], t[2], eps3)) return true;
  }
  return false;
}

}  // namespace

std::vector<std::pair<std::uint32_t, std::uint32_t>> self_intersections(const SurfaceMesh& m, std::size_t max_pairs) {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> found;
  const std::size_t n = m.triangle_count();
  if (n < 2 || max_pairs == 0) return found;
  std::vector<dvec3> lo(n), hi(n);
  double edges = 0.0;
  dvec3 all_lo(INFINITY), all_hi(-INFINITY);
  for (std::size_t t = 0; t < n; ++t) {
    const dvec3 a(m.positions[m.indices[3 * t]]), b(m.positions[m.indices[3 * t + 1]]), c(m.positions[m.indices[3 * t + 2]]);
    lo[t] = glm::min(a, glm::min(b, c));
    hi[t] = glm::max(a, glm::max(b, c));
    all_lo = glm::min(all_lo, lo[t]);
    all_hi = glm::max(all_hi, hi[t]);
    edges += glm::length(b - a) + glm::length(c - b) + glm::length(a - c);
  }
  const double mean_edge = std::max(edges / double(3 * n), 1e-12);
  const double eps3 = 1e-9 * mean_edge * mean_edge * mean_edge;  // orientation volumes within this count as 0
  const double pad = 1e-6 * mean_edge;
  // cells of two mean edges; a triangle goes into every cell its (padded) box touches
  const double cell = 2.0 * mean_edge;
  auto key = [&](const dvec3& p) {
    const glm::i64vec3 c(glm::floor((p - all_lo) / cell));
    return (std::uint64_t(c.x) * 73856093u) ^ (std::uint64_t(c.y) * 19349663u) ^ (std::uint64_t(c.z) * 83492791u) ^
           (std::uint64_t(c.z) << 42) ^ (std::uint64_t(c.y) << 21) ^ std::uint64_t(c.x);
  };
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> bins;
  for (std::size_t t = 0; t < n; ++t) {
    const glm::i64vec3 c0(glm::floor((lo[t] - pad - all_lo) / cell)), c1(glm::floor((hi[t] + pad - all_lo) / cell));
    for (std::int64_t z = c0.z; z <= c1.z; ++z)
      for (std::int64_t y = c0.y; y <= c1.y; ++y)
        for (std::int64_t x = c0.x; x <= c1.x; ++x)
          bins[key(all_lo + (dvec3(double(x), double(y), double(z)) + 0.5) * cell)].push_back(std::uint32_t(t));
  }
  // each pair once: in the first cell (lowest x, y, z) that both boxes touch
  auto first_shared_cell = [&](std::uint32_t t, std::uint32_t u) {
    const dvec3 p = glm::max(lo[t], lo[u]) - pad;
    return key(all_lo + (glm::floor((p - all_lo) / cell) + 0.5) * cell);
  };
  for (const auto& [k, tris] : bins) {
    for (std::size_t i = 0; i < tris.size(); ++i)
      for (std::size_t j = i + 1; j < tris.size(); ++j) {
        const std::uint32_t t = std::min(tris[i], tris[j]), u = std::max(tris[i], tris[j]);
        if (glm::any(glm::greaterThan(lo[t] - pad, hi[u])) || glm::any(glm::greaterThan(lo[u] - pad, hi[t]))) continue;
        const std::uint32_t* a = &m.indices[3 * std::size_t(t)];
        const std::uint32_t* b = &m.indices[3 * std::size_t(u)];
        bool shared = false;
        for (int x = 0; x < 3; ++x)
          for (int y = 0; y < 3; ++y) shared |= a[x] == b[y];
        if (shared || first_shared_cell(t, u) != k) continue;
        const dvec3 T[3] = {dvec3(m.positions[a[0]]), dvec3(m.positions[a[1]]), dvec3(m.positions[a[2]])};
        const dvec3 U[3] = {dvec3(m.positions[b[0]]), dvec3(m.positions[b[1]]), dvec3(m.positions[b[2]])};
        if (triangles_meet(T, U, eps3)) {
          found.emplace_back(t, u);
          if (found.size() >= max_pairs) return found;
        }
      }
  }
  std::sort(found.begin(), found.end());
  return found;
}

SurfaceMesh simplify_surface(const SurfaceMesh& m, double ratio, SimplifyReport* report) {
  SimplifyReport rep;
  SurfaceMesh current = m;
  const std::size_t target = std::size_t(double(m.triangle_count()) * std::clamp(ratio, 0.0, 1.0));
  // passes of at most 30 % each, every result checked. A pass that makes triangles meet is
  // retried with the triangles of `current` around the contacts frozen: they are left out of
  // meshopt's input, so their edges become a border it keeps (LockBorder), and put back
  // afterwards. A pass that fails otherwise, or still after kFreezes rounds, is retried
  // milder, and the last good mesh is kept when even that fails. A surface extracted from
  // clay meets itself nowhere; should the given mesh already, no pass may add contacts.
  const std::size_t contacts = self_intersections(m, 1).empty() ? 0 : self_intersections(m).size();
  constexpr int kFreezes = 8;
  std::vector<std::uint32_t> out, free_part, frozen_part;
  std::vector<std::uint8_t> frozen(current.triangle_count(), 0);
  double step = 0.7;
  int freezes = 0;
  while (current.triangle_count() > target && step < 0.99) {
    ++rep.attempts;
    const std::size_t want = std::max(target, std::size_t(double(current.triangle_count()) * step)) * 3;
    free_part.clear();
    frozen_part.clear();
    for (std::size_t t = 0; t < current.triangle_count(); ++t) {
      std::vector<std::uint32_t>& part = frozen[t] ? frozen_part : free_part;
      part.insert(part.end(), current.indices.begin() + std::ptrdiff_t(3 * t), current.indices.begin() + std::ptrdiff_t(3 * t + 3));
    }
    out.resize(free_part.size());
    // the error bound is left open (1 = the mesh's extent): the ratio asked for decides; a
    // closed mesh has no border but the frozen region's, locking it only guards meshes with holes
    const std::size_t n = meshopt_simplify(out.data(), free_part.data(), free_part.size(), &current.positions[0].x,
                                           current.vertex_count(), sizeof(glm::vec3), want > frozen_part.size() ? want - frozen_part.size() : 0,
                                           1.0f, meshopt_SimplifyLockBorder);
    out.resize(n);
    out.insert(out.end(), frozen_part.begin(), frozen_part.end());
    SurfaceMesh next = compact(current, out);
    flip_needles(next);
    const bool reduced = next.triangle_count() > 0 && next.triangle_count() < current.triangle_count();
    const bool manifold = reduced && mesh_topology(next.indices, next.vertex_count()).closed_manifold();
    std::vector<std::pair<std::uint32_t, std::uint32_t>> met;
    if (manifold) met = self_intersections(next, contacts + 64);
    if (manifold && met.size() <= contacts) {
      current = std::move(next);
      frozen.assign(current.triangle_count(), 0);
      step = 0.7;
      freezes = 0;
    } else if (manifold && freezes < kFreezes) {
      // freeze every triangle of `current` with a corner within two mean edges of a contact
      // (collapses move vertices onto vertices of `current`, so the contact's source lies there)
      ++freezes;
      double edges = 0.0;
      for (std::size_t t = 0; t < current.triangle_count(); ++t)
        for (int e = 0; e < 3; ++e)
          edges += glm::length(current.positions[current.indices[3 * t + e]] - current.positions[current.indices[3 * t + (e + 1) % 3]]);
      const float margin = float(2.0 * edges / double(3 * std::max<std::size_t>(current.triangle_count(), 1)));
      std::vector<std::pair<glm::vec3, glm::vec3>> boxes;
      for (auto [a, b] : met) {
        glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
        for (std::uint32_t t : {a, b})
          for (int e = 0; e < 3; ++e) {
            lo = glm::min(lo, next.positions[next.indices[3 * t + e]]);
            hi = glm::max(hi, next.positions[next.indices[3 * t + e]]);
          }
        boxes.emplace_back(lo - margin, hi + margin);
      }
      for (std::size_t t = 0; t < current.triangle_count(); ++t)
        for (int e = 0; e < 3 && !frozen[t]; ++e) {
          const glm::vec3& p = current.positions[current.indices[3 * t + e]];
          for (const auto& [lo, hi] : boxes)
            if (glm::all(glm::greaterThanEqual(p, lo)) && glm::all(glm::lessThanEqual(p, hi))) { frozen[t] = 1; break; }
        }
    } else {
      step = 0.5 * (step + 1.0);  // milder
      frozen.assign(current.triangle_count(), 0);
      freezes = 0;
    }
  }
  rep.ratio = m.triangle_count() ? double(current.triangle_count()) / double(m.triangle_count()) : 1.0;
  rep.closed = mesh_topology(current.indices, current.vertex_count()).closed_manifold();
  rep.self_intersecting = !self_intersections(current, 1).empty();
  if (report) *report = rep;
  return current;
}

}  // namespace vclay
