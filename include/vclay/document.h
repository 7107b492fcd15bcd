// vclay/document.h — the clay as an OpenVDB file (.vdb): float grids `density` and
// `fluidity`, a Vec3f grid `colour`, one grid per extra channel, one active voxel per cell
// with ρ > 0, a transform mapping index (i,j,k) to the cell centre, and file metadata
// `vclay_step` (int), `vclay_cell` (float), `vclay_cell_exact` (double), `vclay_grid_size`
// (Vec3i), `vclay_initial_mass`, `vclay_added`, `vclay_removed` (double) and
// `vclay_extra_channels` (string: a JSON list of {"name", "components"}); optionally
// `vclay_scene` (string: the scene's grid, params, channels and tools in scene-format JSON,
// no clay), `vclay_import_scale` (float: world units per mesh unit of an import) and, with
// `vclay_scene`, `vclay_at_rest` (string: the clay was at rest; a digest of clay and setup).
// Layout in full: docs/scene-format.md, "Documents".
#pragma once
#include <optional>
#include <string>
#include <vector>
#include "vclay/params.h"
#include "vclay/scene.h"
#include "vclay/state.h"

namespace vclay {

// What a document keeps besides the clay, so that a piece reopens where it was.
struct DocumentExtras {
  std::optional<Params> params;        // the scene's parameters; set ⇔ the file has `vclay_scene`
  std::vector<Tool> tools;             // the scene's tools (only with params)
  std::optional<float> import_scale;   // `vclay_import_scale`: world units per mesh unit
  // The clay is at rest under these params and tools (Engine::at_rest()): saved with params,
  // as `vclay_at_rest`, so the document reopens at rest.
  bool at_rest = false;
};

struct Document {
  State state;
  DocumentExtras extras;
  // Saved at rest, and its clay and setup still match the digest: an Engine made from it
  // with Start::AtRest skips its first static step and wakes nothing until a tool or an edit
  // does (the same clay, bit for bit, as waking it whole).
  bool at_rest = false;
};

// Writes atomically (a temporary file beside `path`, then rename). Returns an error message
// on failure, empty on success. With extras.params, the parameters and tools are stored too
// (their property values must name channels of `s`).
std::string save_document(const State& s, const std::string& path, const DocumentExtras& extras = {});

// Reads a document written by save_document back into a state: density and the properties
// of every cell with ρ > 0 bit-exactly, the properties of empty cells at their channel's
// default, step and mass accounting as saved.
Result<State> load_document(const std::string& path);
// The same, with the parameters, tools and import scale it holds (bit-exact as saved), and
// whether it opens at rest (Document::at_rest).
Result<Document> load_document_full(const std::string& path);

// The names of the grids a channel is stored in: its name for 1 or 3 components (a float or
// a Vec3f grid), NAME_0, NAME_1, … (float grids) otherwise.
std::vector<std::string> channel_grid_names(const Channel& c);

}  // namespace vclay
