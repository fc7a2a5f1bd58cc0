// Solves in helper processes: Debian's Ipopt 3.11 uses the sequential MUMPS, which keeps global
// state, so a process can run one placement solve at a time (the engine's lock). rdesignd runs
// such kinds in a pool of helper processes, one per worker, each single-threaded: the worker
// writes the request to its helper's stdin as one JSON line and reads JSON lines back
// (progress, then the result or the error). The helper is rdesignd itself started as
// `rdesignd --solve-helper KIND [--data-dir DIR]`, running the registry's engine unchanged, so
// the result equals the in-process one (doubles travel as round-trip JSON). Cancellation is
// SIGUSR1 to the helper (its RunControl's flag), the deadline travels with the request. A
// helper that dies (EOF on its stdout) is restarted and the request run once more; a second
// death is an INTERNAL error, so a killed helper costs one retried solve, never a lost reply.
#pragma once

#include <sys/types.h>

#include <condition_variable>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rdesign/core/run_control.h"
#include "rdesign/core/status.h"
#include "rdesign/io/design_registry.h"

namespace rdesign::service {

struct SolveHelperOptions {
  std::string executable;  // rdesignd's own binary (/proc/self/exe in rdesignd)
  std::string kind;        // the registry kind the helpers run
  int helpers = 1;         // processes, one per worker; >= 1
  std::string data_dir;    // passed on as --data-dir (empty: data files refused)
  Status Validate() const;
};

class SolveHelperPool {
 public:
  static StatusOr<std::unique_ptr<SolveHelperPool>> Start(SolveHelperOptions options);
  ~SolveHelperPool();  // closes the pipes (helpers exit on EOF) and reaps them
  SolveHelperPool(const SolveHelperPool&) = delete;
  SolveHelperPool& operator=(const SolveHelperPool&) = delete;

  // Runs `request` in an idle helper (waits for one); thread-safe.
  StatusOr<nlohmann::json> Run(const nlohmann::json& request, const RunControl& control);

  std::vector<pid_t> pids() const;  // the running helpers' pids
  int restarts() const;             // helpers restarted after dying

 private:
  struct Helper {
    pid_t pid = -1;
    int to_helper = -1, from_helper = -1;
    std::string pending;  // bytes read past the last line
    bool busy = false;
  };
  explicit SolveHelperPool(SolveHelperOptions options) : options_(std::move(options)) {}
  Status Spawn(Helper& helper);
  void Reap(Helper& helper);
  // One attempt; `died` is set when the helper's pipe closed before it answered.
  StatusOr<nlohmann::json> Attempt(Helper& helper, const nlohmann::json& request,
                                   const RunControl& control, bool* died);

  SolveHelperOptions options_;
  mutable std::mutex mutex_;
  std::condition_variable idle_;
  std::vector<Helper> helpers_;
  int restarts_ = 0;
};

// The helper's loop: reads request lines from stdin until EOF, runs `kind`, writes lines.
int SolveHelperMain(const io::DesignKind& kind);

}  // namespace rdesign::service
