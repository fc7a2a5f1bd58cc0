// rdesignd's main: flags, logging, signals. Runs until SIGINT/SIGTERM, then stops cleanly
// (docs/service.md). Logs are key=value lines on stderr.
#include "service_main.h"

#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <string>

#include "design_service.h"
#include "solve_helpers.h"

namespace rdesign::service {

namespace {

// `rdesignd --solve-helper KIND [--data-dir DIR]`: one helper process (solve_helpers.h).
int RunAsSolveHelper(int argc, char** argv, const std::vector<io::DesignKind>& kinds) {
  const std::string name = argc > 2 ? argv[2] : "";
  for (const io::DesignKind& kind : kinds) {
    if (kind.name != name) continue;
    const bool has_dir = argc > 4 && std::string(argv[3]) == "--data-dir";
    return SolveHelperMain(io::WithDataFileAccess(
        kind, has_dir ? DataFileAccess::InsideDirectory(argv[4]) : DataFileAccess::Refuse()));
  }
  std::cerr << "rdesignd --solve-helper: unknown kind '" << name << "'\n";
  return 2;
}

}  // namespace

int ServiceMain(int argc, char** argv, std::vector<io::DesignKind> kinds) {
  if (argc > 1 && std::string(argv[1]) == "--solve-helper") {
    return RunAsSolveHelper(argc, argv, kinds);
  }
  ServiceOptions options;
  options.dds = dds::DdsOptions::FromEnvironment();
  std::string log_level = "info";
  CLI::App app{"rdesignd: the rdesign design service (Fast DDS)"};
  app.add_option("--domain", options.dds.domain, "DDS domain id (env RDESIGN_DOMAIN)")
      ->each([&](const std::string&) { options.dds.invalid_domain_text.clear(); });
  app.add_option("--profile", options.dds.profile,
                 "participant profile: rdesign_default, rdesign_udp, rdesign_shm "
                 "(env RDESIGN_DDS_PROFILE)");
  app.add_option("--profiles-file", options.dds.profiles_file,
                 "XML profiles (env RDESIGN_DDS_PROFILES_FILE)");
  app.add_option("--instance-id", options.instance_id, "default: <hostname>-<pid>");
  app.add_option("--workers", options.workers, "worker threads")->capture_default_str();
  app.add_option("--queue,--queue-capacity", options.queue_capacity,
                 "queued requests before RESOURCE_EXHAUSTED")
      ->capture_default_str();
  app.add_option("--max-queued-per-client", options.max_queued_per_client,
                 "requests of one client queued or running before RESOURCE_EXHAUSTED "
                 "(0: max(1, queue / 4))")
      ->capture_default_str();
  app.add_option("--cache", options.cache.capacity, "replies remembered for retries (LRU)")
      ->capture_default_str();
  app.add_option("--cache-ttl-s", options.cache.ttl_s,
                 "seconds a remembered reply is served and kept (0: forever)")
      ->envname("RDESIGN_CACHE_TTL_S")
      ->capture_default_str();
  app.add_option("--state-dir", options.cache.state_dir,
                 "directory of the result journal: retries are answered from it after a "
                 "restart (default none: in memory only)")
      ->envname("RDESIGN_STATE_DIR");
  std::string journal_sync = "record";
  app.add_option("--journal-sync", journal_sync,
                 "record: fdatasync every journal record before its reply (survives power "
                 "loss); none: write only (survives the process dying)")
      ->check(CLI::IsMember({"record", "none"}))
      ->capture_default_str();
  app.add_option("--journal-compact-ratio", options.cache.compact_ratio,
                 "rewrite the journal when it holds this many times the live entries")
      ->capture_default_str();
  app.add_option("--default-deadline-ms", options.default_deadline_ms,
                 "deadline for requests that set none (0: none)");
  app.add_option("--status-period-ms", options.status_period_ms, "status/liveliness period")
      ->capture_default_str();
  app.add_option("--drain-timeout", options.drain_timeout_s,
                 "seconds running requests may finish after SIGTERM")
      ->capture_default_str();
  // Removed: a worker waited up to this long for the requester's reader to match. A reply is
  // now held at once and written on the match, so there is nothing to set; a value given is
  // refused rather than ignored.
  std::string removed_reply_match_timeout;
  CLI::Option* removed_flag =
      app.add_option("--reply-match-timeout-s", removed_reply_match_timeout,
                     "REMOVED (refused if given): replies whose requester has not matched yet are "
                     "held at once and written on the match; no worker waits");
  app.add_option("--max-held-replies", options.max_held_replies,
                 "replies held for requesters whose reader has not matched yet, over all "
                 "clients; beyond it such a reply is dropped (its retry is answered from the "
                 "cache)")
      ->capture_default_str();
  app.add_option("--max-client-routes", options.max_client_routes,
                 "clients whose reply writers (one partition each) are kept; beyond it the "
                 "least recently used route with every reply acknowledged is deleted")
      ->capture_default_str();
  app.add_option("--client-route-idle-s", options.client_route_idle_s,
                 "seconds after which an unused client route is deleted (once acknowledged)")
      ->capture_default_str();
  app.add_flag("--echo", options.echo,
               "transport floor for benchmarks: answer with the first result of each kind");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")
      ->capture_default_str();
  std::string data_dir;
  app.add_option("--data-dir", data_dir,
                 "directory whose files requests may name as data ({\"file\": PATH}, read only "
                 "if it resolves inside it); default: none, such requests are refused")
      ->check(CLI::ExistingDirectory);
  std::vector<std::string> helper_kinds = {"placement"};
  app.add_option("--helper-kinds", helper_kinds,
                 "kinds solved in helper processes, one per worker (Ipopt's sequential MUMPS "
                 "allows one solve per process); 'none': all in worker threads")
      ->delimiter(',')
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  if (removed_flag->count() > 0) {
    const Status removed = InvalidArgument(
        "--reply-match-timeout-s",
        "was removed: no worker waits for the requester to match any more (a reply is held at "
        "once and written on the match, docs/service.md); drop the flag");
    std::cerr << "rdesignd: " << removed.ToString() << "\n";
    return 1 + static_cast<int>(removed.code());
  }
  options.cache.sync = journal_sync == "none" ? JournalSync::kNone : JournalSync::kEveryRecord;

  auto logger = spdlog::stderr_logger_mt("rdesignd");
  logger->set_pattern("%Y-%m-%dT%H:%M:%S.%e level=%l %v");
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(log_level));
  spdlog::flush_on(spdlog::level::info);

