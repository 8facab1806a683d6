// Explain: the explanations the autoencoder generates for human scores of a
// scene (the c1 path), through the orchestrator's one backend call path.
#pragma once

#include <functional>

#include "common/core/status.h"
#include "grace/v1/orchestrator.pb.h"
#include "services/orchestrator/backend_call.h"
#include "services/orchestrator/backends.h"

namespace grace::services::orchestrator {

// Checks the scene and its human scores (one per action of the scene; the
// messages name "scene..." and "human_scores[i]..."), asks the autoencoder,
// and writes its explanations to *response. done runs once, with the
// request's or the backend's failure or OK; request and response must live
// until then.
void ExplainScores(Backends& backends, const grace::v1::ExplainScoresRequest& request, const CallScope& scope,
                   grace::v1::ExplainScoresResponse* response, std::function<void(Status)> done);

}  // namespace grace::services::orchestrator
