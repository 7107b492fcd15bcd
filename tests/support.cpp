// Test support (see support.h).
#include "support.h"

#include <gtest/gtest.h>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <variant>

namespace vclay::test {

std::string source_path(const std::string& relative) { return std::string(VCLAY_SOURCE_DIR) + "/" + relative; }

bool python_has(const std::string& module) {
  return std::system(("/usr/bin/python3 -c 'import " + module + "' >/dev/null 2>&1").c_str()) == 0;
}

Scene scene_file(const std::string& name) {
  auto r = load_scene(source_path("scenes/" + name + ".json"));
  if (auto* e = std::get_if<InputError>(&r)) {
    ADD_FAILURE() << e->text();
    return {};
  }
  return std::get<Scene>(r);
}

State run_scene(const Scene& sc, RunRecord& rec, int steps, int every) {
  Engine e(build_state(sc), sc.params, sc.tools);
  const State& s = e.clay();
  const int n = steps < 0 ? sc.steps : steps;
  const std::vector<double> prop0 = property_mass(s);
  bool paints = false;
  for (const Tool& t : sc.tools) paints |= t.action == Action::Paint || t.action == Action::Add || t.action == Action::Remove;
  for (int i = 0; i < n; ++i) {
    const StepReport& last = e.step();
    const double expected = s.initial_mass + s.added - s.removed;
    const double mass = total_mass(s);
    if (expected <= 0.0) continue;
    rec.worst_mass_error = std::max(rec.worst_mass_error, std::abs(mass - expected) / expected);
    rec.worst_fog = std::max(rec.worst_fog, fog_mass(s) / mass);
    // layer 2 converged: it stopped before its budget ran out and left (almost) no excess
    bool converged = last.at_rest || (last.conserve_iterations < sc.params.volume_iterations * last.substeps &&
                                      last.excess_left <= sc.params.volume_tolerance * mass);
    if (converged) {
      rec.worst_max_density = std::max(rec.worst_max_density, max_density_outside_tools(s, sc.tools));
      rec.worst_tool_mass = std::max(rec.worst_tool_mass, tool_mass(s, sc.tools) / mass);
    }
    if (!paints && (i + 1) % every == 0) {
      std::vector<double> pm = property_mass(s);
      for (std::size_t q = 0; q < pm.size(); ++q) {
        double ref = std::max(std::abs(prop0[q]), 1e-3 * expected);  // a property absent at the start: relative to the mass
        rec.worst_property_error = std::max(rec.worst_property_error, std::abs(pm[q] - prop0[q]) / ref);
      }
    }
  }
  rec.steps = n;
  return e.release();
}

glm::dvec3 slice_centroid(const State& s, int i) {
  const GridSpec& g = s.grid;
  glm::dvec3 c{0.0};
  double m = 0.0;
  for (int k = 0; k < g.size.z; ++k)
    for (int j = 0; j < g.size.y; ++j) {
      double r = s.density[g.index(i, j, k)];
      c += r * g.centre(i, j, k);
      m += r;
    }
  return m > 0.0 ? c / m : glm::dvec3(NAN);
}

int cells_at_least(const State& s, int i, float rho) {
  const GridSpec& g = s.grid;
  int n = 0;
  for (int k = 0; k < g.size.z; ++k)
    for (int j = 0; j < g.size.y; ++j) n += s.density[g.index(i, j, k)] >= rho;
  return n;
}

double stripe_angle_z(const State& s, int k, double cx, double cy) {
  double sx = 0, sy = 0;
  for (int j = 0; j < s.grid.size.y; ++j)
    for (int i = 0; i < s.grid.size.x; ++i) {
      const std::size_t c = s.grid.index(i, j, k);
      const double w = s.density[c] * (s.props[kColour][c] - s.props[kColour + 1][c]);
      const glm::dvec3 p = s.grid.centre(i, j, k);
      sx += w * (p.x - cx);
      sy += w * (p.y - cy);
    }
  return std::atan2(sy, sx) * 180.0 / M_PI;
}

double stripe_boundary_angle_z(const State& s, int k) {
  const GridSpec& g = s.grid;
  auto diff = [&](std::size_t c) { return double(s.props[kColour][c]) - double(s.props[kColour + 1][c]); };
  std::vector<glm::dvec2> mid;
  glm::dvec2 toward(0.0);
  for (int j = 0; j < g.size.y; ++j)
    for (int i = 0; i < g.size.x; ++i) {
      const std::size_t a = g.index(i, j, k);
      if (s.density[a] < 0.5f) continue;
      for (int q = 0; q < 2; ++q) {
        const int ni = i + (q == 0), nj = j + (q == 1);
        if (ni >= g.size.x || nj >= g.size.y) continue;
        const std::size_t b = g.index(ni, nj, k);
        if (s.density[b] < 0.5f || (diff(a) > 0.0) == (diff(b) > 0.0)) continue;
        const glm::dvec2 pa(g.centre(i, j, k)), pb(g.centre(ni, nj, k));
        mid.push_back(0.5 * (pa + pb));
        toward += diff(a) > 0.0 ? pa - pb : pb - pa;
      }
    }
  glm::dvec2 m(0.0);
  for (const glm::dvec2& p : mid) m += p / double(mid.size());
  double sxx = 0.0, syy = 0.0, sxy = 0.0;
  for (const glm::dvec2& p : mid) {
    sxx += (p.x - m.x) * (p.x - m.x);
    syy += (p.y - m.y) * (p.y - m.y);
    sxy += (p.x - m.x) * (p.y - m.y);
  }
  // the line's direction: the covariance's principal axis; the normal is perpendicular to it
  const double along = 0.5 * std::atan2(2.0 * sxy, sxx - syy);
  glm::dvec2 n(-std::sin(along), std::cos(along));
  if (glm::dot(n, toward) < 0.0) n = -n;
  return std::atan2(n.y, n.x) * 180.0 / M_PI;
}

void paint_halves_x(State& s, int from_i) {
  for (int k = 0; k < s.grid.size.z; ++k)
    for (int j = 0; j < s.grid.size.y; ++j)
      for (int i = 0; i < s.grid.size.x; ++i) {
        const std::size_t c = s.grid.index(i, j, k);
        s.props[kColour][c] = i >= from_i ? 1.0f : 0.0f;
        s.props[kColour + 1][c] = i >= from_i ? 0.0f : 1.0f;
        s.props[kColour + 2][c] = 0.0f;
      }
}

double stripe_angle(const State& s, int i, double y0, double z0) {
  const GridSpec& g = s.grid;
  double ay = 0.0, az = 0.0;
  for (int k = 0; k < g.size.z; ++k)
    for (int j = 0; j < g.size.y; ++j) {
      std::size_t c = g.index(i, j, k);
      double w = double(s.density[c]) * (double(s.props[kColour][c]) - double(s.props[kColour + 2][c]));
      glm::dvec3 x = g.centre(i, j, k);
      ay += w * (x.y - y0);
      az += w * (x.z - z0);
    }
  // red starts below the axis (−z): angle 0 there, growing with a rotation about +x
  return std::atan2(ay, -az) * 180.0 / M_PI;
}

std::vector<double> crossing_radii(const State& s, const glm::dvec3& centre, int n) {
  std::vector<double> out;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  const double step = 0.05 * s.grid.cell;
  for (int q = 0; q < n; ++q) {
    double z = 1.0 - 2.0 * (q + 0.5) / n, r = std::sqrt(1.0 - z * z), a = golden * q;
    glm::dvec3 d{r * std::cos(a), r * std::sin(a), z};
    double t = 0.0, prev = sample_density(s, centre);
    while (t < 1e4) {
      double v = sample_density(s, centre + (t + step) * d);
      if (prev >= 0.5 && v < 0.5) { t += step * (prev - 0.5) / (prev - v); break; }
      prev = v;
      t += step;
    }
    out.push_back(t);
  }
  return out;
}

double surface_height(const State& s, double x, double y) {
  const double h = s.grid.cell, top = s.grid.size.z * h;
  for (double z = top; z > 0.0; z -= 0.05 * h)
    if (sample_density(s, {x, y, z}) >= 0.5) return z;
  return 0.0;
}

}  // namespace vclay::test
