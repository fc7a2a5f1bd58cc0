// The one table of design request kinds. The CLI's --local path and the service both run a
// request through RunDesign(), so they share the same validation and the same engines; they
// differ only in transport. Artefacts (plots, exports) are made from the request and the
// *result JSON*, so a remote client can make them from a reply exactly as --local does.
#pragma once

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "rdesign/core/run_control.h"
#include "rdesign/core/status.h"

namespace rdesign::io {

struct DesignKind {
  // Subcommand and IDL name: "weighting", "placement", "diagnose".
  std::string name;
  // One-line description for --help.
  std::string summary;
  // Validates the request only (the same parse that `run` starts with), cheap enough for the
  // service to reject a bad request before it takes a queue slot, and for the fuzzer.
  std::function<Status(const nlohmann::json& request)> validate;
  // Validates the request (errors carry its JSON path) and runs the engine. Data files the
  // request names are read under `RunControl::data_files`.
  std::function<StatusOr<nlohmann::json>(const nlohmann::json& request, const RunControl&)> run;
  // Optional, for kinds whose requests may name data files: `validate` with those files read
  // under the caller's policy (a service's), as `run` reads them. Empty: `validate` is used.
  std::function<Status(const nlohmann::json& request, const DataFileAccess& access)>
      validate_with_access;
  // Optional: the request with the bytes of every data file it names embedded (read under
  // `access` by the reader `run` uses, errors at the same JSON paths), so that a remote client
  // sends the data and the service reads no file. Empty: the kind names no files.
  std::function<StatusOr<nlohmann::json>(const nlohmann::json& request,
                                         const DataFileAccess& access)>
      embed_data_files;
  // The result's "schema" (how a result file says which kind made it).
  std::string result_schema;
  // JSON pointers into the result of the figures a batch or sweep reports per job (beside the
  // summary), in the order shown.
  std::vector<std::string> key_figures;
  // Writes plots and exports for a finished result into `directory`, file names starting with
  // `stem`; returns the files written.
  std::function<StatusOr<std::vector<std::filesystem::path>>(
      const nlohmann::json& request, const nlohmann::json& result,
      const std::filesystem::path& directory, const std::string& stem)>
      write_artifacts;
};

// All kinds, in a fixed order.
const std::vector<DesignKind>& DesignKinds();
// nullptr for an unknown name.
const DesignKind* FindDesignKind(std::string_view name);
// The kind whose results carry `schema`; nullptr for none.
const DesignKind* FindDesignKindOfResult(std::string_view schema);

// Validates `request` as `kind_name` without running it (data files: DataFileAccess::AnyPath).
Status ValidateDesign(std::string_view kind_name, const nlohmann::json& request);
// Validates `request` as `kind` with its data files read under `access` (the service's path).
Status ValidateDesign(const DesignKind& kind, const nlohmann::json& request,
                      const DataFileAccess& access);

// `request` as a client sends it to a service, which reads no file: the bytes of every data
// file it names embedded (kind.embed_data_files, files read under `access`). When that fails,
// the error the kind's validation reports first is returned (the one --local reports: a request
// can be wrong before its files are read). A kind that names no files: `request` as it is.
StatusOr<nlohmann::json> EmbedDataFiles(const DesignKind& kind, const nlohmann::json& request,
                                        const DataFileAccess& access);

// `kind` with its `validate` and `run` reading data files under `access`, whatever their caller
// passes: how a service imposes its policy (rdesignd's --data-dir) on the one validation.
DesignKind WithDataFileAccess(DesignKind kind, DataFileAccess access);

// Runs `request` as `kind_name`: INVALID_ARGUMENT at "$" for an unknown kind.
StatusOr<nlohmann::json> RunDesign(std::string_view kind_name, const nlohmann::json& request,
                                   const RunControl& control);

// The error body that every surface writes for a failed request.
nlohmann::json StatusToJson(const Status& status);

}  // namespace rdesign::io
