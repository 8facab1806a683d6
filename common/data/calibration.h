// How close the MANNERS-DB+ twin is to real MANNERS-DB (docs/METHOD.md section 2
// bounds), computed from the datasets themselves.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/data/dataset.h"
#include "common/data/sim_llm/sim_llm.h"

namespace grace::data {

// Share of scenes in the uncertain cluster: k-means++ (k = 2, `restarts`
// seeded restarts, best inertia) on the per-scene per-action variance
// vectors; the centroid with the higher mean variance is uncertain.
// (A small local k-means: grace_data does not depend on grace_eval.)
double UncertainClusterShare(const Dataset& dataset, uint64_t seed = 0, int restarts = 10);
// Per-scene labels (1 = uncertain) from the same clustering.
std::vector<int> UncertainClusterLabels(const Dataset& dataset, uint64_t seed = 0, int restarts = 10);

struct LlmFit {
  std::string preset;
  double rmse = 0, pcc = 0;                // simulated LLM score vs every human score, all actions
  double target_rmse = 0, target_pcc = 0;
};
// The simulated LLM's expected score against each annotation's scores.
LlmFit FitSimLlm(const Dataset& dataset, const SimLlmPreset& preset);

// The twin's disagreement model fitted on a real dataset (twin.h,
// DisagreementLevel): per MANNERS-DB slot, a ridge regression (intercept
// not penalised, like scikit-learn's Ridge) of log(var + log_offset) of
// each scene's scores on the scene's DisagreementFeatures.
struct DisagreementFit {
  std::vector<double> feature_mean;               // over the real scenes
  std::vector<double> intercept;                  // [slot]
  std::vector<std::vector<double>> coefficients;  // [slot][feature]
};
DisagreementFit FitDisagreementModel(const Dataset& real, double ridge_alpha, double log_offset);

// Pearson correlation over scenes between the weak label (1 = uncertain,
// UncertainClusterLabels) and SceneDisagreement (the feature-derived
// disagreement score): how much the twin's uncertainty follows its scenes.
double WeakLabelDisagreementCorrelation(const Dataset& dataset, uint64_t seed = 0);

struct TwinCalibration {
  std::vector<std::string> slot_names;           // the 8 MANNERS-DB slots
  std::vector<double> twin_mean, twin_std;       // MannersDbView of the twin
  std::vector<double> real_mean, real_std;
  double twin_mean_variance = 0, real_mean_variance = 0;
  double twin_uncertain_share = 0, real_uncertain_share = 0;
  // Informational (no bound in docs/METHOD.md): WeakLabelDisagreementCorrelation.
  double twin_label_disagreement_correlation = 0, real_label_disagreement_correlation = 0;
  std::vector<LlmFit> llm;
};

// `twin` is a MANNERS-DB+ twin, `real` raw MANNERS-DB.
TwinCalibration CalibrateTwin(const Dataset& twin, const Dataset& real);
// Human-readable violations of the calibration bounds of docs/METHOD.md section 2; empty when calibrated.
std::vector<std::string> CalibrationViolations(const TwinCalibration& c);
std::string FormatCalibration(const TwinCalibration& c);

}  // namespace grace::data
