#include "common/cli_common.h"

#include <fstream>
#include <iostream>

namespace rdesign::cli {

int ExitCodeFor(const Status& status) {
  return status.ok() ? 0 : 1 + static_cast<int>(status.code());
}

Status WriteTextFile(const std::filesystem::path& path, const std::string& text) {
  std::error_code ec;
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
  const std::filesystem::path temporary = path.string() + ".tmp";
  {
    std::ofstream out(temporary, std::ios::binary);
    if (!out) return Unavailable("cannot write " + temporary.string());
    out << text;
    if (!out) return Unavailable("error writing " + temporary.string());
  }
  std::filesystem::rename(temporary, path, ec);
  if (ec) return Unavailable("cannot move the output into " + path.string() + ": " + ec.message());
  return Status::Ok();
}

Status WriteJsonFile(const std::filesystem::path& path, const nlohmann::json& value) {
  return WriteTextFile(path, value.dump(2) + "\n");
}

void PrintError(const std::string& program, const Status& status) {
  std::cerr << program << ": " << status.ToString() << std::endl;
}

}  // namespace rdesign::cli
