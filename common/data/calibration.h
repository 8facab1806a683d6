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

struct LlmRowFit {
  double rmse = 0, rmse_std = 0, pcc = 0, ccc = 0;
  long pairs = 0;
};
struct LlmFit {
  std::string preset;
  // The simulated LLM's expected score vs every human score, all actions:
  // whole data and the weak-label clusters (UncertainClusterLabels).
  // rmse_std: population std over annotations of each annotation's RMSE over
  // its actions (what the paper's "RMSE (std)" most plausibly is; compared,
  // not bounded).
  LlmRowFit whole, uncertain, certain;
};
// labels: per scene 1 uncertain / 0 certain (empty: whole data only).
LlmFit FitSimLlm(const Dataset& dataset, const SimLlmPreset& preset, const std::vector<int>& labels = {});

// Fits a preset's belief parameters (shrink, bias, noise, temperature) to
// its Table II whole-data row on `dataset` (Nelder-Mead from the preset's
// current values, `iterations` steps, deterministic). The action bias sd and
// the targets are kept. What `grace data calibrate --fit-sim-llm` prints.
SimLlmPreset FitSimLlmPreset(const Dataset& dataset, const SimLlmPreset& start, int iterations = 160);

// The clusters' aleatoric statistic (docs/METHOD.md 1.1; the paper: "the mean
// of log variances of human scores for each scene"): per scene,
// mean over actions of ln(var_a + epsilon) (sample variance); mean and
// population std over the scenes of each cluster and of the whole data.
struct LogVarianceStats {
  double mean[3] = {0, 0, 0};  // certain, uncertain, whole
  double std[3] = {0, 0, 0};
};
LogVarianceStats ClusterLogVariance(const Dataset& dataset, const std::vector<int>& labels, double epsilon);

// One calibration check of `grace data calibrate`: the twin's value, the
// paper's (or real MANNERS-DB's) target, the bound |twin - target| <= bound,
// and whether the twin was fitted to it or predicts it.
struct CalibrationCheck {
  std::string name;
  double twin = 0, target = 0, bound = 0;
  bool passed = false;
  std::string kind;    // "fitted" or "prediction"
  std::string source;  // "paper Table II", "real MANNERS-DB", ...
};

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
  LogVarianceStats twin_log_variance;
  std::vector<LlmFit> llm;                       // SimLlmPresets() order
  std::vector<CalibrationCheck> checks;          // every bound, in report order
};

// The epsilon of ClusterLogVariance for the published statistics; see
// calibration.cc for why.
inline constexpr double kPaperLogVarianceEpsilon = 0.01;

// `twin` is a MANNERS-DB+ twin, `real` raw MANNERS-DB.
TwinCalibration CalibrateTwin(const Dataset& twin, const Dataset& real);
// Adds a check (computes passed).
void AddCheck(TwinCalibration& c, std::string name, double twin, double target, double bound, std::string kind,
              std::string source);
// Human-readable failed checks; empty when calibrated.
std::vector<std::string> CalibrationViolations(const TwinCalibration& c);
std::string FormatCalibration(const TwinCalibration& c);

}  // namespace grace::data
