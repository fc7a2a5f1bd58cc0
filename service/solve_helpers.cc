#include "solve_helpers.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <spdlog/spdlog.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstring>

extern char** environ;

namespace rdesign::service {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

// Frames on the pipes: 4-byte little-endian length, then CBOR (lossless for inf and NaN,
// which JSON text would turn into null).
bool WriteAll(int fd, const std::uint8_t* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = write(fd, data, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

bool WriteFrame(int fd, const json& message) {
  const std::vector<std::uint8_t> body = json::to_cbor(message);
  std::uint8_t header[4];
  for (int i = 0; i < 4; ++i) header[i] = static_cast<std::uint8_t>(body.size() >> (8 * i));
  return WriteAll(fd, header, 4) && WriteAll(fd, body.data(), body.size());
}

// A complete frame at the front of `buffer`, removed from it; nullopt if incomplete.
std::optional<json> TakeFrame(std::string& buffer) {
  if (buffer.size() < 4) return std::nullopt;
  std::size_t size = 0;
  for (int i = 0; i < 4; ++i) size |= static_cast<std::size_t>(static_cast<std::uint8_t>(buffer[i])) << (8 * i);
  if (buffer.size() < 4 + size) return std::nullopt;
  json message = json::from_cbor(buffer.begin() + 4, buffer.begin() + 4 + static_cast<std::ptrdiff_t>(size));
  buffer.erase(0, 4 + size);
  return message;
}

json StatusFrame(const Status& status) {
  return json{{"error", {{"code", static_cast<int>(status.code())},
                         {"message", status.message()},
                         {"field_path", status.field_path()}}}};
}

std::atomic<bool> g_helper_cancel{false};
extern "C" void OnCancelSignal(int) { g_helper_cancel.store(true); }

}  // namespace

Status SolveHelperOptions::Validate() const {
  if (executable.empty()) return InvalidArgument("executable", "must name rdesignd's binary");
  if (kind.empty()) return InvalidArgument("kind", "must name a request kind");
  if (helpers < 1) return InvalidArgument("helpers", "must be >= 1");
  return Status::Ok();
}

StatusOr<std::unique_ptr<SolveHelperPool>> SolveHelperPool::Start(SolveHelperOptions options) {
  RDESIGN_RETURN_IF_ERROR(options.Validate());
  std::unique_ptr<SolveHelperPool> pool(new SolveHelperPool(std::move(options)));
  pool->helpers_.resize(pool->options_.helpers);
  for (Helper& helper : pool->helpers_) RDESIGN_RETURN_IF_ERROR(pool->Spawn(helper));
  return pool;
}

SolveHelperPool::~SolveHelperPool() {
  std::lock_guard<std::mutex> lock(mutex_);
  for (Helper& helper : helpers_) Reap(helper);
}

Status SolveHelperPool::Spawn(Helper& helper) {
  int in[2], out[2];
  if (pipe2(in, O_CLOEXEC) != 0) return InternalError(std::string("pipe: ") + strerror(errno));
  if (pipe2(out, O_CLOEXEC) != 0) {
    close(in[0]);
    close(in[1]);
    return InternalError(std::string("pipe: ") + strerror(errno));
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, in[0], 0);
  posix_spawn_file_actions_adddup2(&actions, out[1], 1);
  // No DDS socket or journal descriptor of rdesignd outlives it in a helper.
  posix_spawn_file_actions_addclosefrom_np(&actions, 3);
  std::vector<std::string> args = {options_.executable, "--solve-helper", options_.kind};
  if (!options_.data_dir.empty()) {
    args.push_back("--data-dir");
    args.push_back(options_.data_dir);
  }
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  // glibc's allocator returns MUMPS's per-factorisation workspace to the kernel after each
  // solve and faults it in again (measured: about a third of a small design's time in brk and
  // page faults); a helper keeps it. Values the environment sets win.
  std::vector<std::string> env_strings = {"MALLOC_TOP_PAD_=67108864",
                                          "MALLOC_TRIM_THRESHOLD_=134217728"};
  std::vector<char*> envp;
  for (char** e = environ; *e != nullptr; ++e) envp.push_back(*e);
  for (std::string& extra : env_strings) {
    const std::string name = extra.substr(0, extra.find('=') + 1);
    if (std::none_of(envp.begin(), envp.end(),
                     [&](const char* e) { return std::strncmp(e, name.c_str(), name.size()) == 0; })) {
      envp.push_back(extra.data());
    }
  }
  envp.push_back(nullptr);
  pid_t pid = -1;
  const int error =
      posix_spawn(&pid, options_.executable.c_str(), &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  close(in[0]);
  close(out[1]);
  if (error != 0) {
    close(in[1]);
    close(out[0]);
    return InternalError("cannot start the " + options_.kind + " helper " + options_.executable +
                         ": " + strerror(error));
  }
  helper.pid = pid;
  helper.to_helper = in[1];
  helper.from_helper = out[0];
  helper.pending.clear();
  spdlog::info("event=solve_helper_started kind={} pid={}", options_.kind, pid);
  return Status::Ok();
}

void SolveHelperPool::Reap(Helper& helper) {
  if (helper.to_helper >= 0) close(helper.to_helper);
  if (helper.from_helper >= 0) close(helper.from_helper);
  helper.to_helper = helper.from_helper = -1;
  if (helper.pid > 0) {
    kill(helper.pid, SIGKILL);
    waitpid(helper.pid, nullptr, 0);
  }
  helper.pid = -1;
}

StatusOr<json> SolveHelperPool::Attempt(Helper& helper, const json& request,
                                        const RunControl& control, bool* died) {
  *died = false;
  double deadline_ms = -1.0;
  if (control.deadline != Clock::time_point::max()) {
    deadline_ms = std::max(
        0.0, std::chrono::duration<double, std::milli>(control.deadline - Clock::now()).count());
  }
  if (!WriteFrame(helper.to_helper, json{{"request", request}, {"deadline_ms", deadline_ms}})) {
    *died = true;
    return InternalError("the " + options_.kind + " helper did not take the request");
  }
  char chunk[65536];
  for (;;) {
    while (std::optional<json> message = TakeFrame(helper.pending)) {
      if (message->contains("progress")) {
        control.Report(message->at("progress").get<double>(),
                       message->at("stage").get<std::string>());
      } else if (message->contains("result")) {
        return std::move(message->at("result"));
      } else {
        const json& e = message->at("error");
        return Status(static_cast<StatusCode>(e.at("code").get<int>()),
                      e.at("message").get<std::string>(), e.at("field_path").get<std::string>());
      }
    }
    // Cancelling: SIGUSR1 on every tick until the answer, so one sent before the helper
    // started the request is not lost.
    if (control.cancel_flag != nullptr && control.cancel_flag->load()) kill(helper.pid, SIGUSR1);
    pollfd readable{helper.from_helper, POLLIN, 0};
    const int ready = poll(&readable, 1, 50);
    if (ready < 0 && errno == EINTR) continue;
    if (ready == 0) continue;
    const ssize_t n = read(helper.from_helper, chunk, sizeof(chunk));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      *died = true;
      return InternalError("the " + options_.kind + " helper (pid " + std::to_string(helper.pid) +
                           ") died before it answered");
    }
    helper.pending.append(chunk, static_cast<std::size_t>(n));
  }
}

StatusOr<json> SolveHelperPool::Run(const json& request, const RunControl& control) {
  Helper* helper = nullptr;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      for (Helper& h : helpers_) {
        if (!h.busy) {
          helper = &h;
          break;
        }
      }
      if (helper != nullptr) break;
      idle_.wait(lock);
    }
    helper->busy = true;
  }
  StatusOr<json> result = InternalError("not run");
  for (int attempt = 0; attempt < 2; ++attempt) {
    bool died = false;
    result = Attempt(*helper, request, control, &died);
    if (!died) break;
    spdlog::warn("event=solve_helper_died kind={} pid={} attempt={}", options_.kind, helper->pid,
                 attempt + 1);
    Reap(*helper);
    Status spawned = Spawn(*helper);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++restarts_;
    }
    if (!spawned.ok()) {
      result = spawned;
      break;
    }
    if (Status stop = control.Check(options_.kind + " (helper restarted)"); !stop.ok()) {
      result = stop;
      break;
    }
    if (attempt == 1) {
      result = InternalError("the " + options_.kind + " helper died twice on this request");
    }
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    helper->busy = false;
  }
  idle_.notify_one();
  return result;
}

