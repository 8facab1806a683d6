// The twin's annotator model: who the pool annotators are and how one rates
// a scene (twin.h; constants in twin_constants.h).
#include <cmath>

#include "common/data/sim_llm/consensus.h"
#include "common/data/twin.h"
#include "common/data/twin_constants.h"
#include "common/data/twin_parts.h"

namespace grace::data::twin_model {

Annotator MakeAnnotator(Rng& rng, std::string id) {
  Annotator a;
  a.id = std::move(id);
  a.attention.fill(kBaseAttention);
  a.focus.fill(false);
  int chosen = 0;
  while (chosen < kFocusCount) {
    const int k = static_cast<int>(UniformBelow(rng, core::kCategoryCount));
    if (a.focus[k]) continue;
    a.focus[k] = true;
    a.attention[k] = kFocusAttention + kFocusSpread * Uniform01(rng);
    ++chosen;
  }
  a.bias = kBiasSd * Normal(rng);
  return a;
}

SceneConsensus ConsensusOf(const core::Scene& scene) {
  SceneConsensus s;
  s.readings = SceneReadings(scene);
  const DisagreementFeatureVector dis = DisagreementFeatures(scene);
  for (int a = 0; a < core::kActionCount; ++a) {
    s.consensus[a] = UnclampedConsensus(s.readings, a);
    s.spread[a] = std::sqrt(DisagreementLevel(dis, core::AllActions()[a]));
  }
  return s;
}

Annotation RateScene(const Annotator& who, const core::Scene& scene, int scene_index,
                     const SceneConsensus& consensus, double label_noise, Rng& rng) {
  const core::Labels& c = consensus.readings;
  Annotation ann;
  ann.scene_index = scene_index;
  ann.annotator_id = who.id;
  ann.scores.resize(core::kActionCount);
  for (int a = 0; a < core::kActionCount; ++a) {
    double dev = 0;
    for (int k = 0; k < core::kCategoryCount; ++k) {
      dev += (who.attention[k] - kMeanAttention) * ConsensusSensitivity(a, k) * c[k];
    }
    // The scene's disagreement widens (or narrows) the departure the
    // explanation accounts for and the unexplained noise alike, so the
    // explained share of a departure is the same in every scene.
    const double raw = consensus.consensus[a] +
                       consensus.spread[a] * (kPreferenceGain * dev + kNoiseSd[a] * Normal(rng)) + who.bias;
    ann.scores[a] = Clamp(std::round(raw), 1.0, 5.0);
  }
  core::Labels truth = core::NeutralLabels();
  for (int k = 0; k < core::kCategoryCount; ++k) {
    const bool salient = std::abs(c[k]) >= kSalient;
    const bool named = (who.focus[k] && salient) || (std::abs(c[k]) >= kObvious && Bernoulli(rng, kObviousMention));
    if (named) truth[k] = core::EncodeLabel(c[k] > 0 ? 1 : -1);
  }
  ann.explanation_text = ExplanationText(truth, scene, rng());
  core::Labels stored = truth;
  for (int k = 0; k < core::kCategoryCount; ++k) {
    if (Bernoulli(rng, label_noise)) {
      // Replace with one of the two other values, uniformly.
      const int v = core::DecodeLabel(stored[k]);
      const int shift = 1 + static_cast<int>(UniformBelow(rng, 2));
      stored[k] = core::EncodeLabel((v + 1 + shift) % 3 - 1);
    }
  }
  ann.explanation = stored;
  return ann;
}

}  // namespace grace::data::twin_model
