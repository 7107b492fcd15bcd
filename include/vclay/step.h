// vclay/step.h — advance the clay by one step (MODEL.md §3).
#pragma once
#include <vector>
#include "vclay/params.h"
#include "vclay/state.h"
#include "vclay/tool.h"

namespace vclay {

// Step n = s.step moves every tool from its pose at time n to its pose at time n + 1, applies
// material tools, then the three layers, and increments s.step. Tools inactive at n are ignored.
// Deterministic: the result is bit-identical for any number of threads.
void step(const Params& p, const std::vector<Tool>& tools, State& s);

}  // namespace vclay
