// grace-llm's flags, each with a GRACE_* environment fallback.
#pragma once

#include <CLI/CLI.hpp>

#include "common/llm/scorer.h"
#include "services/llm/llm_service.h"

namespace grace::services::llm {

void AddLlmFlags(CLI::App& app, grace::llm::ScorerConfig& config, LlmServiceOptions& service);

}  // namespace grace::services::llm
