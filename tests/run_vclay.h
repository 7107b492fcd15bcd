// Runs the vclay program (VCLAY_BINARY) with its output captured, for the CLI tests.
#pragma once
#include <cstdlib>
#include <string>
#include <sys/wait.h>

#include "temp_dir.h"

namespace vclay::test {

struct Outcome {
  int status;
  std::string out, err;
};

// Runs `vclay ARGS` with stdout and stderr captured in files of `dir`.
inline Outcome vclay(const TempDir& dir, const std::string& args) {
  const std::string cmd = std::string("'") + VCLAY_BINARY + "' " + args + " >'" + (dir / "stdout.txt") + "' 2>'" + (dir / "stderr.txt") + "'";
  const int rc = std::system(cmd.c_str());
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, read_text(dir / "stdout.txt"), read_text(dir / "stderr.txt")};
}

}  // namespace vclay::test