std::vector<pid_t> SolveHelperPool::pids() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<pid_t> pids;
  for (const Helper& h : helpers_) pids.push_back(h.pid);
  return pids;
}

int SolveHelperPool::restarts() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return restarts_;
}

int SolveHelperMain(const io::DesignKind& kind) {
  struct sigaction action {};
  action.sa_handler = OnCancelSignal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGUSR1, &action, nullptr);
  sigset_t usr1;
  sigemptyset(&usr1);
  sigaddset(&usr1, SIGUSR1);
  pthread_sigmask(SIG_UNBLOCK, &usr1, nullptr);
  std::string pending;
  char chunk[65536];
  for (;;) {
    std::optional<json> message = TakeFrame(pending);
    if (!message) {
      const ssize_t n = read(0, chunk, sizeof(chunk));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return 0;  // rdesignd closed the pipe (or died): done
      pending.append(chunk, static_cast<std::size_t>(n));
      continue;
    }
    g_helper_cancel.store(false);
    RunControl control;
    control.cancel_flag = &g_helper_cancel;
    const double deadline_ms = message->value("deadline_ms", -1.0);
    if (deadline_ms >= 0.0) {
      control.deadline = Clock::now() + std::chrono::microseconds(
                                            static_cast<long long>(deadline_ms * 1000.0));
    }
    control.progress = [](double fraction, std::string_view stage) {
      WriteFrame(1, json{{"progress", fraction}, {"stage", std::string(stage)}});
    };
    StatusOr<json> result = InternalError("not run");
    try {
      result = kind.run(message->at("request"), control);
    } catch (const std::exception& error) {
      result = InternalError(std::string("the engine threw: ") + error.what());
    }
    const bool written = result.ok() ? WriteFrame(1, json{{"result", *result}})
                                     : WriteFrame(1, StatusFrame(result.status()));
    if (!written) return 1;
  }
}

}  // namespace rdesign::service
