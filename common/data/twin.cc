// The MANNERS-DB+ twin assembled (twin.h): scenes (twin_scenes.cc) rated by
// pool annotators (twin_annotators.cc) around the consensus
// (sim_llm/consensus.cc) and disagreement (twin_disagreement.cc) models.
#include "common/data/twin.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>

#include "common/data/sim_llm/random.h"
#include "common/data/twin_constants.h"
#include "common/data/twin_parts.h"

namespace grace::data {

using namespace twin_model;  // the model's constants and parts

namespace {
std::string FormatShort(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}
}  // namespace

TwinModelParameters TwinParameters() {
  TwinModelParameters p;
  p.consensus_offset.assign(ConsensusOffsets().begin(), ConsensusOffsets().end());
  p.consensus_gain.assign(ConsensusGains().begin(), ConsensusGains().end());
  p.noise_sd.assign(std::begin(kNoiseSd), std::end(kNoiseSd));
  p.preference_gain = kPreferenceGain;
  p.bias_sd = kBiasSd;
  p.base_attention = kBaseAttention;
  p.focus_attention = kFocusAttention;
  p.focus_spread = kFocusSpread;
  p.focus_count = kFocusCount;
  p.salient = kSalient;
  p.obvious = kObvious;
  p.obvious_mention = kObviousMention;
  p.p_two_annotators = kShareOfScenesWithTwoAnnotators;
  p.p_four_annotators = kShareOfScenesWithFourAnnotators;
  p.disagreement_gain = kDisagreementGain;
  p.disagreement_action_gain = kDisagreementActionGain;
  p.disagreement_latent_sd = kDisagreementLatentSd;
  p.contested_share = kContestedShare;
  p.contested_log_level = kContestedLogLevel;
  p.disagreement_ridge_alpha = kDisagreementRidgeAlpha;
  p.disagreement_log_offset = kDisagreementLogOffset;
  for (auto n : kDisagreementFeatureNamesArray) p.disagreement_features.emplace_back(n);
  p.disagreement_feature_mean.assign(std::begin(kDisagreementFeatureMean), std::end(kDisagreementFeatureMean));
  for (const auto& row : kDisagreementCoef) p.disagreement_coefficients.emplace_back(std::begin(row), std::end(row));
  return p;
}

StatusOr<Dataset> GenerateTwin(const Dataset& real, const TwinOptions& options) {
  if (options.scenes_per_robot < 1) return InvalidArgument("scenes_per_robot must be at least 1");
  if (!(options.label_noise >= 0 && options.label_noise <= 1)) return InvalidArgument("label_noise must be in [0, 1]");
  if (!std::isnan(options.explained_share) && !(options.explained_share >= 0 && options.explained_share <= 1)) {
    return InvalidArgument("explained_share is " + std::to_string(options.explained_share) + ", expected [0, 1]");
  }
  if (!std::isnan(options.disagreement_gain) && !(options.disagreement_gain >= 0 && options.disagreement_gain <= 20)) {
    return InvalidArgument("disagreement_gain is " + std::to_string(options.disagreement_gain) + ", expected [0, 20]");
  }
  const double gain = std::isnan(options.disagreement_gain) ? kDisagreementGain : options.disagreement_gain;
  const DepartureScales scales = DepartureScalesFor(options.explained_share);
  const double latent_sd =
      std::isnan(options.disagreement_latent_sd) ? kDisagreementLatentSd : options.disagreement_latent_sd;
  if (!(latent_sd >= 0 && latent_sd <= 3)) {
    return InvalidArgument("disagreement_latent_sd is " + std::to_string(latent_sd) + ", expected [0, 3]");
  }
  if (options.scene_source == SceneSource::kResampleReal) {
    if (real.scenes.empty()) {
      return FailedPrecondition("resampling real scenes needs the real MANNERS-DB (not_normallized.csv); "
                                "pass --real PATH or use the generator (--generate)");
    }
    if (real.normalized) {
      return FailedPrecondition("resampling needs raw MANNERS-DB features (not_normallized.csv), not " + real.source);
    }
  }
  Rng rng(options.seed);
  Dataset ds;
  ds.kind = core::DatasetKind::kMannersDbPlus;
  ds.synthetic = true;
  ds.source = "twin(seed=" + std::to_string(options.seed) + ",version=" + std::to_string(kTwinGeneratorVersion) +
              ",scenes=" + (options.scene_source == SceneSource::kGenerate ? "generated" : "resampled") +
              (std::isnan(options.disagreement_gain) ? "" : ",disagreement_gain=" + FormatShort(gain)) +
              (std::isnan(options.explained_share) ? "" : ",explained_share=" + FormatShort(options.explained_share)) +
              ")";
  const int pool = std::max(4, options.scenes_per_robot * 308 / 100 / kScenesPerAnnotator);
  for (core::Robot robot : core::Robots()) {
    const std::string rname(core::RobotName(robot));
    std::vector<Annotator> annotators;
    annotators.reserve(pool);
    for (int i = 0; i < pool; ++i) {
      char id[32];
      std::snprintf(id, sizeof id, "%s-w%04d", rname.c_str(), i + 1);
      annotators.push_back(MakeAnnotator(rng, id));
    }
    for (int i = 0; i < options.scenes_per_robot; ++i) {
      char id[32];
      std::snprintf(id, sizeof id, "%s-%04d", rname.c_str(), i + 1);
      core::Scene scene = options.scene_source == SceneSource::kGenerate
                              ? GenerateScene(rng(), id, robot)
                              : ResampleRealScene(real.scenes[UniformBelow(rng, real.scenes.size())], rng, id, robot);
      const int scene_index = static_cast<int>(ds.scenes.size());
      // Mean-preserving: E[exp(sd z - sd^2 / 2)] = 1 and the contested
      // mixture is shifted by the log of its mean, so the mean level stays 1
      // and the mean variance stays calibrated (kContestedShare).
      const double z = Normal(rng);
      const bool contested = Bernoulli(rng, kContestedShare);
      const double latent = latent_sd * z - latent_sd * latent_sd / 2 + (contested ? kContestedLogLevel : 0.0) -
                            std::log(1 - kContestedShare + kContestedShare * std::exp(kContestedLogLevel));
      const SceneConsensus consensus = ConsensusOf(scene, gain, latent);
      const double u = Uniform01(rng);
      const int raters = u < kShareOfScenesWithTwoAnnotators
                             ? 2
                             : (u < kShareOfScenesWithTwoAnnotators + kShareOfScenesWithFourAnnotators ? 4 : 3);
      std::vector<int> chosen;
      while (static_cast<int>(chosen.size()) < raters) {
        const int j = static_cast<int>(UniformBelow(rng, annotators.size()));
        if (std::find(chosen.begin(), chosen.end(), j) == chosen.end()) chosen.push_back(j);
      }
      for (int j : chosen) {
        ds.annotations.push_back(RateScene(annotators[j], scene, scene_index, consensus, scales, options.label_noise, rng));
      }
      ds.scenes.push_back(std::move(scene));
    }
  }
  return ds;
}

StatusOr<Dataset> GenerateTwin(const TwinOptions& options) {
  if (options.scene_source != SceneSource::kGenerate) {
    return FailedPrecondition("GenerateTwin without real data needs scene_source = kGenerate");
  }
  return GenerateTwin(Dataset{}, options);
}

std::array<double, core::kActionCount> DefaultExplainedShare() {
  const auto vp = PreferenceVariance();
  std::array<double, core::kActionCount> share{};
  for (int a = 0; a < core::kActionCount; ++a) share[a] = vp[a] / (vp[a] + kNoiseSd[a] * kNoiseSd[a]);
  return share;
}

double DefaultExplainedShareMean() {
  double s = 0;
  for (double v : DefaultExplainedShare()) s += v / core::kActionCount;
  return s;
}

Dataset MannersDbView(const Dataset& plus) {
  if (plus.kind == core::DatasetKind::kMannersDb) return plus;
  Dataset out;
  out.kind = core::DatasetKind::kMannersDb;
  out.normalized = plus.normalized;
  out.synthetic = plus.synthetic;
  out.source = plus.source + " (MANNERS-DB view)";
  out.scenes = plus.scenes;
  out.annotations.reserve(plus.annotations.size());
  const int cleaning = static_cast<int>(core::Action::kCleaning) - 1;
  const int talk = static_cast<int>(core::Action::kStartingConversation) - 1;
  for (const auto& a : plus.annotations) {
    Annotation b = a;
    const bool circle = plus.scenes[a.scene_index].using_circle();
    b.scores.resize(8);
    b.scores[7] = circle ? a.scores[cleaning] : a.scores[talk];
    out.annotations.push_back(std::move(b));
  }
  return out;
}

}  // namespace grace::data
