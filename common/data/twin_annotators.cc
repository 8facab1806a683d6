// The twin's annotator model: who the pool annotators are and how one rates
// a scene (twin.h; constants in twin_constants.h).
#include <cmath>
#include <vector>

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

SceneConsensus ConsensusOf(const core::Scene& scene, double disagreement_gain, double latent_log_level) {
  SceneConsensus s;
  s.readings = SceneReadings(scene);
  const DisagreementFeatureVector dis = DisagreementFeatures(scene);
  for (int a = 0; a < core::kActionCount; ++a) {
    s.consensus[a] = UnclampedConsensus(s.readings, a);
    s.spread[a] = std::sqrt(DisagreementLevel(dis, core::AllActions()[a], disagreement_gain) * std::exp(latent_log_level));
  }
  return s;
}

namespace {

// The preference departure before the gain: sum_k (w_k - mean w) * S[a][k] * c_k.
double PreferenceDeparture(const Annotator& who, const core::Labels& c, int a) {
  double dev = 0;
  for (int k = 0; k < core::kCategoryCount; ++k) {
    dev += (who.attention[k] - kMeanAttention) * ConsensusSensitivity(a, k) * c[k];
  }
  return dev;
}

}  // namespace

std::array<double, core::kActionCount> PreferenceVariance() {
  // 3 x 600 generated scenes x 40 annotators, fixed seeds: the estimate is
  // the same on every run and platform (random.h).
  static const std::array<double, core::kActionCount> cached = [] {
    std::array<double, core::kActionCount> sum{};
    Rng rng(20261221);
    std::vector<Annotator> pool;
    for (int i = 0; i < 40; ++i) pool.push_back(MakeAnnotator(rng, "mc"));
    long n = 0;
    for (core::Robot robot : core::Robots()) {
      for (int i = 0; i < 600; ++i) {
        const core::Scene scene = GenerateScene(rng(), "mc", robot);
        const core::Labels c = SceneReadings(scene);
        for (const Annotator& who : pool) {
          for (int a = 0; a < core::kActionCount; ++a) {
            const double d = kPreferenceGain * PreferenceDeparture(who, c, a);
            sum[a] += d * d;
          }
          ++n;
        }
      }
    }
    for (double& v : sum) v /= static_cast<double>(n);
    return sum;
  }();
  return cached;
}

DepartureScales DepartureScalesFor(double explained_share) {
  DepartureScales s;
  const auto vp = PreferenceVariance();
  for (int a = 0; a < core::kActionCount; ++a) {
    if (!std::isfinite(explained_share)) {
      s.preference[a] = 1.0;
      s.noise[a] = 1.0;
      continue;
    }
    // Keep the total vp + noise^2; give the preference part `explained_share` of it.
    const double total = vp[a] + kNoiseSd[a] * kNoiseSd[a];
    s.preference[a] = vp[a] > 0 ? std::sqrt(explained_share * total / vp[a]) : 0.0;
    s.noise[a] = std::sqrt((1 - explained_share) * total) / kNoiseSd[a];
  }
  return s;
}

Annotation RateScene(const Annotator& who, const core::Scene& scene, int scene_index,
                     const SceneConsensus& consensus, const DepartureScales& scales, double label_noise, Rng& rng) {
  const core::Labels& c = consensus.readings;
  Annotation ann;
  ann.scene_index = scene_index;
  ann.annotator_id = who.id;
  ann.scores.resize(core::kActionCount);
  for (int a = 0; a < core::kActionCount; ++a) {
    const double dev = PreferenceDeparture(who, c, a);
    // The scene's disagreement widens (or narrows) the departure the
    // explanation accounts for and the unexplained noise alike, so the
    // explained share of a departure is the same in every scene.
    const double raw = consensus.consensus[a] +
                       consensus.spread[a] * (scales.preference[a] * kPreferenceGain * dev +
                                              scales.noise[a] * kNoiseSd[a] * Normal(rng)) +
                       who.bias;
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
