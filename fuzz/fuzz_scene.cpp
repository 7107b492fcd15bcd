// libFuzzer target: the scene parser (src/io/scene.cpp) on arbitrary bytes, and the state a
// small accepted scene builds (its clay shapes blended into the grid).
#include <cstddef>
#include <cstdint>
#include <string>

#include "vclay/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  vclay::Result<vclay::Scene> r = vclay::parse_scene(text, "fuzz.json");
  if (const vclay::Scene* scene = std::get_if<vclay::Scene>(&r)) {
    // blending is linear in the cells: only small grids, so each input stays fast
    const glm::ivec3 n = scene->grid.size;
    if (std::int64_t(n.x) * n.y * n.z <= 32 * 32 * 32) vclay::build_state(*scene);
  } else {
    const vclay::InputError& e = std::get<vclay::InputError>(r);
    if (e.message.empty()) __builtin_trap();  // every refusal says why
  }
  return 0;
}
