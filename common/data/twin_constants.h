// The constants of the MANNERS-DB+ twin's annotator and disagreement models
// (twin.h), with why each has its value; TwinParameters() writes them into
// every twin manifest. Internal to common/data (the twin's files); the
// consensus model's constants are in sim_llm/consensus.cc.
#pragma once

#include <array>
#include <string_view>

#include "common/core/explanation.h"
#include "common/core/schema.h"
#include "common/data/twin.h"

// Fitted parameters are GRACE_TWIN_PARAM: constexpr in the library; an
// offline fitting program (see `grace data calibrate`) may define it as
// `inline` to make them adjustable while it searches.
#ifndef GRACE_TWIN_PARAM
#define GRACE_TWIN_PARAM inline constexpr
#endif

namespace grace::data::twin_model {

// ---- Annotators ----
// Annotator noise sd per action in an average scene (the part of the
// disagreement no explanation accounts for; scaled per scene by the
// disagreement level below). Offsets, gains and noise were refitted for
// generator version 2 by moment matching on the seed-1 resampled twin
// (2 rounds: noise by the per-slot mean within-scene variance, offset by
// the per-slot mean, gain by the between-scene variance). Version 4
// scales version 2's values by 1.03 (one common factor): the contested-scene
// mixture below (with rounding and clamping to 1..5) lowered the mean
// per-action variance from 1.393 to 1.345 against real MANNERS-DB's 1.411;
// x 1.03 brings it back to 1.382 (seed-1 resampled twin).
GRACE_TWIN_PARAM double kNoiseSd[core::kActionCount] = {1.413, 1.326, 1.263, 1.270, 1.321, 1.241, 1.276, 1.224, 1.490};
// Strength of an annotator's preferences, and their personal bias sd.
inline constexpr double kPreferenceGain = 2.5;
inline constexpr double kBiasSd = 0.35;
// Attention: every annotator weighs each category kBaseAttention and two
// focus categories kFocusAttention + U(0, kFocusSpread).
inline constexpr double kBaseAttention = 0.3;
inline constexpr double kFocusAttention = 1.0;
inline constexpr double kFocusSpread = 0.5;
inline constexpr int kFocusCount = 2;
inline constexpr double kMeanAttention =
    kBaseAttention * (core::kCategoryCount - kFocusCount) / core::kCategoryCount +
    (kFocusAttention + kFocusSpread / 2) * kFocusCount / core::kCategoryCount;
// A category is salient in a scene when |c_k| >= this; focus categories that
// are salient are what the annotator's explanation names.
inline constexpr double kSalient = 0.35;
// Obvious readings (|c_k| >= kObvious) are also named, with this probability,
// by annotators who do not focus on them.
inline constexpr double kObvious = 0.7;
inline constexpr double kObviousMention = 0.15;
// Annotators per scene: 2, 3 or 4 with these probabilities (mean 3.08).
// The paper gives only the mean (~3.08), so version 4 reads it as three
// annotators per scene and a fourth for 8% of them, no scene with two
// (versions 2 and 3: 6% two, 14% four). Why: a scene's sample variance from two
// scores is 0 whenever they agree, and each zero puts ln(0 + 0.01) = -4.6
// into the scene's mean log-variance, so two-annotator scenes made the
// certain cluster's spread of that statistic far wider than the paper's
// (0.547 vs 0.41; with no two-annotator scenes 0.493, seed-1 twin).
inline constexpr double kShareOfScenesWithTwoAnnotators = 0.0;
inline constexpr double kShareOfScenesWithFourAnnotators = 0.08;
// Scenes each pool annotator rates on average.
inline constexpr int kScenesPerAnnotator = 10;

// ---- Disagreement (generator version 2) ----
// Why: in version 1 an annotator's departure from the consensus was
// preference x reading + noise with one noise sd per action, so the
// expected per-scene variance hardly moved with the scene; with ~3
// annotators per scene the weak labels were sampling noise and every gate
// family scored balanced accuracy 0.50. In real MANNERS-DB (14.7 annotators
// per scene) disagreement does follow the scene: food and drinks in an
// empty room split people (variance 2.3 vs 1.4: carry to whom?) while floor
// cleaning in an empty room is agreed on (1.1 vs 1.4); arrow scenes split
// people more than circle scenes (1.49 vs 1.33), and so do a far nearest
// person, an animal, a closest human not facing the robot, no group.
//
// Model: the departures (preference part and noise part, not the
// annotator's constant bias) are multiplied by sqrt(level[a](x)), a
// log-linear function of the DisagreementFeatures f_j(x) - the means
// kDisagreementFeatureMean (formula below). kDisagreementCoef is a ridge fit (alpha kDisagreementRidgeAlpha, with
// intercept) of log(var + kDisagreementLogOffset) of each real scene's
// scores on the twelve DisagreementFeatures, one fit per MANNERS-DB slot;
// FitDisagreementModel (calibration.h) re-derives it from
// not_normallized.csv and a test checks these constants against it.
// Cross-validated R^2 of the fit per slot is 0.06-0.15: the features
// explain a real but small part of who disagrees.
//
// The weak label is about the scene as a whole, so the model has two
// parts: the scene part (the mean over the 8 slots of the fitted
// log-variance, kDisagreementCommonCoef) and each action's own deviation
// from it:
//   log level[a] = kDisagreementGain * scene part
//                  + kDisagreementActionGain * (action part - scene part).
// Gains 1 / 1 are real MANNERS-DB's relationship. But real MANNERS-DB
// itself, subsampled to 3 annotators per scene, gives the gate only ~0.54
// balanced accuracy (LR and SVM, scikit-learn, 3 subsamples): three
// opinions are a noisy variance estimate. MANNERS-DB+ had ~3.08 annotators
// per scene and a gate that learnt (GRACE paper, Table I right side), so
// its disagreement followed the scene more strongly than MANNERS-DB's
// features show. kDisagreementGain sharpens the scene part (same
// directions, same relative sizes) until the twin's gate lands in the
// range a real dataset gives (0.6-0.7, not more). ASSUMED, and said so in
// the manifest. What it means: over the real scenes the scene-part
// multiplier spans 0.57-1.93 (5th-95th percentile) at gain 5 (0.89-1.14
// at gain 1), about the spread of real MANNERS-DB's observed per-scene
// mean variance / overall mean (0.61-1.46), so the twin puts on its
// features the scene-to-scene spread real scenes show. Measured with
// scikit-learn LR / SVM (C = 1, 5 folds) on the seed-1 twin: gain 1 ->
// 0.50 / 0.52, 3 -> 0.57 / 0.56, 5 -> 0.66 / 0.66, 8 -> 0.75 / 0.75.
// Gain 4 is not used: there k-means splits the twin at 0.30 uncertain,
// at the bound's edge; at 5 the share is 0.36-0.40 over seeds and scene
// sources, like real MANNERS-DB's 0.383. The actions' own deviations (food
// and drinks in an empty room split people, floor cleaning does not) are
// kept at the real size.
//
// Version 3 (the paper's figures at hand): the paragraph above is version
// 2's reasoning, kept for its measurements. Version 3 fits two numbers to
// the paper instead of assuming one. (a) kDisagreementLatentSd: a per-scene
// log disagreement the features do not show (mean-preserving, so the mean
// variance stays calibrated); real scenes differ in ways the 29 features
// miss (the image itself), and without it the twin's clusters are too
// close (mean log-variance gap 0.2 at gain 1-3 against the paper's 0.84).
// (b) kDisagreementGain: the feature-driven part, lowered from the assumed
// 5 until the gate is near Table I's right side. Offline search
// (`grace data calibrate --disagreement-gain G`, the latent sd via
// TwinOptions, seed-1 resampled twin, mean_a ln(var_a + 0.01)):
//   gain 5, sd 0:   log-var certain -0.54, uncertain 0.11, whole -0.29
//                   (close) but gate 0.66 (too high);
//   gain 2-3, sd 0: gate ~0.55 but clusters -0.36 / -0.13 (too close);
//   gain 2.5, sd 0.3: -0.59 +- 0.55 / 0.14 +- 0.41 / -0.31 +- 0.61 (paper
//                   -0.59 +- 0.41 / 0.25 +- 0.36 / -0.31 +- 0.56) and gate
//                   LR 0.58, SVM 0.58 (grace reproduce --quick; paper 0.56
//                   / 0.55). Chosen.
// Version 4 (the contested mixture above, which the features do not show,
// so it lowers the gate by itself): the gain refitted to Table I's right
// side with the mixture in place, `grace eval gate --models lr,svm
// --candidates 4` (5x5 folds) on the seed-1 twin, LR / SVM balanced
// accuracy: gain 1.7 -> 0.537 / 0.537 (30 candidates), 2.2 -> 0.539 /
// 0.539, 2.5 -> 0.555 / 0.549, 3.0 -> 0.570 / 0.567; paper 0.56 / 0.55.
// 2.5 kept. The gain hardly moves the cluster statistics (certain -0.592,
// -0.597, -0.600 at 1.7, 2.5, 3.0), so the two fits are separate.
GRACE_TWIN_PARAM double kDisagreementGain = 2.5;
GRACE_TWIN_PARAM double kDisagreementActionGain = 1.0;
// Version 3: sd of a per-scene latent log disagreement the features do not
// show (see kDisagreementGain). Version 4: 0, replaced by the contested
// mixture below (a normal latent widens both clusters: at sd 0.3 the
// certain cluster's std was 0.547, at 0.5 0.568, against the paper's 0.41).
GRACE_TWIN_PARAM double kDisagreementLatentSd = 0.0;
// Version 4, fitted to the paper's cluster statistics (mean log-variance
// certain -0.59 +- 0.41, whole -0.31 +- 0.56, uncertain 0.25 +- 0.36): a
// share kContestedShare of scenes are *contested* -- something the 29
// features do not show (what is in the picture, what the action would
// disturb) splits people -- and their log disagreement is
// kContestedLogLevel higher. Both parts are shifted by one constant so the
// mean level stays 1 (mean-preserving, like the latent sd above). Why a
// mixture and not a wider normal: the paper's clusters are far apart
// (uncertain - certain = 0.84) yet each narrow, and a symmetric latent
// widens the clusters as it separates them; a minority of contested scenes
// raises the uncertain cluster without widening the certain one. The
// paper's means also imply an uncertain share of about 1/3
// ((-0.31 + 0.59) / (0.25 + 0.59) = 0.33), which the mixture gives
// (version 3: 0.384). Grid on the seed-1 resampled twin (no two-annotator
// scenes, latent sd 0; `grace data calibrate`), certain / whole / uncertain:
//   share 0.2, +0.8: -0.55 +- 0.48 / -0.28 +- 0.56 / 0.18 +- 0.36, uncertain share 0.36
//   share 0.2, +1.2: -0.57 +- 0.50 / -0.35 +- 0.60 / 0.29 +- 0.38, share 0.26 (< 0.30)
//   share 0.3, +1.0: -0.59 +- 0.49 / -0.33 +- 0.59 / 0.22 +- 0.37, share 0.33
//   share 0.4, +0.85: -0.60 +- 0.49 / -0.31 +- 0.59 / 0.19 +- 0.36, share 0.38
// Chosen: 0.3 / 1.0, then kNoiseSd x 1.03 (above): -0.566 +- 0.490 /
// -0.299 +- 0.592 / 0.250 +- 0.361, share 0.327. What does not move: the
// certain cluster's std stays at ~0.48-0.50 whatever the latent shape,
// gain or action gain. It is set by how many of a scene's nine actions
// have three identical scores (variance 0, ln 0.01 = -4.6): ~0.8 per
// certain scene, a near-binomial count with sd ~0.9, which alone gives
// 0.9 x 4.6 / 9 = 0.46. Only fewer ties at the same mean variance would
// narrow it, i.e. another score model than rounded normal departures.
GRACE_TWIN_PARAM double kContestedShare = 0.3;
GRACE_TWIN_PARAM double kContestedLogLevel = 1.0;
inline constexpr double kDisagreementRidgeAlpha = 3.0;
inline constexpr double kDisagreementLogOffset = 0.25;
inline constexpr std::string_view kDisagreementFeatureNamesArray[kDisagreementFeatureCount] = {
    "empty", "arrow", "animal", "child", "sofa", "music", "crowd", "far", "radius", "group",
    "closest_human_faces_robot", "robot_faces_closest_human"};
// Means of the features over the 750 real MANNERS-DB scenes (centre of the
// model: an average real scene has level 1).
inline constexpr double kDisagreementFeatureMean[kDisagreementFeatureCount] = {
    0.0760, 0.4760, 0.2213, 0.2000, 0.1987, 0.0920, 0.5598, 0.2822, -0.0201, 0.2680, 0.3093, 0.2293};
// [MANNERS-DB slot][feature]; slot 8 (index 7) is cleaning in circle
// scenes and starting_conversation in arrow scenes, and serves both twin
// actions (its arrow coefficient is the conversation-vs-cleaning gap).
inline constexpr double kDisagreementCoef[8][kDisagreementFeatureCount] = {
    {-0.334, +0.091, +0.014, -0.043, -0.010, +0.070, -0.004, +0.168, +0.049, -0.140, -0.121, -0.013},
    {-0.321, +0.077, +0.016, -0.079, -0.013, +0.030, +0.067, +0.130, +0.032, -0.159, -0.130, -0.014},
    {+0.434, +0.074, +0.084, +0.004, -0.053, -0.015, +0.020, +0.048, +0.007, +0.051, +0.048, -0.036},
    {+0.451, +0.102, +0.106, +0.011, -0.039, +0.005, -0.005, +0.069, +0.004, +0.034, +0.050, -0.028},
    {+0.461, +0.094, +0.096, +0.033, -0.046, -0.020, -0.002, +0.067, +0.013, +0.036, +0.024, -0.033},
    {+0.123, +0.076, +0.136, +0.001, +0.007, +0.010, +0.112, -0.063, +0.018, +0.044, +0.056, -0.029},
    {+0.078, +0.062, -0.001, +0.019, -0.029, -0.013, -0.151, +0.227, +0.015, -0.052, -0.100, -0.052},
    {+0.044, +0.235, +0.060, +0.004, -0.002, +0.068, +0.127, -0.093, -0.003, -0.009, +0.048, +0.009},
};
// The scene part: mean of kDisagreementCoef over the 8 slots.
constexpr std::array<double, kDisagreementFeatureCount> MeanOverSlots() {
  std::array<double, kDisagreementFeatureCount> m{};
  for (const auto& row : kDisagreementCoef) {
    for (int j = 0; j < kDisagreementFeatureCount; ++j) m[j] += row[j] / 8.0;
  }
  return m;
}
inline constexpr std::array<double, kDisagreementFeatureCount> kDisagreementCommonCoef = MeanOverSlots();

}  // namespace grace::data::twin_model
