#include "common/core/slot_scores.h"

namespace grace::core {

SlotScores::SlotScores(DatasetKind kind, bool using_circle)
    : kind_(kind), using_circle_(using_circle), size_(ActionSlotCount(kind)) {
  action_slot_.fill(-1);
  for (int s = 0; s < size_; ++s) {
    slot_action_[s] = SlotAction(kind, s, using_circle);
    action_slot_[static_cast<int>(slot_action_[s])] = s;
  }
}

bool SlotScores::Set(Action action, double value) {
  const std::optional<int> s = slot(action);
  if (!s) return false;
  Set(*s, value);
  return true;
}

std::optional<double> SlotScores::Get(Action action) const {
  const std::optional<int> s = slot(action);
  if (!s || !given_[*s]) return std::nullopt;
  return values_[*s];
}

std::optional<Action> SlotScores::FirstMissing(std::span<const Action> actions) const {
  for (Action a : actions) {
    if (!Get(a)) return a;
  }
  return std::nullopt;
}

std::optional<Action> SlotScores::FirstMissing() const {
  for (int s = 0; s < size_; ++s) {
    if (!given_[s]) return action(s);
  }
  return std::nullopt;
}

}  // namespace grace::core
