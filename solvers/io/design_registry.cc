#include "rdesign/io/design_registry.h"

#include "rdesign/diagnosis/diagnosis_json.h"
#include "rdesign/placement/placement_json.h"
#include "rdesign/weighting/weighting_json.h"

namespace rdesign::io {

const std::vector<DesignKind>& DesignKinds() {
  // Each engine's JSON layer adds its entry here (see docs/architecture.md).
  static const std::vector<DesignKind> kinds = {
      weighting::WeightingDesignKind(),
      placement::PlacementDesignKind(),
      diagnosis::DiagnoseDesignKind(),
  };
  return kinds;
}

const DesignKind* FindDesignKind(std::string_view name) {
  for (const auto& kind : DesignKinds()) {
    if (kind.name == name) return &kind;
  }
  return nullptr;
}

const DesignKind* FindDesignKindOfResult(std::string_view schema) {
  for (const auto& kind : DesignKinds()) {
    if (kind.result_schema == schema) return &kind;
  }
  return nullptr;
}

namespace {
StatusOr<const DesignKind*> RequireDesignKind(std::string_view kind_name) {
  const DesignKind* kind = FindDesignKind(kind_name);
  if (kind == nullptr) {
    return InvalidArgument("$", "unknown request kind \"" + std::string(kind_name) + "\"");
  }
  return kind;
}
}  // namespace

Status ValidateDesign(std::string_view kind_name, const nlohmann::json& request) {
  RDESIGN_ASSIGN_OR_RETURN(const DesignKind* kind, RequireDesignKind(kind_name));
  return kind->validate(request);
}

Status ValidateDesign(const DesignKind& kind, const nlohmann::json& request,
                      const DataFileAccess& access) {
  if (kind.validate_with_access) return kind.validate_with_access(request, access);
  return kind.validate(request);
}

StatusOr<nlohmann::json> EmbedDataFiles(const DesignKind& kind, const nlohmann::json& request,
                                        const DataFileAccess& access) {
  if (!kind.embed_data_files) return request;
  StatusOr<nlohmann::json> embedded = kind.embed_data_files(request, access);
  if (!embedded.ok()) {
    if (Status first = ValidateDesign(kind, request, access); !first.ok()) return first;
  }
  return embedded;
}

DesignKind WithDataFileAccess(DesignKind kind, DataFileAccess access) {
  if (kind.validate_with_access) {
    kind.validate = [validate = kind.validate_with_access, access](const nlohmann::json& request) {
      return validate(request, access);
    };
    kind.validate_with_access = [validate = kind.validate_with_access, access](
                                    const nlohmann::json& request, const DataFileAccess&) {
      return validate(request, access);
    };
  }
  if (kind.run) {
    kind.run = [run = kind.run, access](const nlohmann::json& request, const RunControl& control) {
      RunControl with_access = control;
      with_access.data_files = access;
      return run(request, with_access);
    };
  }
  return kind;
}

StatusOr<nlohmann::json> RunDesign(std::string_view kind_name, const nlohmann::json& request,
                                   const RunControl& control) {
  RDESIGN_ASSIGN_OR_RETURN(const DesignKind* kind, RequireDesignKind(kind_name));
  return kind->run(request, control);
}

nlohmann::json StatusToJson(const Status& status) {
  nlohmann::json error;
  error["code"] = std::string(StatusCodeName(status.code()));
  error["message"] = status.message();
  if (!status.field_path().empty()) error["field_path"] = status.field_path();
  return nlohmann::json{{"error", error}};
}

}  // namespace rdesign::io
