// The stages one group of scenes goes through. Validate each scene (a bad
// one fails only itself), then one Classify and one Score call for the
// group, concurrently; then, for the uncertain scenes that came with an
// explanation, label free text (one LabelExplanation per distinct text) and
// one Correct call. Routes:
//   gate certain                        -> ROUTE_CERTAIN, LLM scores final
//   uncertain, explanation given        -> ROUTE_UNCERTAIN_CORRECTED
//   uncertain, no explanation           -> ROUTE_UNCERTAIN_NEEDS_EXPLANATION
// Every backend call carries the group's deadline. A backend that rejects a
// group with INVALID_ARGUMENT is asked again scene by scene, so the error
// lands on the scene that caused it.
#pragma once

#include <functional>
#include <vector>

#include "services/orchestrator/assess_item.h"
#include "services/orchestrator/backend_call.h"

namespace grace::services::orchestrator {

class Assessor;

// Starts the group's assessment; done runs once, from some thread, when
// every item has its answer (and its route counted).
void AssessGroup(Assessor* assessor, std::vector<AssessItem*> items, const CallScope& scope, std::function<void()> done);

}  // namespace grace::services::orchestrator
