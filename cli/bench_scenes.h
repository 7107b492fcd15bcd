// `vclay bench` over the standard scenes (cli/bench_scenes.cpp).
#pragma once
#include <string>

#include "commands.h"

namespace vclay::cli {

struct SceneBenchOptions {
  std::string dir;         // where the scenes are (default: the source tree's bench/scenes)
  std::string scene;       // one scene by name; empty: every scene of the directory
  std::string json_path;   // --json FILE
  std::string child;       // internal: run `scene` here and write its result to this file
  int frames = 0;          // measured frames per scene; 0: the rest of the scene's steps
  int warmup = 3;          // frames run before measuring
  double budget_s = 40.0;  // measuring stops once the measured frames took this long (0: no limit)
  int settle_limit = 60;   // steps allowed for the initial clay to come to rest
  int threads = 0;         // 0: all cores
  bool reference = false;  // also time the reference engine (State::reference) on each scene
  bool child_reference = false;  // internal: this child runs the reference engine
};

int bench_scenes(const SceneBenchOptions& o);

}  // namespace vclay::cli
