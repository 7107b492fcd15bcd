// app/say.h — the status lines on stdout that scripts and tests wait for ("vclay: ready",
// "vclay: saved PATH", …; docs/app.md).
#pragma once
#include <cstdio>
#include <string>

namespace vclay::app {

inline void say(const std::string& line) {
  std::printf("vclay: %s\n", line.c_str());
  std::fflush(stdout);
}

}  // namespace vclay::app
