// The test binary replaces the global operator new (alloc_count.cpp) to count allocations:
// what a test that promises an allocation-free step measures.
#pragma once
#include <cstdint>

namespace vclay::test {

// Allocations through operator new (every form) since the program started, all threads.
std::int64_t allocations();

}  // namespace vclay::test
