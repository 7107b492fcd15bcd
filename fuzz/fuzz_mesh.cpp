// libFuzzer target: the mesh importer's reading and checks (read_mesh in src/io/import.cpp,
// through assimp) on arbitrary bytes, as an OBJ, PLY, STL or GLB file by the first byte; an
// accepted small mesh is fitted into a small grid and voxelised (mesh_to_clay).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <unistd.h>

#include "vclay/import.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  static const char* kExtensions[] = {".obj", ".ply", ".stl", ".glb"};
  static const std::string dir = [] {
    const char* tmp = std::getenv("TMPDIR");
    return std::string(tmp && *tmp ? tmp : "/tmp");
  }();
  const std::string path = dir + "/vclay_fuzz_mesh_" + std::to_string(::getpid()) + kExtensions[data[0] % 4];
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return 0;
  std::fwrite(data + 1, 1, size - 1, f);
  std::fclose(f);
  vclay::Result<vclay::ImportedMesh> r = vclay::read_mesh(path);
  std::remove(path.c_str());
  if (const vclay::ImportedMesh* m = std::get_if<vclay::ImportedMesh>(&r)) {
    for (const glm::uvec3& t : m->triangles)
      if (t.x >= m->positions.size() || t.y >= m->positions.size() || t.z >= m->positions.size()) __builtin_trap();
    if (m->triangles.size() > 2000) return 0;
    vclay::ImportFit fit;
    fit.grid = 24;
    vclay::Result<vclay::FittedGrid> g = vclay::fit_grid(*m, fit);
    if (const vclay::FittedGrid* fg = std::get_if<vclay::FittedGrid>(&g)) vclay::mesh_to_clay(*m, fg->grid, fg->placement);
  } else if (std::get<vclay::InputError>(r).message.empty()) {
    __builtin_trap();  // every refusal says why
  }
  return 0;
}
