// One score per action slot of a scene: the form the models take and give
// (8 slots for MANNERS-DB, 9 for MANNERS-DB+, slot order as in
// core::SlotAction). The action <-> slot mapping of a scene's kind and
// circle/arrow type is asked of this type only; a slot may be unset (a
// backend scored only the actions a client asked for).
#pragma once

#include <array>
#include <optional>
#include <span>
#include <vector>

#include "common/core/schema.h"

namespace grace::core {

class SlotScores {
 public:
  // Every slot unset. A MANNERS-DB+ scene has the same actions in circle and
  // arrow scenes; using_circle matters for MANNERS-DB only (slot 7).
  SlotScores(DatasetKind kind, bool using_circle);
  SlotScores() : SlotScores(DatasetKind::kMannersDb, true) {}
  // The slots of this scene's kind and type.
  static SlotScores For(const Scene& scene) { return SlotScores(KindOf(scene), scene.using_circle()); }

  DatasetKind kind() const { return kind_; }
  bool using_circle() const { return using_circle_; }
  // ActionSlotCount(kind()).
  int size() const { return size_; }

  // The action slot s stands for (slot in [0, size()), as for has, [] and
  // Set below), and the other way round (nullopt: the scene has no such
  // action).
  Action action(int slot) const { return slot_action_[slot]; }
  std::optional<int> slot(Action action) const {
    const int a = static_cast<int>(action);
    if (a < 0 || a > kActionCount || action_slot_[a] < 0) return std::nullopt;
    return action_slot_[a];
  }
  // Every action of the scene, slot order.
  std::vector<Action> actions() const { return SceneActions(kind_, using_circle_); }

  bool has(int slot) const { return given_[slot]; }
  // The value of a set slot (0 for an unset one).
  double operator[](int slot) const { return values_[slot]; }
  void Set(int slot, double value) {
    values_[slot] = value;
    given_[slot] = true;
  }
  // Sets the action's slot; false (nothing set) when the scene has no such
  // action.
  bool Set(Action action, double value);
  // The action's value, or nullopt when it is unset or not in the scene.
  std::optional<double> Get(Action action) const;

  // The first of `actions` without a value (in the order given), or nullopt
  // when every one has one.
  std::optional<Action> FirstMissing(std::span<const Action> actions) const;
  // The first slot's action without a value, or nullopt when all are set.
  std::optional<Action> FirstMissing() const;

 private:
  DatasetKind kind_;
  bool using_circle_;
  int size_;
  // core::SlotAction of this kind and scene type, read once (a scene's
  // scores are looked up by action several times on every hop).
  std::array<Action, kActionCount> slot_action_{};
  std::array<int, kActionCount + 1> action_slot_{};  // by action number; -1: not in the scene
  std::array<double, kActionCount> values_{};
  std::array<bool, kActionCount> given_{};
};

}  // namespace grace::core
