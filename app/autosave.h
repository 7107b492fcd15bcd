// app/autosave.h — autosave in the background and recovery after a crash (docs/app.md).
//
// A session owns three files in the autosave directory, named by its process id:
//   session-PID.lock   written at start, removed at a clean exit: "this session is running";
//   autosave-PID.vdb   the latest autosave (vclay::save_document, atomic);
//   autosave-PID.json  what it is: {"pid", "source" (the document or scene it came from), "time"}.
// Every `interval` seconds a thread asks `snapshot` for a copy of the document — the clay and,
// as a save keeps them, its parameters and fixed tools (the base, the pins) — (the callback
// takes the simulation's lock only for the copy and returns nothing when nothing changed since
// the last autosave) and writes it; the window never waits for the write. A save or a clean exit
// removes the autosave. An autosave whose session is no longer running (no lock file, or a
// process id that is not a live vclay) was left by a crash: the next start offers it.
#pragma once
#include <condition_variable>
#include <cstdint>
#include <ctime>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "vclay/document.h"

namespace vclay::app {

// $XDG_STATE_HOME/vclay/autosave, else ~/.local/state/vclay/autosave ("" without a home).
std::string default_autosave_dir();

struct AutosaveInfo {
  std::string path;    // the .vdb
  std::string source;  // the document or scene the session had open ("" for the default piece)
  long pid = 0;
  std::time_t time = 0;  // when it was written
};

// Autosaves left by sessions that are not running any more, newest first.
std::vector<AutosaveInfo> find_recoverable(const std::string& dir);
// Removes an autosave and its description (after it was recovered or discarded).
void remove_autosave(const AutosaveInfo& a);
// "2026-12-12 11:52:03" in local time.
std::string format_time(std::time_t t);

class Autosaver {
 public:
  using Snapshot = std::function<std::optional<Document>()>;
  Autosaver(std::string dir, double interval_s, Snapshot snapshot, std::string source);
  ~Autosaver();
  Autosaver(const Autosaver&) = delete;
  Autosaver& operator=(const Autosaver&) = delete;

  // Creates the directory and the lock file and starts the thread. Returns an error message.
  std::string start();
  // Writes an autosave now if the snapshot has one (on the caller's thread); true if written.
  bool save_now();
  // The work was saved: remove the autosave (a later change makes a new one).
  void discard();
  // A clean exit: stop the thread, remove the autosave and the lock file.
  void finish();
  void set_source(const std::string& source);

  const std::string& path() const { return vdb_; }
  int written() const;
  std::string last_error() const;
  // Called (on the autosave thread) after each autosave with its path.
  std::function<void(const std::string&)> on_saved;

 private:
  void loop();
  void stop_thread();

  std::string dir_, vdb_, json_, lock_;
  double interval_;
  Snapshot snapshot_;
  std::string source_;
  mutable std::mutex mutex_;       // the files, the counters, the source
  std::mutex wait_mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread thread_;
  int written_ = 0;
  std::uint64_t generation_ = 0;  // bumped by discard()
  std::string error_;
};

}  // namespace vclay::app
