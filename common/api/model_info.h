// grace.v1.ModelInfo, the answer of every service's GetModelInfo: filled
// here only, so the four services report the same fields the same way.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "grace/v1/types.pb.h"

namespace grace::api {

using ModelDetails = std::map<std::string, std::string>;

// An artifact's metadata as details: string values as they are, any other
// value as its JSON text. Metadata that is not a JSON object gives none.
ModelDetails MetadataDetails(const nlohmann::json& metadata);

// service ("gate", "llm", "autoencoder", "orchestrator"), the served model's
// id, this build's version (GRACE_VERSION), when the model was loaded, and
// details (replacing any already in *info), redacted with
// security::RedactDetails (no URL user info, query strings or directories).
void FillModelInfo(std::string_view service, std::string_view model_id, int64_t loaded_at_unix_ms,
                   const ModelDetails& details, grace::v1::ModelInfo* info);

}  // namespace grace::api
