#include "app/autosave.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "app/settings.h"
#include "vclay/document.h"

namespace vclay::app {

namespace fs = std::filesystem;

std::string default_autosave_dir() {
  if (const char* x = std::getenv("XDG_STATE_HOME"); x && *x) return (fs::path(x) / "vclay" / "autosave").string();
  if (const char* h = std::getenv("HOME"); h && *h) return (fs::path(h) / ".local" / "state" / "vclay" / "autosave").string();
  return "";
}

std::string format_time(std::time_t t) {
  std::tm tm{};
  localtime_r(&t, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", &tm);
  return buf;
}

namespace {

std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A live process with this id that is a vclay (so a reused id is not taken for a session).
bool session_running(long pid) {
  if (pid <= 0) return false;
  if (pid == long(::getpid())) return true;
  if (::kill(pid_t(pid), 0) != 0 && errno != EPERM) return false;
  const fs::path cmdline = fs::path("/proc") / std::to_string(pid) / "cmdline";
  std::error_code ec;
  if (!fs::exists("/proc/self", ec)) return true;  // no /proc: trust the id
  const std::string cmd = read_all(cmdline);
  return cmd.find("vclay") != std::string::npos;
}

}  // namespace

std::vector<AutosaveInfo> find_recoverable(const std::string& dir) {
  std::vector<AutosaveInfo> found;
  std::error_code ec;
  if (dir.empty() || !fs::is_directory(dir, ec)) return found;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("autosave-", 0) != 0 || e.path().extension() != ".vdb") continue;
    const std::string id = name.substr(9, name.size() - 9 - 4);
    char* end = nullptr;
    const long pid = std::strtol(id.c_str(), &end, 10);
    if (id.empty() || *end != '\0') continue;
    const fs::path lock = fs::path(dir) / ("session-" + id + ".lock");
    if (fs::exists(lock, ec) && session_running(pid)) continue;  // another instance, still running
    AutosaveInfo a;
    a.path = e.path().string();
    a.pid = pid;
    const fs::path desc = fs::path(dir) / ("autosave-" + id + ".json");
    try {
      const nlohmann::json j = nlohmann::json::parse(read_all(desc));
      a.source = j.value("source", "");
      a.time = std::time_t(j.value("time", std::int64_t(0)));
    } catch (const std::exception&) {
    }
    if (a.time == 0) {
      const auto ft = fs::last_write_time(e.path(), ec);
      a.time = std::chrono::system_clock::to_time_t(std::chrono::file_clock::to_sys(ft));
    }
    found.push_back(a);
  }
  std::sort(found.begin(), found.end(), [](const AutosaveInfo& x, const AutosaveInfo& y) { return x.time > y.time; });
  return found;
}

void remove_autosave(const AutosaveInfo& a) {
  std::error_code ec;
  fs::path p(a.path);
  fs::remove(p, ec);
  fs::remove(p.replace_extension(".json"), ec);
  const fs::path lock = fs::path(a.path).parent_path() / ("session-" + std::to_string(a.pid) + ".lock");
  fs::remove(lock, ec);
}

Autosaver::Autosaver(std::string dir, double interval_s, Snapshot snapshot, std::string source)
    : dir_(std::move(dir)), interval_(interval_s), snapshot_(std::move(snapshot)), source_(std::move(source)) {
  const std::string id = std::to_string(::getpid());
  vdb_ = (fs::path(dir_) / ("autosave-" + id + ".vdb")).string();
  json_ = (fs::path(dir_) / ("autosave-" + id + ".json")).string();
  lock_ = (fs::path(dir_) / ("session-" + id + ".lock")).string();
}

Autosaver::~Autosaver() { stop_thread(); }

std::string Autosaver::start() {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) return dir_ + ": cannot create the autosave directory: " + ec.message();
  if (std::string e = write_file_atomic(lock_, std::to_string(::getpid()) + "\n"); !e.empty()) return e;
  thread_ = std::thread([this] { loop(); });
  return "";
}

bool Autosaver::save_now() {
  std::uint64_t generation;
  {
    std::lock_guard lock(mutex_);
    generation = generation_;
  }
  std::optional<Document> d = snapshot_();
  if (!d) return false;
  std::lock_guard lock(mutex_);
  if (generation != generation_) return false;  // saved meanwhile: this copy is not needed
  std::string e = save_document(d->state, vdb_, d->extras);
  if (e.empty()) {
    nlohmann::json j;
    j["pid"] = std::int64_t(::getpid());
    j["source"] = source_;
    j["time"] = std::int64_t(std::time(nullptr));
    e = write_file_atomic(json_, j.dump() + "\n");
  }
  if (!e.empty()) {
    error_ = e;
    return false;
  }
  ++written_;
  if (on_saved) on_saved(vdb_);
  return true;
}

void Autosaver::discard() {
  std::lock_guard lock(mutex_);
  ++generation_;
  std::error_code ec;
  fs::remove(vdb_, ec);
  fs::remove(json_, ec);
}

void Autosaver::finish() {
  stop_thread();
  discard();
  std::error_code ec;
  fs::remove(lock_, ec);
}

void Autosaver::set_source(const std::string& source) {
  std::lock_guard lock(mutex_);
  source_ = source;
}

int Autosaver::written() const {
  std::lock_guard lock(mutex_);
  return written_;
}

std::string Autosaver::last_error() const {
  std::lock_guard lock(mutex_);
  return error_;
}

void Autosaver::stop_thread() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard lock(wait_mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void Autosaver::loop() {
  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(interval_));
  auto next = std::chrono::steady_clock::now() + period;
  for (;;) {
    {
      std::unique_lock lock(wait_mutex_);
      if (cv_.wait_until(lock, next, [&] { return stop_; })) return;
    }
    save_now();
    next = std::chrono::steady_clock::now() + period;
  }
}

}  // namespace vclay::app
