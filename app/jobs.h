// app/jobs.h — one long operation at a time off the window's thread (saving a big grid,
// exporting, importing a mesh): the window starts it, draws its Progress each frame (a bar
// and Cancel) and collects its result message when it is done, never waiting for it.
#pragma once
#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <utility>

#include "app/progress.h"

namespace vclay::app {

class BackgroundJob {
 public:
  // `work` runs on its own thread; it returns an error message ("" on success).
  using Work = std::function<std::string(Progress&)>;
  ~BackgroundJob() { wait(); }

  // False (nothing started) while another job runs.
  bool start(std::string label, bool cancellable, Work work) {
    if (running()) return false;
    wait();
    label_ = std::move(label);
    cancellable_ = cancellable;
    progress_ = std::make_unique<Progress>();
    progress_->set(-1.0f);
    done_ = false;
    result_.reset();
    thread_ = std::thread([this, w = std::move(work)] {
      std::string r = w(*progress_);
      result_ = std::move(r);
      done_.store(true, std::memory_order_release);
    });
    return true;
  }
  bool running() const { return thread_.joinable() && !done_.load(std::memory_order_acquire); }
  // The finished job's result, once (nothing while it runs or when none finished).
  std::optional<std::string> take_result() {
    if (!done_.load(std::memory_order_acquire)) return std::nullopt;
    if (thread_.joinable()) thread_.join();
    return std::exchange(result_, std::nullopt);
  }
  // Blocks until the job (if any) has finished; its result stays for take_result.
  void wait() {
    if (thread_.joinable()) thread_.join();
  }
  const std::string& label() const { return label_; }
  bool cancellable() const { return cancellable_; }
  Progress* progress() { return progress_.get(); }

 private:
  std::string label_;
  bool cancellable_ = false;
  std::unique_ptr<Progress> progress_;
  std::atomic<bool> done_{false};
  std::optional<std::string> result_;
  std::thread thread_;
};

}  // namespace vclay::app
