// The twin's disagreement model (generator version 2; twin.h, constants and
// their reasons in twin_constants.h): how much a scene's annotators
// disagree, from twelve of its features.
#include <algorithm>
#include <cmath>

#include "common/data/sim_llm/scene_features.h"
#include "common/data/twin.h"
#include "common/data/twin_constants.h"
#include "common/data/twin_parts.h"

namespace grace::data {

using namespace twin_model;  // NOLINT: the model's constants

std::span<const std::string_view> DisagreementFeatureNames() { return kDisagreementFeatureNamesArray; }


DisagreementFeatureVector DisagreementFeatures(const core::Scene& scene) {
  const auto& x = scene.features;
  const double humans = x[kNumberOfPeople] + x[kNumberOfPeopleInGroup];
  const double children = x[kNumberOfChildren];
  const bool anyone = humans > 0 || children > 0;
  double d_min = x[kDistanceToClosestHuman];
  if (x[kNumberOfPeopleInGroup] > 0) d_min = std::min(d_min, x[kDistanceToGroup]);
  if (children > 0) d_min = std::min(d_min, x[kDistanceToClosestChild]);
  const bool circle = x[kUsingCircle] >= 0.5;
  DisagreementFeatureVector f{};
  f[0] = anyone ? 0 : 1;
  f[1] = x[kUsingArrow];
  f[2] = x[kNumberOfAnimals] > 0 ? 1 : 0;
  f[3] = children > 0 ? 1 : 0;
  f[4] = x[kNumberOfPeopleOnSofa] > 0 ? 1 : 0;
  f[5] = x[kMusicPlaying];
  f[6] = std::min(humans + children, 8.0) / 8.0;
  f[7] = anyone ? Clamp((d_min - 1.0) / 2.0, 0, 1) : 0;
  f[8] = circle ? x[kRobotWorkRadius] - 1.75 : 0;
  f[9] = x[kNumberOfPeopleInGroup] > 0 ? 1 : 0;
  f[10] = x[kClosestHumanFacingRobot];
  f[11] = x[kRobotFacingClosestHuman];
  return f;
}

int DisagreementSlot(core::Action action) { return std::min(static_cast<int>(action) - 1, 7); }

// See kDisagreementGain.
double DisagreementLevel(const DisagreementFeatureVector& f, core::Action action) {
  return DisagreementLevel(f, action, kDisagreementGain);
}

double DisagreementLevel(const DisagreementFeatureVector& f, core::Action action, double gain) {
  const int a = static_cast<int>(action) - 1;
  if (a < 0 || a >= core::kActionCount) return 1.0;
  const int slot = DisagreementSlot(action);
  double common = 0, own = 0;
  for (int j = 0; j < kDisagreementFeatureCount; ++j) {
    const double centred = f[j] - kDisagreementFeatureMean[j];
    common += kDisagreementCommonCoef[j] * centred;
    own += kDisagreementCoef[slot][j] * centred;
  }
  return std::exp(gain * common + kDisagreementActionGain * (own - common));
}

double DisagreementLevel(const core::Scene& scene, core::Action action) {
  return DisagreementLevel(DisagreementFeatures(scene), action);
}

double SceneDisagreement(const core::Scene& scene) {
  const DisagreementFeatureVector f = DisagreementFeatures(scene);
  double sum = 0;
  for (core::Action a : core::AllActions()) sum += DisagreementLevel(f, a);
  return sum / core::kActionCount;
}

}  // namespace grace::data
