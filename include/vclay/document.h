// vclay/document.h — the clay as an OpenVDB file (.vdb): float grids `density` and
// `fluidity`, a Vec3f grid `colour`, one grid per extra channel, one active voxel per cell
// with ρ > 0, a transform mapping index (i,j,k) to the cell centre, and file metadata
// `vclay_step` (int), `vclay_cell` (float), `vclay_cell_exact` (double), `vclay_grid_size`
// (Vec3i), `vclay_initial_mass`, `vclay_added`, `vclay_removed` (double) and
// `vclay_extra_channels` (string: a JSON list of {"name", "components"}).
// Layout in full: docs/scene-format.md, "Documents".
#pragma once
#include <string>
#include <vector>
#include "vclay/scene.h"
#include "vclay/state.h"

namespace vclay {

// Writes atomically (a temporary file beside `path`, then rename). Returns an error message
// on failure, empty on success.
std::string save_document(const State& s, const std::string& path);

// Reads a document written by save_document back into a state: density and the properties
// of every cell with ρ > 0 bit-exactly, the properties of empty cells at their channel's
// default, step and mass accounting as saved.
Result<State> load_document(const std::string& path);

// The names of the grids a channel is stored in: its name for 1 or 3 components (a float or
// a Vec3f grid), NAME_0, NAME_1, … (float grids) otherwise.
std::vector<std::string> channel_grid_names(const Channel& c);

}  // namespace vclay
