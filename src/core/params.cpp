// Parameter validation: once, at the edge; the step trusts the values afterwards.
#include "vclay/params.h"

#include <cmath>

namespace vclay {

std::optional<std::string> validate(const Params& p) {
  auto finite = [](double v) { return std::isfinite(v); };
  if (!finite(p.max_motion) || p.max_motion <= 0.0 || p.max_motion > 1.0)
    return "max_motion: expected a number of cells in (0, 1]";
  if (!finite(p.rho_empty) || p.rho_empty <= 0.0 || p.rho_empty >= 0.5)
    return "rho_empty: expected a density in (0, 0.5)";
  if (p.volume_iterations < 1 || p.volume_iterations > 10000)
    return "volume_iterations: expected an integer in [1, 10000]";
  if (!finite(p.volume_tolerance) || p.volume_tolerance <= 0.0 || p.volume_tolerance >= 1.0)
    return "volume_tolerance: expected a fraction in (0, 1)";
  if (!finite(p.excess_tolerance) || p.excess_tolerance <= 0.0 || p.excess_tolerance >= 1.0)
    return "excess_tolerance: expected a density in (0, 1)";
  if (!finite(p.tension) || p.tension < 0.0 || p.tension > 1.0)
    return "tension: expected a fraction in [0, 1]";
  if (!finite(p.projection_margin) || p.projection_margin < 1.0 || p.projection_margin > 256.0)
    return "projection_margin: expected a number of cells in [1, 256]";
  if (!finite(p.dilation_sigma) || p.dilation_sigma <= 0.0 || p.dilation_sigma > 4.0)
    return "dilation_sigma: expected a number of cells in (0, 4]";
  if (!finite(p.dilation_tolerance) || p.dilation_tolerance <= 0.0 || p.dilation_tolerance >= 0.5)
    return "dilation_tolerance: expected a density in (0, 0.5)";
  if (!finite(p.dilation_margin) || p.dilation_margin < 0.0 || p.dilation_margin >= 1.0)
    return "dilation_margin: expected a density in [0, 1)";
  if (!finite(p.smoothing) || p.smoothing < 0.0 || p.smoothing > 0.25)
    return "smoothing: expected a fraction in [0, 0.25]";
  if (p.max_substeps < 1 || p.max_substeps > 4096)
    return "max_substeps: expected an integer in [1, 4096]";
  return std::nullopt;
}

}  // namespace vclay
