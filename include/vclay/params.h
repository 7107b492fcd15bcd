// vclay/params.h — the model's parameters (MODEL.md §5b), each with its unit and default.
#pragma once
#include <optional>
#include <string>

namespace vclay {

struct Params {
  double max_motion = 0.5;        // cells: a sub-step moves no tool point or displaced clay further
  double rho_empty = 1e-3;        // density: below this a cell is empty
  int volume_iterations = 16;     // iterations: layer 2's budget per sub-step
  double volume_tolerance = 1e-4; // fraction of the mass: total excess below this (and…)
  double excess_tolerance = 1e-4; // density: …every cell's excess below this stops layer 2
  double tension = 1.0;           // fraction per step: τ, share of a fog cell's clay moved by layer 3
  bool projection = true;         // layer 2 first carries the excess to the surface by one Poisson solve
  double projection_margin = 1.0;   // cells: the solve's box reaches this far beyond the room nearest the deepest excess
  bool dilation = true;           // layer 2 also pours void outward (MODEL.md §3, decision)
  bool void_projection = true;    // …and carries the void to the surface by one Poisson solve after the excess
  double dilation_sigma = 1.0;    // cells: σ of the blur that orients the dilation correction
  double dilation_tolerance = 1e-3;  // density: under-full cells with a smaller deficit are left as they are
  double dilation_margin = 0.02;  // density: a neighbour is "outer" when its blurred density is lower by more
  double smoothing = 0.1;         // fraction per sub-step: λ, layer 3's surface smoothing where a sub-step
                                  // worked the clay (docs/model.md, "Layer 3"); 0: the paper's layer 3
  bool plic_transport = true;     // layer 1's transport carries a surface cell's clay as the part of it behind
                                  // a plane (PLIC; docs/model.md, "Transport by the surface's plane"); false: superbee
  int max_substeps = 256;         // sub-steps: the most one step is split into
  bool coarse_layer1 = true;      // layer 1's pseudo-distances and weights on a grid twice as coarse,
                                  // its displacement interpolated (docs/model.md, "Layer 1 on a coarse grid")
  bool incompressible = true;     // …and that displacement made divergence-free inside the clay by one Poisson
                                  // solve, so stretched clay thins instead of diluting (docs/model.md,
                                  // "Incompressible layer 1"); it runs on layer 1's coarse grid: no effect
                                  // while coarse_layer1 is false

  bool operator==(const Params&) const = default;
};

// The first problem with `p`, as "name: expected …", or nothing when every value is valid.
std::optional<std::string> validate(const Params& p);

}  // namespace vclay
