// libFuzzer target: the recorded-input parser of vclay sculpt (event_from_json in
// app/events.cpp) on every line of arbitrary bytes; an accepted event written back by
// event_to_json parses again.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "app/sculpt.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  for (std::string line; std::getline(in, line);) {
    std::string error;
    std::optional<vclay::app::InputEvent> e = vclay::app::event_from_json(line, &error);
    if (!e) {
      if (error.empty()) __builtin_trap();  // every refusal says why
      continue;
    }
    if (!vclay::app::event_from_json(vclay::app::event_to_json(*e), &error)) __builtin_trap();
  }
  return 0;
}
