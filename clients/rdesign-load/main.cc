// rdesign-load: N concurrent clients (each its own DDS participant and client id) sending a
// mix of request files to rdesignd, closed loop or at a fixed total rate, for a number of
// requests or a time; prints one JSON object with throughput, latency percentiles, errors by
// code, and lost, duplicated and uncorrelated replies.
//
//   rdesign-load --clients 4 --requests 100 --request weighting=examples/w.request.json
//   rdesign-load --clients 16 --duration 30 --rate 50 --request placement=p.json@3 ...
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "common/service_client.h"
#include "rdesign/io/design_registry.h"
#include "rdesign/io/json_cursor.h"

namespace {

using Clock = std::chrono::steady_clock;

struct MixEntry {
  std::string kind;
  std::string path;
  double weight = 1;
  nlohmann::json request;
  nlohmann::json reference;  // first OK result (timings removed), for --verify
  bool have_reference = false;
};

struct Sample {
  double latency_ms;
  std::size_t entry;
};

// Results compared without their timings, which differ run to run.
nlohmann::json WithoutTimings(nlohmann::json value) {
  if (value.is_object()) {
    value.erase("timing_ms");
    for (auto& [key, member] : value.items()) member = WithoutTimings(member);
  } else if (value.is_array()) {
    for (auto& element : value) element = WithoutTimings(element);
  }
  return value;
}

double Percentile(std::vector<double> sorted, double p) {
  if (sorted.empty()) return 0;
  const double rank = p / 100.0 * (sorted.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(rank));
  const std::size_t hi = std::min(sorted.size() - 1, lo + 1);
  return sorted[lo] + (rank - lo) * (sorted[hi] - sorted[lo]);
}

}  // namespace

