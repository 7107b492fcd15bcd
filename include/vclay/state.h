// vclay/state.h — the clay: density and local properties on the grid (MODEL.md §1), plus the
// bookkeeping every step updates. This is the one mutable object of the engine.
#pragma once
#include <cstdint>
#include <string>
#include <vector>
#include "vclay/grid.h"
#include "vclay/tool.h"

namespace vclay {

// A named property channel carried by the clay (MODEL.md §4): `components` floats per cell,
// starting at flat component `first` of State::props.
struct Channel {
  std::string name;
  int components = 1;
  std::vector<float> default_value;  // one per component
  int first = 0;
};

// Flat component indices of the two built-in channels.
inline constexpr int kFluidity = 0;  // fluidity f ∈ [0,1] (proportion of water)
inline constexpr int kColour = 1;    // colour r, g, b ∈ [0,1] at kColour + 0..2

// Timings of the last step, milliseconds, per stage (summed over its sub-steps).
struct StageTimes {
  double materials = 0, pseudo_distance = 0, transport = 0, tension = 0, conserve = 0, total = 0;
};

struct StepReport {
  int substeps = 0;
  int conserve_iterations = 0;  // layer-2 iterations over all sub-steps
  double excess_left = 0.0;     // total excess layer 2 left for the next step
  bool at_rest = false;         // the step was skipped: nothing could change
  int active_blocks = 0;        // the most blocks awake at once (layer 2's, per sub-step)
  // layer 2's work: the cells that poured excess (givers) and that drew void (drawers),
  // summed over its iterations and the sub-steps. Each costs a visit of 26 neighbours in the
  // plan and in the gather.
  std::int64_t conserve_givers = 0, conserve_drawers = 0;
  StageTimes ms;
};

// Scratch memory of the step (sub-step tool data, pseudo-distances, next-state buffers).
// Owned by the state so that step() allocates nothing after warm-up; never copied.
struct Workspace;
struct WorkspaceHandle {
  WorkspaceHandle();
  ~WorkspaceHandle();
  WorkspaceHandle(const WorkspaceHandle&);             // a copy starts with empty scratch
  WorkspaceHandle& operator=(const WorkspaceHandle&);
  WorkspaceHandle(WorkspaceHandle&&) noexcept;
  WorkspaceHandle& operator=(WorkspaceHandle&&) noexcept;
  Workspace* get() const { return p; }
  Workspace& ensure();
  bool stale = true;  // the clay changed outside step(): every block holding clay must wake
  std::vector<std::uint32_t> woken;  // blocks changed outside step(): they wake for the next step
 private:
  Workspace* p = nullptr;
};

struct State {
  GridSpec grid;
  std::vector<float> density;              // ρ per cell (cells())
  std::vector<Channel> channels;           // fluidity, colour, then extras
  std::vector<std::vector<float>> props;   // ν per flat component, each cells() long

  int step = 0;                 // steps completed
  double initial_mass = 0.0;    // Σρ when the run started
  double added = 0.0;           // total added by add tools since the start
  double removed = 0.0;         // total removed by remove tools since the start

  BlockSet occupied;            // blocks holding any cell with ρ > 0
  StepReport last;              // what the last step did
  std::vector<std::uint32_t> changed;  // blocks whose cells the last step changed, ascending
                                       // (what a surface needs to re-extract; empty at rest)

  // Internal: set when the last step changed nothing; the next step with the same deform
  // tools, none of them moving and no material tool acting, is skipped (MODEL.md §6.7).
  bool settled = false;
  std::vector<int> settled_tools;  // indices of the deform tools active in that step

  WorkspaceHandle work;

  // The reference engine (the test oracle, `vclay bench --reference`): every stage runs over
  // the whole grid — no sleeping blocks, no rest skip, no revisiting shortcuts, Dijkstra with
  // a binary heap. Same model, straightforward and slow; the optimised engine agrees with it
  // within the tolerances of docs/performance.md ("The reference").
  bool reference = false;

  int components() const { return int(props.size()); }
  const Channel* channel(const std::string& name) const;
};

// An empty state: ρ = 0 everywhere, the built-in channels at their defaults (fluidity 0,
// colour the default clay tone), plus `extra` channels.
State make_state(const GridSpec& grid, const std::vector<Channel>& extra = {});

// The default colour of clay (a terracotta tone).
inline constexpr float kClayColour[3] = {0.80f, 0.52f, 0.38f};

// Blend a shape into the clay (MODEL.md §1): each cell covered by `cov` becomes
// ρ ← cov + (1 − cov)·ρ, its properties the eq. 4 blend (weights cov and (1 − cov)·ρ_old).
// `values` lists the properties the entry sets; the others keep the cell's own.
void blend_shape(State& s, const Tool& shape_as_tool, const std::vector<PropertyValue>& values);

// Recompute State::occupied from the density. Call it after changing the clay outside
// step(): it also wakes every block for the next step.
void refresh_occupied(State& s);

// The same after changing only the cells of `blocks` (block indices) outside step(): their
// occupancy is recomputed and only they wake for the next step (with their neighbours, as
// any changed block; the blocks the last step changed stay awake too). An undo or a local
// edit thus costs the next step only the region it touched, not the whole clay.
void refresh_occupied(State& s, const std::vector<std::uint32_t>& blocks);

// Start the mass accounting from the current clay (initial_mass = Σρ, added = removed = 0).
void reset_accounting(State& s);

}  // namespace vclay
