// The case tables of marching cubes and marching tetrahedra, derived from first principles
// rather than typed in (tables.h).
//
// Marching cubes: on each face of the cube the corners with ρ ≥ ½ form cyclic runs; each run
// is cut off by one segment, so an ambiguous face (two diagonal corners inside) always
// separates its inside corners — a rule that reads only the face's four values, so the two
// cubes sharing a face agree. The segments, oriented with the inside on their right seen from
// outside the cube, chain into closed loops; each loop bounds one disk of the surface and is
// triangulated by the minimum-length triangulation that uses no diagonal joining two vertices
// on a common face (such a diagonal would lie in the face, where the neighbouring cube could
// use it too, and the edge would have four triangles).
//
// Marching tetrahedra: the six tetrahedra of the cube around its 0–7 diagonal (a Kuhn
// triangulation, the same in every cube, so neighbouring cubes split shared faces alike); a
// tetrahedron with one or three corners inside gives a triangle, with two a quad (two
// triangles). Orientation is decided once per case from edge midpoints: it cannot change while
// the vertices move along their edges.
#include "surface/tables.h"

#include <array>
#include <cassert>
#include <limits>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

namespace vclay::surface_internal {

namespace {

glm::dvec3 corner_pos(int c) { return glm::dvec3(c & 1, (c >> 1) & 1, (c >> 2) & 1); }

// the edge joining corners a and b, which differ in bits a ^ b with a's bits ⊂ b's or b's ⊂ a's
std::uint8_t edge_of(int a, int b) {
  int lo = a & b, dir = a ^ b;
  return std::uint8_t(lo | dir << 3);
}

glm::dvec3 edge_mid(std::uint8_t e) {
  return corner_pos(edge_corner(e)) + 0.5 * corner_pos(edge_dir(e));
}

// whether two cube edges lie on a common face of the cube
bool share_face(std::uint8_t e, std::uint8_t f) {
  for (int ax = 0; ax < 3; ++ax) {
    int bit = 1 << ax;
    if ((edge_dir(e) & bit) || (edge_dir(f) & bit)) continue;  // an edge along ax is on no face ⟂ ax
    if ((edge_corner(e) & bit) == (edge_corner(f) & bit)) return true;
  }
  return false;
}

// Triangulates the loop (counter-clockwise seen from outside) with the least total diagonal
// length, never using a diagonal between two vertices on a common face.
void triangulate_loop(const std::vector<std::uint8_t>& loop, std::vector<std::uint8_t>& out) {
  const int m = int(loop.size());
  const double inf = std::numeric_limits<double>::infinity();
  auto weight = [&](int i, int j) {
    if (j - i == 1 || (i == 0 && j == m - 1)) return 0.0;
    if (share_face(loop[std::size_t(i)], loop[std::size_t(j)])) return inf;
    return glm::length(edge_mid(loop[std::size_t(i)]) - edge_mid(loop[std::size_t(j)]));
  };
  std::vector<double> cost(std::size_t(m * m), 0.0);
  std::vector<int> best(std::size_t(m * m), -1);
  for (int len = 2; len < m; ++len)
    for (int i = 0; i + len < m; ++i) {
      int j = i + len;
      double c = inf;
      for (int k = i + 1; k < j; ++k) {
        double t = cost[std::size_t(i * m + k)] + cost[std::size_t(k * m + j)] + weight(i, k) + weight(k, j);
        if (t < c) { c = t; best[std::size_t(i * m + j)] = k; }
      }
      cost[std::size_t(i * m + j)] = c;
    }
  assert(cost[std::size_t(m - 1)] < inf && "a loop with no admissible triangulation");
  // emit (i, k, j) for every sub-polygon, in the loop's orientation
  std::vector<std::array<int, 2>> todo{{0, m - 1}};
  while (!todo.empty()) {
    auto [i, j] = todo.back();
    todo.pop_back();
    if (j - i < 2) continue;
    int k = best[std::size_t(i * m + j)];
    out.insert(out.end(), {loop[std::size_t(i)], loop[std::size_t(k)], loop[std::size_t(j)]});
    todo.push_back({k, j});
    todo.push_back({i, k});
  }
}

void marching_cubes_case(int c, std::vector<std::uint8_t>& out) {
  auto in = [&](int corner) { return (c >> corner) & 1; };
  std::array<int, 256> next;  // edge → the edge its loop goes to next
  next.fill(-1);
  for (int ax = 0; ax < 3; ++ax)
    for (int side = 0; side < 2; ++side) {
      // the face's corners, counter-clockwise seen from outside the cube
      int u = (ax + 1) % 3, v = (ax + 2) % 3;
      std::array<int, 4> q;
      const int uv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
      for (int n = 0; n < 4; ++n) {
        int p = side ? n : 3 - n;
        q[std::size_t(n)] = (side << ax) | (uv[p][0] << u) | (uv[p][1] << v);
      }
      // each maximal cyclic run of inside corners q[a..b] gives a segment from edge
      // (q[a−1], q[a]) to edge (q[b], q[b+1]): the inside lies on its right
      for (int a = 0; a < 4; ++a) {
        if (!in(q[std::size_t(a)]) || in(q[std::size_t((a + 3) % 4)])) continue;
        int b = a;
        while (in(q[std::size_t((b + 1) % 4)])) b = (b + 1) % 4;
        std::uint8_t from = edge_of(q[std::size_t((a + 3) % 4)], q[std::size_t(a)]);
        std::uint8_t to = edge_of(q[std::size_t(b)], q[std::size_t((b + 1) % 4)]);
        next[from] = to;
      }
    }
  std::array<bool, 256> seen{};
  for (int e = 0; e < 256; ++e) {
    if (next[std::size_t(e)] < 0 || seen[std::size_t(e)]) continue;
    std::vector<std::uint8_t> loop;
    for (int f = e; !seen[std::size_t(f)]; f = next[std::size_t(f)]) {
      seen[std::size_t(f)] = true;
      loop.push_back(std::uint8_t(f));
      assert(next[std::size_t(f)] >= 0);
    }
    triangulate_loop(loop, out);
  }
}

void marching_tetrahedra_case(int c, std::vector<std::uint8_t>& out) {
  static const int kTets[6][4] = {{0, 1, 3, 7}, {0, 3, 2, 7}, {0, 2, 6, 7}, {0, 6, 4, 7}, {0, 4, 5, 7}, {0, 5, 1, 7}};
  auto in = [&](int corner) { return (c >> corner) & 1; };
  for (const auto& tet : kTets) {
    int ins[4], outs[4], ni = 0, no = 0;
    for (int v : tet) (in(v) ? ins[ni++] : outs[no++]) = v;
    if (ni == 0 || no == 0) continue;
    glm::dvec3 ci{0.0}, co{0.0};
    for (int n = 0; n < ni; ++n) ci += corner_pos(ins[n]) / double(ni);
    for (int n = 0; n < no; ++n) co += corner_pos(outs[n]) / double(no);
    auto emit = [&](std::uint8_t a, std::uint8_t b, std::uint8_t d) {
      glm::dvec3 n = glm::cross(edge_mid(b) - edge_mid(a), edge_mid(d) - edge_mid(a));
      if (glm::dot(n, co - ci) < 0.0) std::swap(b, d);
      out.insert(out.end(), {a, b, d});
    };
    if (ni == 1 || no == 1) {
      int apex = ni == 1 ? ins[0] : outs[0];
      const int* rest = ni == 1 ? outs : ins;
      emit(edge_of(apex, rest[0]), edge_of(apex, rest[1]), edge_of(apex, rest[2]));
    } else {
      // the quad ins[0]–outs[0], ins[0]–outs[1], ins[1]–outs[1], ins[1]–outs[0], in cyclic order
      std::uint8_t e0 = edge_of(ins[0], outs[0]), e1 = edge_of(ins[0], outs[1]), e2 = edge_of(ins[1], outs[1]),
                   e3 = edge_of(ins[1], outs[0]);
      emit(e0, e1, e2);
      emit(e0, e2, e3);
    }
  }
}

CaseTable build(SurfaceMethod m) {
  CaseTable t;
  t.dirs = m == SurfaceMethod::MarchingCubes ? std::vector<int>{1, 2, 4} : std::vector<int>{1, 2, 3, 4, 5, 6, 7};
  t.first.push_back(0);
  for (int c = 0; c < 256; ++c) {
    if (m == SurfaceMethod::MarchingCubes) marching_cubes_case(c, t.edges);
    else marching_tetrahedra_case(c, t.edges);
    t.first.push_back(std::uint16_t(t.edges.size()));
  }
  return t;
}

}  // namespace

const CaseTable& case_table(SurfaceMethod m) {
  static const CaseTable cubes = build(SurfaceMethod::MarchingCubes);
  static const CaseTable tets = build(SurfaceMethod::MarchingTetrahedra);
  return m == SurfaceMethod::MarchingCubes ? cubes : tets;
}

}  // namespace vclay::surface_internal
