// vclay/state.h — the clay: density and local properties on the grid (MODEL.md §1), the step
// count and the mass accounting. Nothing else: the engine (vclay/engine.h) holds the clay
// together with its scratch and schedule, and is the one mutable object of a simulation.
#pragma once
#include <cstddef>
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

struct State {
  GridSpec grid;
  std::vector<float> density;              // ρ per cell (cells())
  std::vector<Channel> channels;           // fluidity, colour, then extras
  std::vector<std::vector<float>> props;   // ν per flat component, each cells() long

  int step = 0;                 // steps completed
  double initial_mass = 0.0;    // Σρ when the run started
  double added = 0.0;           // total added by add tools since the start
  double removed = 0.0;         // total removed by remove tools since the start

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

// Whether block b (grid block index) holds any cell with ρ > 0.
bool block_holds_clay(const State& s, std::size_t b);

// Start the mass accounting from the current clay (initial_mass = Σρ, added = removed = 0).
void reset_accounting(State& s);

}  // namespace vclay
