// The MANNERS-DB+ twin (docs/METHOD.md section 2): a synthetic stand-in for the
// non-public MANNERS-DB+, generated deterministically from a seed.
//
// SYNTHETIC: nothing here was collected from people. Every file the twin
// writes carries synthetic = true and a manifest saying so.
//
// Model, in short (details beside the constants in twin_constants.h and
// sim_llm/consensus.cc):
// - Scenes: resampled real MANNERS-DB scenes (distances jittered by a common
//   factor so the order of the closest humans is kept) or drawn by a
//   generator that follows how MANNERS-DB scenes were made. Each scene gets a
//   robot; by default 1,000 scenes per robot.
// - Every scene has seven category readings c_k in [-1, 1] and a consensus
//   score per action (SceneReadings, ConsensusScore: sim_llm/consensus.h,
//   shared with the simulated LLM).
// - Annotators have attention weights over the seven categories. Their score
//   departs from the consensus by gain * sum_k (w_k - mean w_k) *
//   sensitivity[a][k] * c_k (plus a personal bias and noise), rounded to
//   1..5. Their explanation names the categories they attend to that the
//   scene makes salient, with the scene's pole, so it says which way and
//   why they departed. Stored labels are wrong ~5% of the time (the
//   paper's labeller agreed 95.28% with a person); the free text is written
//   from the true labels.
// - Disagreement (generator version 2): each scene x action has a
//   disagreement level (DisagreementLevel), a multiplier of the variance of
//   the annotators' departures from the consensus (their preference
//   departures and their noise, not their personal bias). Its log is linear
//   in twelve scene features (DisagreementFeatures: empty room, arrow scene,
//   animal, child, sofa, music, crowd, nearest person far, work radius,
//   group, closest human facing the robot, robot facing the closest human)
//   with per-action coefficients from a ridge fit of log(var + 0.25) on real
//   MANNERS-DB (FitDisagreementModel in calibration.h re-derives them);
//   the part common to all actions is scaled by a gain (kDisagreementGain)
//   fitted so the twin's gate lands in Table I's MANNERS-DB+ range.
//   Version 1 had no such term: its disagreement barely depended on the
//   scene and its weak labels were unpredictable (gate balanced accuracy
//   0.50).
// - Version 3: the simulated LLMs are fitted to the paper's Table II
//   (sim_llm.cc), the disagreement gain to Table I's right side (it was an
//   assumed 5 in version 2), and TwinOptions::explained_share sets how much
//   of a departure the explanation accounts for (the sensitivity study of
//   `grace reproduce`).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/core/explanation.h"
#include "common/core/schema.h"
#include "common/data/dataset.h"
#include "common/data/sim_llm/consensus.h"

