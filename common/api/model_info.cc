#include "common/api/model_info.h"

#include "common/security/redaction.h"

namespace grace::api {

ModelDetails MetadataDetails(const nlohmann::json& metadata) {
  ModelDetails details;
  if (!metadata.is_object()) return details;
  for (const auto& [key, value] : metadata.items()) {
    details[key] = value.is_string() ? value.get<std::string>() : value.dump();
  }
  return details;
}

void FillModelInfo(std::string_view service, std::string_view model_id, int64_t loaded_at_unix_ms,
                   const ModelDetails& details, grace::v1::ModelInfo* info) {
  info->set_service(std::string(service));
  info->set_model_id(std::string(model_id));
  info->set_build_version(GRACE_VERSION);
  info->set_loaded_at_unix_ms(loaded_at_unix_ms);
  auto& out = *info->mutable_details();
  out.clear();
  // Every service's details pass here: URL credentials, query strings and
  // host paths never leave the process.
  ModelDetails redacted = details;
  security::RedactDetails(redacted);
  for (const auto& [key, value] : redacted) out[key] = value;
}

}  // namespace grace::api
