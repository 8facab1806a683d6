// The API's score lists (`repeated ActionScore`, and the LLM's
// `repeated ActionLlmScore`) <-> core::SlotScores. Client input is read
// strictly (every slot once, scores in 1..5, messages naming the field); a
// backend's answer is read as it comes and its gaps are named by the caller.
#pragma once

#include <span>
#include <string_view>
#include <vector>

#include <google/protobuf/repeated_field.h>

#include "common/core/schema.h"
#include "common/core/slot_scores.h"
#include "common/core/status.h"
#include "grace/v1/llm.pb.h"
#include "grace/v1/types.pb.h"

namespace grace::api {

using ActionScores = google::protobuf::RepeatedPtrField<grace::v1::ActionScore>;

// One score for each action of `scene`, in any order. INVALID_ARGUMENT
// naming `field` ("human_scores[2].action") for an unknown action, one the
// scene does not have ("... which this arrow manners-db scene does not
// have"), a duplicate, a score outside 1..5, or a missing action.
StatusOr<core::SlotScores> SlotScoresFromProto(const ActionScores& scores, const core::Scene& scene,
                                               std::string_view field);
// One score for each slot of a model of `kind`, whose scene is not known:
// an action fills its slot whether it is a circle or an arrow action, and
// the result's circle/arrow type is read from the MANNERS-DB 8th slot's
// action. Exactly the actions of a whole scene of the other kind are
// FAILED_PRECONDITION (the request is fine, the deployment serves the wrong
// model: the message says which to serve); the rest is INVALID_ARGUMENT
// naming `field`, including two actions that fill the same slot.
StatusOr<core::SlotScores> SlotScoresFromProto(const ActionScores& scores, core::DatasetKind kind,
                                               std::string_view field);

// The actions a client asks for in `scene` (AssessRequest.actions), in the
// order given. INVALID_ARGUMENT naming field[i] for an unknown action, one
// the scene does not have, or one given twice.
StatusOr<std::vector<core::Action>> SceneActionsFromProto(const google::protobuf::RepeatedField<int>& actions,
                                                          const core::Scene& scene, std::string_view field);

// Adds every slot, slot order. Unset slots are skipped.
void SlotScoresToProto(const core::SlotScores& scores, ActionScores* out);
// Adds the given actions in the order given (the caller checks with
// FirstMissing that each has a value; one without is skipped).
void SlotScoresToProto(const core::SlotScores& scores, std::span<const core::Action> actions, ActionScores* out);

// A backend's scores for one scene, set into *scores by action: numbers
// that are not actions, actions the scene lacks and NaN scores are ignored,
// a repeated action keeps its last value, actions not answered stay unset.
void ReadAnsweredScores(const ActionScores& answer, core::SlotScores* scores);
void ReadAnsweredScores(const google::protobuf::RepeatedPtrField<grace::v1::ActionLlmScore>& answer,
                        core::SlotScores* scores);

}  // namespace grace::api
