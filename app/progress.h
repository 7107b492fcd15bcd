// app/progress.h — progress and cancellation of a long operation (import, resample, large
// paste, saving a big grid) that runs off the window's thread: the operation writes
// `fraction` (0–1) as it goes and polls `cancel`; the window draws a progress bar and sets
// `cancel` when the user presses Cancel. Both sides may touch it from any thread.
#pragma once
#include <atomic>
#include <functional>

namespace vclay::app {

struct Progress {
  std::atomic<float> fraction{0.0f};  // 0–1; negative: unknown (an indeterminate bar)
  std::atomic<bool> cancel{false};    // set by the window; the operation stops at its next check
  // Called by set() on the operation's thread (tests use it to cancel at a given point).
  std::function<void(Progress&)> on_set;

  void set(float f) {
    fraction.store(f, std::memory_order_relaxed);
    if (on_set) on_set(*this);
  }
  bool cancelled() const { return cancel.load(std::memory_order_relaxed); }
};

}  // namespace vclay::app
