// Validation of what an Engine is given: tools and clay (the parameters: params.cpp). Once,
// when given; the stages trust the values afterwards.
#include <cmath>
#include <string>

#include "vclay/engine.h"

namespace vclay {

InvalidSetup::InvalidSetup(std::string f, const std::string& expected)
    : std::invalid_argument(f + ": expected " + expected), field(std::move(f)) {}

namespace {

bool finite3(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

std::optional<SetupProblem> check_shape(const Shape& s, const std::string& at) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  switch (s.kind) {
    case ShapeKind::Sphere:
      if (!positive(s.radius)) return SetupProblem{at + ".radius", "a length > 0"};
      break;
    case ShapeKind::Box:
      if (!positive(s.half.x) || !positive(s.half.y) || !positive(s.half.z))
        return SetupProblem{at + ".half", "three lengths > 0"};
      break;
    case ShapeKind::Capsule:
      if (!positive(s.radius)) return SetupProblem{at + ".radius", "a length > 0"};
      if (!std::isfinite(s.half_length) || s.half_length < 0.0) return SetupProblem{at + ".half_length", "a length ≥ 0"};
      break;
    case ShapeKind::Cylinder:
      if (!positive(s.radius)) return SetupProblem{at + ".radius", "a length > 0"};
      if (!positive(s.half_length)) return SetupProblem{at + ".half_length", "a length > 0"};
      break;
    default:
      return SetupProblem{at + ".shape", "sphere, box, capsule or cylinder"};
  }
  return std::nullopt;
}

// A property value a tool carries or paints: a component of the clay, a finite value, in the
// range of its channel (fluidity [0, 1), colour [0, 1]).
std::optional<SetupProblem> check_value(const PropertyValue& v, int components, const std::string& at) {
  if (v.component < 0 || v.component >= components)
    return SetupProblem{at + ".component", "a property component in [0, " + std::to_string(components) + ")"};
  if (!std::isfinite(v.value)) return SetupProblem{at + ".value", "a finite number"};
  if (v.component == kFluidity && !(v.value >= 0.0f && v.value < 1.0f))
    return SetupProblem{at + ".value", "a fluidity in [0, 1)"};
  if (v.component >= kColour && v.component < kColour + 3 && !(v.value >= 0.0f && v.value <= 1.0f))
    return SetupProblem{at + ".value", "a colour component in [0, 1]"};
  return std::nullopt;
}

}  // namespace

std::optional<SetupProblem> validate_tools(const std::vector<Tool>& tools, int components) {
  for (std::size_t n = 0; n < tools.size(); ++n) {
    const Tool& t = tools[n];
    const std::string at = "tools[" + std::to_string(n) + "]";
    if (auto bad = check_shape(t.shape, at)) return bad;
    if (t.path.empty()) return SetupProblem{at + ".path", "at least one key"};
    for (std::size_t k = 0; k < t.path.size(); ++k) {
      const std::string key = at + ".path[" + std::to_string(k) + "]";
      if (k > 0 && t.path[k].step <= t.path[k - 1].step) return SetupProblem{key + ".step", "steps strictly increasing"};
      if (!finite3(t.path[k].pose.pos)) return SetupProblem{key + ".pos", "three finite numbers"};
      if (!finite3(t.path[k].pose.rot)) return SetupProblem{key + ".rot", "three finite numbers (degrees)"};
    }
    if (t.active_from > t.active_to) return SetupProblem{at + ".active", "[from, to] with from ≤ to"};
    switch (t.action) {
      case Action::Deform:
        break;
      case Action::Add:
      case Action::Remove:
        if (!std::isfinite(t.rate) || t.rate < 0.0) return SetupProblem{at + ".rate", "a density per step ≥ 0"};
        break;
      case Action::Paint:
        if (!std::isfinite(t.rate) || t.rate < 0.0 || t.rate > 1.0) return SetupProblem{at + ".rate", "a fraction in [0, 1]"};
        break;
      default:
        return SetupProblem{at + ".action", "deform, add, remove or paint"};
    }
    for (std::size_t k = 0; k < t.properties.size(); ++k)
      if (auto bad = check_value(t.properties[k], components, at + ".properties[" + std::to_string(k) + "]")) return bad;
  }
  return std::nullopt;
}

std::optional<SetupProblem> validate_clay(const State& s) {
  const GridSpec& g = s.grid;
  for (int a = 0; a < 3; ++a)
    if (g.size[a] < 1 || g.size[a] > kMaxGridAxis)
      return SetupProblem{"clay.grid.size", "1 to " + std::to_string(kMaxGridAxis) + " cells per axis"};
  if (!std::isfinite(g.cell) || g.cell <= 0.0) return SetupProblem{"clay.grid.cell", "a cell edge > 0"};
  const std::size_t n = g.cells();
  if (s.density.size() != n) return SetupProblem{"clay.density", std::to_string(n) + " cells"};
  if (s.channels.size() < 2 || s.channels[0].name != "fluidity" || s.channels[0].components != 1 ||
      s.channels[1].name != "colour" || s.channels[1].components != 3)
    return SetupProblem{"clay.channels", "fluidity (1 component) and colour (3) first"};
  int first = 0;
  for (std::size_t c = 0; c < s.channels.size(); ++c) {
    const Channel& ch = s.channels[c];
    const std::string at = "clay.channels[" + std::to_string(c) + "]";
    if (ch.components < 1 || ch.first != first || int(ch.default_value.size()) != ch.components)
      return SetupProblem{at, "components ≥ 1, laid out in order, one default per component"};
    first += ch.components;
  }
  if (int(s.props.size()) != first) return SetupProblem{"clay.props", std::to_string(first) + " property components"};
  for (std::size_t v = 0; v < s.props.size(); ++v)
    if (s.props[v].size() != n) return SetupProblem{"clay.props[" + std::to_string(v) + "]", std::to_string(n) + " cells"};
  for (std::size_t c = 0; c < n; ++c) {
    const float rho = s.density[c];
    if (!(rho >= 0.0f && rho <= 1e30f))
      return SetupProblem{"clay.density[" + std::to_string(c) + "]", "a finite density ≥ 0, got " + std::to_string(rho)};
  }
  const std::vector<float>& f = s.props[kFluidity];
  for (std::size_t c = 0; c < n; ++c)
    if (!(f[c] >= 0.0f && f[c] < 1.0f))
      return SetupProblem{"clay.fluidity[" + std::to_string(c) + "]", "a fluidity in [0, 1), got " + std::to_string(f[c])};
  for (std::size_t v = 1; v < s.props.size(); ++v)
    for (std::size_t c = 0; c < n; ++c)
      if (!std::isfinite(s.props[v][c]))
        return SetupProblem{"clay.props[" + std::to_string(v) + "][" + std::to_string(c) + "]", "a finite property value"};
  if (!std::isfinite(s.initial_mass) || !std::isfinite(s.added) || !std::isfinite(s.removed))
    return SetupProblem{"clay.accounting", "finite initial mass, added and removed"};
  return std::nullopt;
}

}  // namespace vclay
