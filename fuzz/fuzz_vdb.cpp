// libFuzzer target: the .vdb structure check (src/io/vdb_check.cpp) on arbitrary bytes. It
// must never read outside the buffer (ASan), overflow (UBSan), allocate beyond what the
// bytes justify (-rss_limit_mb, -malloc_limit_mb) or accept a truncation of what it accepted.
#include <cstddef>
#include <cstdint>
#include <variant>

#include "io/vdb_check.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto r = vclay::check_vdb(data, size);
  if (const vclay::VdbProblem* p = std::get_if<vclay::VdbProblem>(&r)) {
    if (p->message.empty() || p->offset > size) __builtin_trap();  // a message, at a byte of the file
  } else if (size > 0) {
    // the last grid ends exactly where its end offset says: one byte less is refused
    if (!std::get<vclay::VdbSummary>(r).grids.empty() && std::holds_alternative<vclay::VdbSummary>(vclay::check_vdb(data, size - 1)))
      __builtin_trap();
  }
  return 0;
}
