// physical_suite generate --seed S --cases N --dir D
// physical_suite score --dir D [--report-only]
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "generator.h"
#include "scorer.h"

namespace {

int Usage() {
  std::fprintf(stderr,
               "usage: physical_suite generate --seed S --cases N --dir D\n"
               "       physical_suite score --dir D [--report-only]\n");
  return 2;
}

bool ParseUnsigned(const char* option, const char* text, unsigned long long max, unsigned long long* out) {
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(text, &end, 10);
  if (errno != 0 || end == text || *end != '\0' || text[0] == '-' || v > max) {
    std::fprintf(stderr, "%s: expected an integer in [0, %llu] (got '%s')\n", option, max, text);
    return false;
  }
  *out = v;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return Usage();
  const std::string command = argv[1];
  physical_suite::GenerateOptions generate;
  physical_suite::ScoreOptions score;
  for (int i = 2; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    unsigned long long v = 0;
    if (arg == "--seed" && has_value && command == "generate") {
      if (!ParseUnsigned("--seed", argv[++i], ~0ull, &v)) return 2;
      generate.seed = v;
    } else if (arg == "--cases" && has_value && command == "generate") {
      if (!ParseUnsigned("--cases", argv[++i], 999, &v)) return 2;
      if (v < 1) {
        std::fprintf(stderr, "--cases: must be >= 1 (got 0)\n");
        return 2;
      }
      generate.cases = static_cast<int>(v);
    } else if (arg == "--dir" && has_value) {
      generate.dir = score.dir = argv[++i];
    } else if (arg == "--report-only" && command == "score") {
      score.report_only = true;
    } else {
      std::fprintf(stderr, "%s: unknown or incomplete option '%s'\n", command.c_str(), arg.c_str());
      return Usage();
    }
  }
  if (generate.dir.empty()) {
    std::fprintf(stderr, "--dir: required\n");
    return Usage();
  }
  if (command == "generate") return physical_suite::Generate(generate);
  if (command == "score") return physical_suite::Score(score);
  return Usage();
}
