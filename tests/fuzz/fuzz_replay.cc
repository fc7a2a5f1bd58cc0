// fuzz_replay json|idl PATH...: runs every file (directories: every file inside) through one
// fuzz target, the way libFuzzer replays a corpus, for builds without libFuzzer (g++). Exits 0
// when every input was handled (a broken invariant aborts the process).
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz_targets.h"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::cerr << "usage: fuzz_replay json|idl PATH...\n";
    return 2;
  }
  const std::string target = argv[1];
  if (target != "json" && target != "idl") return 2;
  size_t count = 0;
  auto run = [&](const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                  std::istreambuf_iterator<char>());
    const auto* data = reinterpret_cast<const uint8_t*>(bytes.data());
    if (target == "json")
      rdesign::fuzz::FuzzJsonRequest(data, bytes.size());
    else
      rdesign::fuzz::FuzzIdlRequest(data, bytes.size());
    ++count;
  };
  for (int i = 2; i < argc; ++i) {
    const std::filesystem::path path = argv[i];
    if (std::filesystem::is_directory(path)) {
      for (const auto& entry : std::filesystem::recursive_directory_iterator(path)) {
        if (entry.is_regular_file()) run(entry.path());
      }
    } else {
      run(path);
    }
  }
  std::cout << "fuzz_replay: " << count << " " << target << " inputs handled\n";
  return count > 0 ? 0 : 1;
}
