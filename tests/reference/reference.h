// tests/reference/reference.h — an independent reference implementation of one step of the
// layered clay model (MODEL.md §3, with the choices of docs/model.md), kept as a test oracle
// for the optimised engine (src/sim).
//
// It shares no code with src/sim: it uses only the public types and functions of
// vclay/{grid,tool,params,state}.h (GridSpec, Tool, Pose, pose_at, motion_between, coverage,
// tool_sdf, Params, and State's grid, density, channels, props, step and accounting), and the
// public Poisson solver of vclay/poisson.h for layer 2's projection (a numerical routine, not
// a rule of the model: its problem, its box and its flows are built here). Every
// stage runs over the whole grid, single-threaded, on dense full-grid arrays with plain loops:
// no block schedule, no sleeping blocks, no rest skip, no bit masks; the pseudo-distance is
// Dijkstra with a binary heap. It is slow and meant to be read.
//
// Where docs/model.md describes a rule of the optimised engine (the sub-step count from the
// block-rounded clay box, the screw velocity as δ_i, the whole-cell front, the fed-front and
// tool-cell exemptions of layer 3, the fringe, room-first pouring with the room distance, the
// dilation's blur and margin, the stopping tests), this file follows it, so the two agree up
// to summation order and to what the optimised engine's sleeping blocks hold back.
#pragma once
#include <vector>

#include "vclay/params.h"
#include "vclay/state.h"
#include "vclay/tool.h"

namespace vclay::reference {

struct Report {
  int substeps = 0;             // sub-steps the step was split into
  int conserve_iterations = 0;  // layer-2 iterations, summed over the sub-steps
  double excess_left = 0.0;     // total excess layer 2 left after the last sub-step
};

// One step of the model on the whole grid: step n = s.step moves every tool active at n from
// its pose at n to its pose at n + 1 (in sub-steps), applies the material tools, layer 1
// (pseudo-distance eq. 3/5 by Dijkstra with a binary heap, weights eq. 6, the screw
// displacement eq. 7, (1 − f), donor-cell transport), layer 3, then layer 2 (pour + dilation,
// and after four iterations the projection of the excess left),
// then layer 3 again (the surface smoothing where the step's tools work the clay, and the fog).
// Updates s.added / s.removed and increments s.step. Uses s.initial_mass + added − removed as
// the mass of layer 2's stopping test.
Report step(const Params& p, const std::vector<Tool>& tools, State& s);

}  // namespace vclay::reference