namespace grace::data {

inline constexpr int kTwinGeneratorVersion = 4;

enum class SceneSource {
  kResampleReal,  // resample scenes of the real dataset passed to GenerateTwin
  kGenerate,      // the procedural generator (no real data needed)
};

struct TwinOptions {
  uint64_t seed = 1;
  int scenes_per_robot = 1000;
  SceneSource scene_source = SceneSource::kResampleReal;
  double label_noise = 0.05;  // probability a stored label is wrong
  // Scene part of the disagreement model (kDisagreementGain); NaN: the
  // model's constant. For fitting and studies.
  double disagreement_gain = std::numeric_limits<double>::quiet_NaN();
  // Sd of the scene's latent log disagreement (kDisagreementLatentSd); NaN:
  // the model's constant.
  double disagreement_latent_sd = std::numeric_limits<double>::quiet_NaN();
  // Explanation informativeness: the share of an annotator's departure from
  // the consensus (its variance before rounding, averaged over scenes and
  // annotators) that their preferences -- what their explanation says --
  // account for; the rest is unexplained noise. The total departure
  // variance is kept, so the score statistics stay calibrated. NaN: the
  // model's own split (DefaultExplainedShare). In [0, 1].
  double explained_share = std::numeric_limits<double>::quiet_NaN();
};

// The share of each action's departure variance that preferences account
// for with the model's constants (kPreferenceGain, kNoiseSd), by a fixed
// Monte Carlo over generated scenes and annotators (deterministic).
std::array<double, core::kActionCount> DefaultExplainedShare();
// Mean over the nine actions of DefaultExplainedShare.
double DefaultExplainedShareMean();

// ---- Disagreement model ----------------------------------------------------

inline constexpr int kDisagreementFeatureCount = 12;
using DisagreementFeatureVector = std::array<double, kDisagreementFeatureCount>;
// Names of the DisagreementFeatures, in order.
std::span<const std::string_view> DisagreementFeatureNames();
// The features the disagreement model reads, from a raw (not normalised)
// scene: empty (no person or child), arrow, animal, child, sofa (anyone on
// it), music, crowd (min(people + children, 8) / 8), far (nearest person or
// child: clamp((d - 1 m) / 2 m, 0, 1), 0 when nobody), radius (work radius
// - 1.75 m in circle scenes, else 0), group, closest human facing the
// robot, robot facing the closest human.
DisagreementFeatureVector DisagreementFeatures(const core::Scene& scene);
// The MANNERS-DB slot whose real disagreement an action's model was fitted
// on: the action's own slot, and slot 8 (index 7) for both cleaning and
// starting_conversation.
int DisagreementSlot(core::Action action);
// Expected variance multiplier of the annotators' departures for this
// scene and action relative to an average real scene (mean about 1 over
// MANNERS-DB's scenes): exp(gain * scene part + action gain * (action's
// part - scene part)), each part sum_j coef_j * (f_j - mean f_j); see
// twin_disagreement.cc. Deterministic in features and action.
double DisagreementLevel(const core::Scene& scene, core::Action action);
// The same from the scene's DisagreementFeatures.
double DisagreementLevel(const DisagreementFeatureVector& features, core::Action action);
// The same with another scene-part gain (TwinOptions::disagreement_gain).
double DisagreementLevel(const DisagreementFeatureVector& features, core::Action action, double gain);
// Mean of DisagreementLevel over the nine actions: the scene's
// feature-derived disagreement score.
double SceneDisagreement(const core::Scene& scene);

// Every constant of the twin model, for the manifest (so a twin file says
// which model made it).
struct TwinModelParameters {
  int generator_version = kTwinGeneratorVersion;
  std::vector<double> consensus_offset, consensus_gain, noise_sd;  // per action
  double preference_gain = 0, bias_sd = 0;
  double base_attention = 0, focus_attention = 0, focus_spread = 0;
  int focus_count = 0;
  double salient = 0, obvious = 0, obvious_mention = 0;
  double p_two_annotators = 0, p_four_annotators = 0;
  // Disagreement model.
  double disagreement_gain = 0, disagreement_action_gain = 0;  // scene part, actions' own part
  double disagreement_latent_sd = 0;                           // normal latent log level
  double contested_share = 0, contested_log_level = 0;         // the contested-scene mixture
  double disagreement_ridge_alpha = 0, disagreement_log_offset = 0;
  std::vector<std::string> disagreement_features;
  std::vector<double> disagreement_feature_mean;                  // over real MANNERS-DB scenes
  std::vector<std::vector<double>> disagreement_coefficients;     // [MANNERS-DB slot][feature]
};
TwinModelParameters TwinParameters();

// One procedurally generated raw scene (passes core::ValidateScene).
core::Scene GenerateScene(uint64_t seed, std::string id, core::Robot robot);

// The twin. kResampleReal needs `real` (raw MANNERS-DB, not normalised);
// kGenerate ignores it. Same inputs and options -> identical dataset.
StatusOr<Dataset> GenerateTwin(const Dataset& real, const TwinOptions& options);
StatusOr<Dataset> GenerateTwin(const TwinOptions& options);  // kGenerate only

// Free text for true labels (templated sentences), e.g. "The robot is too
// close to the child." Deterministic in (labels, scene, variant).
std::string ExplanationText(const core::Labels& labels, const core::Scene& scene, uint64_t variant);

// The MANNERS-DB view of a MANNERS-DB+ dataset: 8 slots where slot 8 is
// cleaning in circle scenes and starting_conversation in arrow scenes (what
// MANNERS-DB's shared 8th column means). Used to compare the twin with
// real MANNERS-DB action by action.
Dataset MannersDbView(const Dataset& plus);

}  // namespace grace::data
