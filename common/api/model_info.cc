#include "common/api/model_info.h"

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
  for (const auto& [key, value] : details) out[key] = value;
}

}  // namespace grace::api