  // Signals are taken synchronously by this thread; every other thread has them blocked.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  if (kinds.empty()) {
    spdlog::warn("event=no_kinds the registry has no request kinds yet");
  }
  // A request must not make this host read its files (docs/security.md): the one validation
  // of each kind reads data files under this policy.
  const DataFileAccess data_files =
      data_dir.empty() ? DataFileAccess::Refuse() : DataFileAccess::InsideDirectory(data_dir);
  for (auto& kind : kinds) kind = io::WithDataFileAccess(std::move(kind), data_files);
  spdlog::info("event=data_files {}",
               data_dir.empty() ? std::string("refused") : "inside=" + data_dir);
  // Helper processes for the kinds that need one solve per process (solve_helpers.h); they
  // are started before the DDS participant and outlive the service's workers.
  std::vector<std::shared_ptr<SolveHelperPool>> pools;
  if (!(helper_kinds.size() == 1 && helper_kinds[0] == "none")) signal(SIGPIPE, SIG_IGN);
  for (const std::string& name : helper_kinds) {
    if (name == "none") continue;
    auto kind = std::find_if(kinds.begin(), kinds.end(),
                             [&](const io::DesignKind& k) { return k.name == name; });
    if (kind == kinds.end()) {
      std::cerr << "rdesignd: --helper-kinds: unknown kind '" << name << "'\n";
      return 1 + static_cast<int>(StatusCode::kInvalidArgument);
    }
    SolveHelperOptions helper_options;
    helper_options.executable = std::filesystem::read_symlink("/proc/self/exe").string();
    helper_options.kind = name;
    helper_options.helpers = std::max(1, options.workers);
    helper_options.data_dir = data_dir;
    auto pool = SolveHelperPool::Start(helper_options);
    if (!pool.ok()) {
      spdlog::error("event=start_failed {}", pool.status().ToString());
      return 1 + static_cast<int>(pool.status().code());
    }
    std::shared_ptr<SolveHelperPool> shared = std::move(*pool);
    pools.push_back(shared);
    kind->run = [shared](const nlohmann::json& request, const RunControl& control) {
      return shared->Run(request, control);
    };
  }
  DesignService service(options, kinds);
  if (Status status = service.Start(); !status.ok()) {
    spdlog::error("event=start_failed {}", status.ToString());
    return 1 + static_cast<int>(status.code());
  }
  int signal_number = 0;
  sigwait(&signals, &signal_number);
  spdlog::info("event=signal signal={}", signal_number == SIGINT ? "SIGINT" : "SIGTERM");
  service.Stop();
  return 0;
}

}  // namespace rdesign::service
