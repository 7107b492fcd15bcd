// Internal: the stages of one sub-step, in pipeline order (see step.cpp and
// docs/architecture.md for what each reads and writes).
#pragma once
#include <cstdint>
#include "sim/workspace.h"

namespace vclay {

// substep.cpp — how many sub-steps step n needs so that no tool point or clay a grabbing
// tool displaces moves more than max_motion in one (MODEL.md §3.0); at most max_substeps,
// *capped when that is fewer than needed. Reads tool poses, occupied blocks.
int substep_count(const Params& p, const std::vector<Tool>& tools, const State& s, const Workspace& w, int n, bool* capped);

// substep.cpp — the blocks around the sub-step's tools (start and end poses) that wake:
// writes w.tool_region, w.placed_before.
void set_tool_region(const State& s, const SubStep& sub, Workspace& w);

// material_tools.cpp — add, remove, paint (MODEL.md §2). Reads tool end poses; writes ρ, ν,
// State::added/removed. Returns whether any cell changed.
bool apply_material_tools(const Params& p, const SubStep& sub, State& s, Workspace& w);

// conserve.cpp — capacity field: cover (max deform coverage) and phi at the end pose.
void update_tool_fields(const Params& p, const SubStep& sub, State& s, Workspace& w);

// pseudo_distance.cpp — layer 1, eq. 3/5: per grabbing tool, distances over the clay from its
// cells at the start pose; d_ij between tools. Reads ρ, f; writes dist, dist_between, owners.
void pseudo_distances(const Params& p, const SubStep& sub, State& s, Workspace& w);

// deform.cpp — layer 1, eq. 6/7 and (1 − f): the displacement δ of every reached clay cell.
void displacement_field(const Params& p, const SubStep& sub, State& s, Workspace& w);

// transport.cpp — layer 1: donor-cell, mass-conserving transport of ρ and ρν by δ.
// Writes ρ, ν and `fed` (cells whose inflow exceeded their outflow). Returns whether any changed.
bool transport(const Params& p, State& s, Workspace& w);

// tension.cpp — layer 3: clay of cells with ρ < ½ moves to denser neighbours.
bool surface_tension(const Params& p, State& s, Workspace& w, bool exempt_fed);

// conserve.cpp — layer 2's way out: w.room_dist over the active blocks, the 6-connected
// breadth-first distance (cells) from the cells with room, through cells with capacity left.
void room_distance(const Params& p, State& s, Workspace& w);

// conserve.cpp — layer 2: pour excess out of tools and full cells, draw dilation void outward.
// givers / drawers: the cells that poured excess / drew void, summed over the iterations.
struct ConserveResult {
  int iterations = 0;
  double excess_left = 0.0;
  bool changed = false;
  std::int64_t givers = 0, drawers = 0;
};
ConserveResult conserve_volume(const Params& p, State& s, Workspace& w);

}  // namespace vclay
