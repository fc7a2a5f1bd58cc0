// What a long computation polls: cancellation, a deadline and a progress sink.
//
// Engines take a `const RunControl&` and call `Check()` at natural break points (per Monte Carlo
// batch, per Ipopt iteration, per simulation chunk). The service fills it from the request's
// deadline and cancel messages; the CLI from Ctrl-C and a progress bar.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <string>
#include <string_view>
#include <utility>

#include "rdesign/core/status.h"

namespace rdesign {

// Which files a request's data references (`{"file": PATH}`, diagnose's measured data) may make
// the engine read. The caller decides, never the request: the CLI's --local path reads what its
// user can read; a service refuses file references unless it was given a data directory.
struct DataFileAccess {
  enum class Mode {
    // Any path, relative ones against the working directory (the CLI, in-process callers).
    kAnyPath,
    // None: the request must carry its data (a service without a data directory).
    kRefuse,
    // Only paths that resolve (realpath, after symlinks) inside `directory`; relative paths are
    // taken relative to it.
    kInsideDirectory,
  };
  // Default kAnyPath: in-process callers keep reading files as before; a service sets its own.
  Mode mode = Mode::kAnyPath;
  // The data directory of kInsideDirectory; unused otherwise.
  std::string directory;

  static DataFileAccess AnyPath() { return {}; }
  static DataFileAccess Refuse() { return {Mode::kRefuse, {}}; }
  static DataFileAccess InsideDirectory(std::string dir) {
    return {Mode::kInsideDirectory, std::move(dir)};
  }
};

struct RunControl {
  using Clock = std::chrono::steady_clock;

  // Set by another thread to ask the computation to stop; nullptr: never cancelled.
  const std::atomic<bool>* cancel_flag = nullptr;
  // Time after which Check() reports DEADLINE_EXCEEDED; max(): no deadline.
  Clock::time_point deadline = Clock::time_point::max();
  // Called with a fraction in [0, 1] of the current stage and the stage's name; may be empty.
  std::function<void(double fraction, std::string_view stage)> progress;
  // Which data files the request may make the engine read (see DataFileAccess).
  DataFileAccess data_files;

  // OK, or CANCELLED / DEADLINE_EXCEEDED naming `where`.
  Status Check(std::string_view where) const {
    if (cancel_flag != nullptr && cancel_flag->load(std::memory_order_relaxed)) {
      return Cancelled(std::string("cancelled during ") + std::string(where));
    }
    if (deadline != Clock::time_point::max() && Clock::now() > deadline) {
      return DeadlineExceeded(std::string("deadline passed during ") + std::string(where));
    }
    return Status::Ok();
  }
  void Report(double fraction, std::string_view stage) const {
    if (progress) progress(fraction, stage);
  }
};

}  // namespace rdesign
