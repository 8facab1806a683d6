#include "common/api/scores.h"

#include <array>
#include <cmath>
#include <optional>
#include <string>

#include "common/api/convert.h"

namespace grace::api {
namespace {

std::string ActionName(core::Action a) { return grace::v1::Action_Name(ActionToProto(a)); }

std::string KindName(core::DatasetKind kind) { return std::string(core::DatasetKindName(kind)); }

// "ACTION_CLEANING (circle scenes) or ACTION_STARTING_CONVERSATION (arrow
// scenes)" for the MANNERS-DB 8th slot, the action's name for the others.
std::string SlotDescription(core::DatasetKind kind, int slot) {
  const core::Action circle = core::SlotAction(kind, slot, true);
  const core::Action arrow = core::SlotAction(kind, slot, false);
  if (circle == arrow) return ActionName(circle);
  return ActionName(circle) + " (circle scenes) or " + ActionName(arrow) + " (arrow scenes)";
}

// "actions[1] is ACTION_CLEANING, which this arrow manners-db scene does not
// have".
Status NotInScene(const std::string& where, core::Action action, core::DatasetKind kind, bool using_circle) {
  return InvalidArgument(where + " is " + ActionName(action) + ", which this " + (using_circle ? "circle " : "arrow ") +
                         KindName(kind) + " scene does not have");
}

// The slot an action fills in this kind's score vector, whichever scene
// type it belongs to.
std::optional<int> AnySlot(core::DatasetKind kind, core::Action action) {
  if (auto s = core::ActionSlot(kind, action, true)) return s;
  return core::ActionSlot(kind, action, false);
}

// When the scores are exactly the actions of a whole scene of the other
// dataset kind (8 MANNERS-DB actions sent to a MANNERS-DB+ model, or 9 to a
// MANNERS-DB one), the request is fine and the deployment is not: the stack
// serves scenes its model was not trained for. Returns that kind.
std::optional<core::DatasetKind> OtherKindScene(const ActionScores& scores, core::DatasetKind kind) {
  const core::DatasetKind other = core::OtherKind(kind);
  if (scores.size() != core::ActionSlotCount(other)) return std::nullopt;
  for (bool circle : {true, false}) {
    // As many distinct actions of such a scene as it has slots: all of them.
    core::SlotScores scene(other, circle);
    bool fills_scene = true;
    for (const auto& s : scores) {
      const int a = static_cast<int>(s.action());
      const auto slot = a > 0 && a <= core::kActionCount ? scene.slot(static_cast<core::Action>(a)) : std::nullopt;
      fills_scene = slot.has_value() && !scene.has(*slot);
      if (!fills_scene) break;
      scene.Set(*slot, s.score());
    }
    if (fills_scene) return other;
  }
  return std::nullopt;
}

// The one reader behind both SlotScoresFromProto: against a scene when
// scene_circle is set (its kind and type known), else against a model of
// `kind`. The two differ only in what an action must belong to and in the
// words of their messages.
StatusOr<core::SlotScores> ReadSlotScores(const ActionScores& scores, core::DatasetKind kind,
                                          std::optional<bool> scene_circle, std::string_view field_name) {
  const std::string field(field_name);
  const int slots = core::ActionSlotCount(kind);
  const bool for_scene = scene_circle.has_value();
  if (!for_scene) {
    if (const auto other = OtherKindScene(scores, kind)) {
      return FailedPrecondition(field + " has the " + std::to_string(scores.size()) + " actions of a " +
                                KindName(*other) + " scene, but the loaded autoencoder serves " + KindName(kind) +
                                " scenes (" + std::to_string(slots) + " actions); serve an autoencoder trained for " +
                                KindName(*other) + " scenes (grace up --data real trains one for manners-db, "
                                "--data twin for manners-db-plus)");
    }
  }
  std::array<int, core::kActionCount> given_at;
  given_at.fill(-1);
  std::array<core::Action, core::kActionCount> slot_action{};
  std::array<double, core::kActionCount> value{};
  for (int j = 0; j < scores.size(); ++j) {
    const std::string where = field + "[" + std::to_string(j) + "]";
    GRACE_ASSIGN_OR_RETURN(const core::Action action, ActionFromProto(scores[j].action(), where + ".action"));
    const auto slot = for_scene ? core::ActionSlot(kind, action, *scene_circle) : AnySlot(kind, action);
    if (!slot && for_scene) return NotInScene(where + ".action", action, kind, *scene_circle);
    if (!slot) {
      return InvalidArgument(where + ".action is " + ActionName(action) + ", not an action of this " +
                             KindName(kind) + " model");
    }
    if (given_at[*slot] >= 0) {
      const std::string first = field + "[" + std::to_string(given_at[*slot]) + "]";
      if (slot_action[*slot] == action) {
        return InvalidArgument(where + ".action " + ActionName(action) + " is given twice (also at " + first + ")");
      }
      return InvalidArgument(where + ".action " + ActionName(action) + " and " + first + ".action " +
                             ActionName(slot_action[*slot]) + " fill the same " + KindName(kind) +
                             " slot; give the one the scene has");
    }
    GRACE_RETURN_IF_ERROR(core::ValidateScore(scores[j].score(), where + ".score"));
    given_at[*slot] = j;
    slot_action[*slot] = action;
    value[*slot] = scores[j].score();
  }
  for (int s = 0; s < slots; ++s) {
    if (given_at[s] >= 0) continue;
    if (for_scene) {
      return InvalidArgument(field + " is missing " + ActionName(core::SlotAction(kind, s, *scene_circle)) +
                             "; give one score for each of the scene's " + std::to_string(slots) + " actions");
    }
    return InvalidArgument(field + " is missing " + SlotDescription(kind, s) + "; this " + KindName(kind) +
                           " model needs one score for each of its " + std::to_string(slots) + " actions");
  }
  // Without a scene the 8th MANNERS-DB action says which type it was; a
  // MANNERS-DB+ scene has the same slots either way.
  const bool circle = for_scene ? *scene_circle
                                : kind != core::DatasetKind::kMannersDb || slot_action[7] == core::Action::kCleaning;
  core::SlotScores out(kind, circle);
  for (int s = 0; s < slots; ++s) out.Set(s, value[s]);
  return out;
}

template <typename Answer, typename ScoreOf>
void ReadAnswer(const google::protobuf::RepeatedPtrField<Answer>& answer, core::SlotScores* scores, ScoreOf score_of) {
  for (const Answer& s : answer) {
    const int a = static_cast<int>(s.action());
    const double value = score_of(s);
    // NaN is no score: a model that produced one has answered nothing.
    if (a > 0 && a <= core::kActionCount && !std::isnan(value)) scores->Set(static_cast<core::Action>(a), value);
  }
}

}  // namespace

StatusOr<core::SlotScores> SlotScoresFromProto(const ActionScores& scores, const core::Scene& scene,
                                               std::string_view field) {
  return ReadSlotScores(scores, core::KindOf(scene), scene.using_circle(), field);
}

StatusOr<core::SlotScores> SlotScoresFromProto(const ActionScores& scores, core::DatasetKind kind,
                                               std::string_view field) {
  return ReadSlotScores(scores, kind, std::nullopt, field);
}

StatusOr<std::vector<core::Action>> SceneActionsFromProto(const google::protobuf::RepeatedField<int>& actions,
                                                          const core::Scene& scene, std::string_view field) {
  const core::DatasetKind kind = core::KindOf(scene);
  const bool circle = scene.using_circle();
  std::vector<core::Action> out;
  out.reserve(actions.size());
  std::array<bool, core::kActionCount + 1> seen{};
  for (int i = 0; i < actions.size(); ++i) {
    const std::string where = std::string(field) + "[" + std::to_string(i) + "]";
    GRACE_ASSIGN_OR_RETURN(const core::Action action, ActionFromProto(actions[i], where));
    if (!core::ActionSlot(kind, action, circle)) return NotInScene(where, action, kind, circle);
    if (seen[static_cast<int>(action)]) return InvalidArgument(where + " " + ActionName(action) + " is given twice");
    seen[static_cast<int>(action)] = true;
    out.push_back(action);
  }
  return out;
}

void SlotScoresToProto(const core::SlotScores& scores, ActionScores* out) {
  out->Reserve(out->size() + scores.size());
  for (int s = 0; s < scores.size(); ++s) {
    if (!scores.has(s)) continue;
    auto* score = out->Add();
    score->set_action(ActionToProto(scores.action(s)));
    score->set_score(scores[s]);
  }
}

void SlotScoresToProto(const core::SlotScores& scores, std::span<const core::Action> actions, ActionScores* out) {
  out->Reserve(out->size() + static_cast<int>(actions.size()));
  for (core::Action a : actions) {
    const std::optional<double> value = scores.Get(a);
    if (!value) continue;
    auto* score = out->Add();
    score->set_action(ActionToProto(a));
    score->set_score(*value);
  }
}

void ReadAnsweredScores(const ActionScores& answer, core::SlotScores* scores) {
  ReadAnswer(answer, scores, [](const grace::v1::ActionScore& s) { return s.score(); });
}

void ReadAnsweredScores(const google::protobuf::RepeatedPtrField<grace::v1::ActionLlmScore>& answer,
                        core::SlotScores* scores) {
  ReadAnswer(answer, scores, [](const grace::v1::ActionLlmScore& s) { return s.expected_score(); });
}

}  // namespace grace::api
