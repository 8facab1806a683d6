// The pieces GenerateTwin (twin.cc) assembles, internal to common/data:
// the annotator model (twin_annotators.cc) and the resampling of real
// scenes (twin_scenes.cc). The public model is in twin.h.
#pragma once

#include <algorithm>
#include <array>
#include <string>

#include "common/core/explanation.h"
#include "common/core/schema.h"
#include "common/data/dataset.h"
#include "common/data/sim_llm/random.h"

namespace grace::data::twin_model {

// std::min / std::max order: NaN clamps to lo.
inline double Clamp(double v, double lo, double hi) { return std::min(hi, std::max(lo, v)); }

// One pool annotator: attention over the seven categories (two focus
// categories weigh more), and a personal bias of their scores.
struct Annotator {
  std::string id;
  std::array<double, core::kCategoryCount> attention;
  std::array<bool, core::kCategoryCount> focus;
  double bias;
};
Annotator MakeAnnotator(Rng& rng, std::string id);

// What every annotator of one scene departs from.
struct SceneConsensus {
  core::Labels readings;                                 // SceneReadings
  std::array<double, core::kActionCount> consensus{};    // UnclampedConsensus per action index
  std::array<double, core::kActionCount> spread{};       // sqrt(DisagreementLevel) per action index
};
// latent_log_level: the scene's disagreement the features do not show, added
// to every action's log level.
SceneConsensus ConsensusOf(const core::Scene& scene, double disagreement_gain, double latent_log_level);

// How an annotator's departure is made, per action index: preference part
// x preference[a], noise part x noise[a] (TwinOptions::explained_share).
struct DepartureScales {
  std::array<double, core::kActionCount> preference{}, noise{};
};
DepartureScales DepartureScalesFor(double explained_share);
// Mean over scenes and annotators of (kPreferenceGain * dev_a)^2, the
// preference part's variance per action (DefaultExplainedShare).
std::array<double, core::kActionCount> PreferenceVariance();

// One annotator's scores, true explanation (free text written from it) and
// stored labels (each wrong with probability label_noise) for a scene.
Annotation RateScene(const Annotator& who, const core::Scene& scene, int scene_index,
                     const SceneConsensus& consensus, const DepartureScales& scales, double label_noise, Rng& rng);

// A resampled real scene: distances scaled by one common factor (keeps the
// order of closest humans), work radius jittered within 0.5..3 m.
core::Scene ResampleRealScene(const core::Scene& real, Rng& rng, std::string id, core::Robot robot);

}  // namespace grace::data::twin_model