int main(int argc, char** argv) {
  if (const char* level = std::getenv("RDESIGN_LOG_LEVEL"); level != nullptr) {
    spdlog::set_level(spdlog::level::from_str(level));
    spdlog::set_pattern("%H:%M:%S.%e %v");
  }
  CLI::App app{"rdesign-load: load generator for rdesignd"};
  rdesign::client::ClientOptions client_options;
  int clients = 4;
  long requests_per_client = 0;
  double duration_s = 0;
  double rate = 0;
  int max_outstanding = 8;
  double timeout_s = 120;
  double deadline_ms = 0;
  bool verify = false;
  std::vector<std::string> mix_specs;
  std::string output;
  app.add_option("--clients", clients, "concurrent clients")->capture_default_str();
  app.add_option("--requests", requests_per_client, "requests per client (or --duration)");
  app.add_option("--duration", duration_s, "seconds to run (or --requests)");
  app.add_option("--rate", rate, "total requests per second (0: closed loop)");
  app.add_option("--max-outstanding", max_outstanding,
                 "outstanding requests per client at a fixed rate")
      ->capture_default_str();
  app.add_option("--request", mix_specs, "KIND=FILE[@WEIGHT], repeatable: the request mix")
      ->required();
  app.add_option("--timeout", timeout_s, "seconds before a request counts as lost")
      ->capture_default_str();
  app.add_option("--deadline-ms", deadline_ms, "deadline the service enforces (0: none)");
  app.add_flag("--verify", verify,
               "check every OK result equals the first one for the same request file");
  app.add_option("--domain", client_options.dds.domain, "DDS domain (env RDESIGN_DOMAIN)")
      ->each([&](const std::string&) { client_options.dds.invalid_domain_text.clear(); });
  app.add_option("--profile", client_options.dds.profile, "participant profile");
  app.add_option("--profiles-file", client_options.dds.profiles_file, "XML profiles");
  app.add_option("--instance", client_options.target_instance, "only this instance");
  std::string client_id_prefix;
  app.add_option("--client-id-prefix", client_id_prefix,
                 "client ids PREFIX-0 .. PREFIX-<clients-1> (default: each its own "
                 "<host>-<pid>-<random>); with DDS Security the certificate's CN")
      ->envname("RDESIGN_CLIENT_ID_PREFIX");
  app.add_option("--failover-timeout", client_options.failover_timeout_s,
                 "seconds to wait for a live instance")
      ->capture_default_str();
  app.add_option("--output", output, "also write the JSON report here");
  CLI11_PARSE(app, argc, argv);
  // A wrong value is refused naming its option, never replaced by a default: by the number
  // rules requests use (io::CheckNumber), then the service client's own options (domain,
  // failover timeout, deadline) as ServiceClient checks them, before any participant exists.
  {
    namespace io = rdesign::io;
    io::NumberRule at_least_one;
    at_least_one.at_least = 1;
    rdesign::client::CallOptions call_check;
    call_check.deadline_ms = deadline_ms;
    const rdesign::Status checks[] = {
        io::CheckNumber("--requests", requests_per_client, io::NumberRule::NonNegative()),
        io::CheckNumber("--duration", duration_s, io::NumberRule::NonNegative()),
        io::CheckNumber("--rate", rate, io::NumberRule::NonNegative()),  // 0: closed loop
        io::CheckNumber("--max-outstanding", max_outstanding, at_least_one),
        io::CheckNumber("--timeout", timeout_s, io::NumberRule::Positive()),
        client_options.Validate(),
        call_check.Validate()};
    for (const rdesign::Status& s : checks) {
      if (!s.ok()) {
        std::cerr << "rdesign-load: " << s.ToString() << "\n";
        return 2;
      }
    }
  }
  if ((requests_per_client > 0) == (duration_s > 0)) {
    std::cerr << "rdesign-load: give exactly one of --requests and --duration\n";
    return 2;
  }
  if (clients < 1) {
    std::cerr << "rdesign-load: --clients must be >= 1\n";
    return 2;
  }
  auto client_id = [&](int c) {
    return client_id_prefix.empty() ? std::string() : client_id_prefix + "-" + std::to_string(c);
  };
  const std::string client_id_option = "--client-id-prefix (env RDESIGN_CLIENT_ID_PREFIX)";
  if (!client_id_prefix.empty()) {
    // The longest id checked up front by the service's rule, so a bad prefix fails before any
    // participant exists.
    if (rdesign::Status s = rdesign::dds::ValidateClientId(client_id(clients - 1)); !s.ok()) {
      std::cerr << "rdesign-load: "
                << rdesign::InvalidArgument(client_id_option, s.message()).ToString() << "\n";
      return 2;
    }
  }

  std::vector<MixEntry> mix;
  for (const auto& spec : mix_specs) {
    MixEntry entry;
    const auto eq = spec.find('=');
    if (eq == std::string::npos) {
      std::cerr << "rdesign-load: --request wants KIND=FILE[@WEIGHT], got " << spec << "\n";
      return 2;
    }
    entry.kind = spec.substr(0, eq);
    entry.path = spec.substr(eq + 1);
    if (const auto at = entry.path.rfind('@'); at != std::string::npos) {
      const std::string text = entry.path.substr(at + 1);
      char* end = nullptr;
      entry.weight = std::strtod(text.c_str(), &end);
      if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(entry.weight) ||
          entry.weight <= 0) {
        std::cerr << "rdesign-load: --request " << spec
                  << ": the weight after '@' must be a finite number > 0, got '" << text << "'\n";
        return 2;
      }
      entry.path = entry.path.substr(0, at);
    }
    auto request = rdesign::io::ReadJsonFile(entry.path);
    if (!request.ok()) {
      std::cerr << "rdesign-load: " << request.status().ToString() << "\n";
      return 2;
    }
    entry.request = *request;
    // The service reads no file a request names (docs/security.md): as the rdesign CLI does, the
    // data files are read here and travel inside the request. Kinds the registry does not know
    // (the test kinds of rdesignd-scale) are sent as they are.
    if (const rdesign::io::DesignKind* kind = rdesign::io::FindDesignKind(entry.kind)) {
      auto embedded =
          rdesign::io::EmbedDataFiles(*kind, entry.request, rdesign::DataFileAccess::AnyPath());
      if (!embedded.ok()) {
        std::cerr << "rdesign-load: " << entry.path << ": " << embedded.status().ToString()
                  << "\n";
        return 2;
      }
      entry.request = *std::move(embedded);
    }
    mix.push_back(std::move(entry));
  }
  std::vector<double> weights;
  std::vector<std::string> kinds;
  for (const auto& entry : mix) {
    weights.push_back(entry.weight);
    if (std::find(kinds.begin(), kinds.end(), entry.kind) == kinds.end())
      kinds.push_back(entry.kind);
  }

  // Clients: one participant each, all discovered before the clock starts.
  std::vector<std::unique_ptr<rdesign::client::ServiceClient>> services;
  for (int c = 0; c < clients; ++c) {
    rdesign::client::ClientOptions options = client_options;
    options.kinds = kinds;
    options.client_id = client_id(c);
    auto service = rdesign::client::ServiceClient::Create(options);
    if (!service.ok()) {
      rdesign::Status status = service.status();
      if (status.field_path() == "client_id") {
        // Refused by DDS Security's grant (or the id rule): name the option.
        status = rdesign::InvalidArgument(client_id_option,
                                          "client " + std::to_string(c) + ": " + status.message());
      }
      std::cerr << "rdesign-load: " << status.ToString() << "\n";
      return 1 + static_cast<int>(status.code());
    }
    services.push_back(std::move(*service));
  }
  for (auto& service : services) {
    if (!service->WaitForInstance(
            kinds.front(), std::chrono::duration_cast<Clock::duration>(
                               std::chrono::duration<double>(client_options.failover_timeout_s)))) {
      std::cerr << "rdesign-load: UNAVAILABLE: no rdesignd instance serving " << kinds.front()
                << " on domain " << client_options.dds.domain << "\n";
      return 8;
    }
  }

  std::mutex mutex;
  std::vector<Sample> samples;
  std::map<std::string, long> errors;
  std::map<std::string, long> by_instance;
  long sent = 0, ok = 0, lost = 0, mismatched = 0, resends = 0;
  const Clock::time_point start = Clock::now();
  const Clock::time_point end = duration_s > 0
                                    ? start + std::chrono::duration_cast<Clock::duration>(
                                                  std::chrono::duration<double>(duration_s))
                                    : Clock::time_point::max();

  auto one = [&](rdesign::client::ServiceClient& service, std::mt19937& random,
                 Clock::time_point scheduled) {
    std::discrete_distribution<std::size_t> pick(weights.begin(), weights.end());
    const std::size_t index = pick(random);
    rdesign::client::CallOptions call;
    call.timeout_s = timeout_s;
    call.deadline_ms = deadline_ms;
    rdesign::client::CallResult reply = service.Call(mix[index].kind, mix[index].request, call);
    const double latency =
        std::chrono::duration<double, std::milli>(Clock::now() - scheduled).count();
    std::lock_guard<std::mutex> lock(mutex);
    ++sent;
    resends += std::max(0, reply.attempts - 1);
    const bool answered = !reply.header.instance_id().empty();
    if (!answered) {
      ++lost;
      ++errors[std::string(rdesign::StatusCodeName(reply.status.code())) + " (local)"];
      return;
    }
    ++by_instance[reply.header.instance_id()];
    samples.push_back({latency, index});
    if (!reply.status.ok()) {
      ++errors[std::string(rdesign::StatusCodeName(reply.status.code()))];
      return;
    }
    ++ok;
    if (verify) {
      nlohmann::json stripped = WithoutTimings(reply.result);
      if (!mix[index].have_reference) {
        mix[index].reference = std::move(stripped);
        mix[index].have_reference = true;
      } else if (stripped != mix[index].reference) {
        ++mismatched;
      }
    }
  };

  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c) {
    if (rate <= 0) {
      threads.emplace_back([&, c] {
        std::mt19937 random(1000 + c);
        for (long i = 0;
             (requests_per_client == 0 || i < requests_per_client) && Clock::now() < end; ++i) {
          one(*services[c], random, Clock::now());
        }
      });
    } else {
      // Fixed rate: request k of this client is due at start + k * period; latency counts
      // from the due time, so a slow service is not hidden by sending less (no coordinated
      // omission).
      const auto period = std::chrono::duration_cast<Clock::duration>(
          std::chrono::duration<double>(clients / rate));
      auto next = std::make_shared<std::atomic<long>>(0);
      for (int w = 0; w < max_outstanding; ++w) {
        threads.emplace_back([&, c, w, period, next] {
          std::mt19937 random(1000 + 97 * c + w);
          const Clock::time_point offset = start + period * c / clients;
          while (true) {
            const long k = (*next)++;
            if (requests_per_client > 0 && k >= requests_per_client) break;
            const Clock::time_point due = offset + period * k;
            if (due >= end) break;
            std::this_thread::sleep_until(due);
            one(*services[c], random, due);
          }
        });
      }
    }
  }
  for (auto& thread : threads) thread.join();
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  // Give late duplicates a moment to arrive before counting them.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  long duplicated = 0, uncorrelated = 0;
  for (const auto& service : services) {
    duplicated += static_cast<long>(service->duplicate_replies());
    uncorrelated += static_cast<long>(service->uncorrelated_replies());
  }

  std::vector<double> latencies;
  for (const auto& sample : samples) latencies.push_back(sample.latency_ms);
  std::sort(latencies.begin(), latencies.end());
  double mean = 0;
  for (double l : latencies) mean += l / std::max<std::size_t>(1, latencies.size());
  nlohmann::json report;
  report["clients"] = clients;
  report["mode"] = rate > 0 ? "fixed_rate" : "closed_loop";
  if (rate > 0) report["rate_rps"] = rate;
  report["profile"] = client_options.dds.profile;
  report["domain"] = client_options.dds.domain;
  report["requests"] = sent;
  report["ok"] = ok;
  report["errors"] = errors;
  report["lost"] = lost;
  report["duplicated"] = duplicated;
  report["uncorrelated"] = uncorrelated;
  report["resends"] = resends;
  if (verify) report["mismatched_results"] = mismatched;
  report["duration_s"] = elapsed;
  report["throughput_rps"] = elapsed > 0 ? static_cast<double>(samples.size()) / elapsed : 0.0;
  report["latency_ms"] = {{"p50", Percentile(latencies, 50)},
                          {"p90", Percentile(latencies, 90)},
                          {"p99", Percentile(latencies, 99)},
                          {"max", latencies.empty() ? 0.0 : latencies.back()},
                          {"mean", mean}};
  report["by_instance"] = by_instance;
  std::cout << report.dump(2) << std::endl;
  if (!output.empty()) {
    std::ofstream out(output);
    out << report.dump(2) << "\n";
  }
  // Process teardown of many participants is slow and irrelevant here.
  std::cout.flush();
  std::_Exit(lost == 0 && duplicated == 0 && mismatched == 0 ? 0 : 1);
}
