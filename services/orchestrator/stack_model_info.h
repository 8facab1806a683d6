// GetModelInfo of the orchestrator: its own build and start time, and what
// each backend serves, through the orchestrator's one backend call path.
#pragma once

#include <cstdint>
#include <functional>

#include "grace/v1/types.pb.h"
#include "services/orchestrator/backend_call.h"
#include "services/orchestrator/backends.h"

namespace grace::services::orchestrator {

// Asks the three backends concurrently (within deadline, at most 2 s) and
// fills *response: model_id "gate=<id>;llm=<id>;autoencoder=<id>" ("?" for a
// backend that did not answer), details <backend>_target and either
// <backend>_model_id and <backend>_build_version or <backend>_error (a
// backend that does not answer does not fail the call). done runs once,
// when all three have answered or failed; response must live until then.
void CollectModelInfo(Backends& backends, Deadline deadline, int64_t started_at_unix_ms,
                      grace::v1::ModelInfo* response, std::function<void()> done);

}  // namespace grace::services::orchestrator
