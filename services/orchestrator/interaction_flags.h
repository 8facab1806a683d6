// The orchestrator's flags for questions and the preference memory, each
// with its GRACE_* environment fallback.
#pragma once

#include <CLI/CLI.hpp>

#include "services/orchestrator/interaction.h"

namespace grace::services::orchestrator {

void AddInteractionFlags(CLI::App& app, InteractionOptions& options);

}  // namespace grace::services::orchestrator
