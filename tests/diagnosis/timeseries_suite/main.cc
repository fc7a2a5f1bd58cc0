// timeseries_suite generate --seed S --cases N --dir D   (N a multiple of the 5 labels)
// timeseries_suite score --dir D [--report-only]           (--report-only: exit 0 regardless)
#include <cstdlib>
#include <iostream>
#include <string>

#include "suite.h"

int main(int argc, char** argv) {
  const auto usage = [] {
    std::cerr << "usage: timeseries_suite generate --seed S --cases N --dir D  (N: a multiple of 5)\n"
                 "       timeseries_suite score --dir D [--report-only]\n";
    return 2;
  };
  if (argc < 2) return usage();
  const std::string command = argv[1];
  timeseries_suite::GenerateOptions options;
  bool report_only = false;
  for (int i = 2; i < argc; i += 2) {
    const std::string arg = argv[i];
    if (arg == "--report-only" && command == "score") {
      report_only = true;
      --i;
      continue;
    }
    if (i + 1 >= argc) return usage();
    const std::string value = argv[i + 1];
    char* end = nullptr;
    const unsigned long long v = std::strtoull(value.c_str(), &end, 10);
    const bool number = !value.empty() && *end == '\0';
    if (arg == "--dir") {
      options.dir = value;
    } else if (arg == "--seed" && number) {
      options.seed = v;
    } else if (arg == "--cases" && number && v >= 5 && v <= 500 && v % 5 == 0) {
      options.cases_per_label = static_cast<int>(v / 5);
    } else {
      std::cerr << "bad argument " << arg << " " << value << "\n";
      return usage();
    }
  }
  if (options.dir.empty()) return usage();
  if (command == "generate") return timeseries_suite::Generate(options);
  if (command == "score") {
    const int status = timeseries_suite::Score(options.dir);
    return report_only && status == 1 ? 0 : status;
  }
  return usage();
}
