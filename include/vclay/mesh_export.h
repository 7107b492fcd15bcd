// vclay/mesh_export.h — writing a surface mesh (surface.h) to the files other programs read:
// binary PLY, OBJ, binary STL and glTF binary (.glb). Positions are in world units; colours
// are written as 8-bit (PLY) or float (OBJ, glTF) r, g, b. Every write is atomic (a temporary
// file beside the target, then rename): a failed write leaves no partial file.
// Layouts in full: docs/surface.md, "Files".
#pragma once
#include <optional>
#include <string>

#include "vclay/surface.h"

namespace vclay {

enum class MeshFormat {
  Ply,  // binary little-endian: x y z nx ny nz (float), red green blue (uchar); faces as int lists
  Obj,  // text: `v x y z r g b`, `vn nx ny nz`, `f a//a b//b c//c`
  Stl,  // binary: one record per triangle (face normal, three corners), no shared vertices, no colour
  Glb,  // glTF 2.0 binary: one triangle primitive with POSITION, NORMAL, COLOR_0 (float vec3), uint32 indices
};

// The format named by a file's extension (.ply, .obj, .stl, .glb; any case), or nothing.
std::optional<MeshFormat> mesh_format_of(const std::string& path);

// Writes `m` to `path` in `format`. Returns an error message on failure, empty on success.
std::string write_mesh(const SurfaceMesh& m, const std::string& path, MeshFormat format);

}  // namespace vclay
