// Score evaluation (DESIGN.md 1.3-1.5): LLM scores against human scores
// (Table II), and the score models of Table III -- from scene features (the
// MLP of Tjomsland et al., a training-mean reference) and correcting LLM
// scores (raw LLM, AE, VAE, DAE, GRACE, GRACE+N) -- under one nested,
// scene-grouped cross-validation.
//
// Protocol (choices the paper leaves open are recorded in the JSON output):
// - Outer: GroupKFold over annotations grouped by scene, k = 5, seed.
// - Inner: GroupKFold (k = 5, seed + 1 + outer) over the outer training
//   part; inner fold 0 is the validation set that drives ReduceLROnPlateau,
//   early stopping and the choice of the epoch (best validation loss).
//   With a grid of more than one point, each point is trained on the first
//   `inner_rounds` inner splits and the point with the lowest mean
//   validation loss is kept (its inner-fold-0 model is tested).
// - Metrics on the outer test folds: RMSE per fold (mean and population std
//   over the 5 folds), PCC and CCC over all (annotation, action) pairs.
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/data/dataset.h"
#include "common/data/llm_results.h"
#include "common/ml/grace_model.h"
#include "common/ml/nn/autoencoder.h"
#include "common/ml/nn/trainer.h"
#include "common/ml/regression_metrics.h"

namespace grace::ml {

// LLM expected scores per scene and slot (empty vector: no output for the
// scene).
struct LlmScores {
  std::string name;       // "flan-t5-xxl (real)", "gpt-4o (simulated)"
  bool synthetic = false;
  std::vector<std::vector<double>> per_scene;
  int scenes_with_scores() const;
};

// From a MANNERS-DB result file: per row, the expected score with the
// probabilities renormalised (renormalize) or as stored. Rows whose scene is
// not in the dataset are NOT_FOUND; a scene must get all its slots.
StatusOr<LlmScores> LlmScoresFromResults(const data::Dataset& dataset, const std::vector<data::LlmResultRow>& rows,
                                         std::string name, bool renormalize = true);
// From a simulated-LLM preset, for every scene.
StatusOr<LlmScores> LlmScoresFromPreset(const data::Dataset& dataset, const std::string& preset);

// Table II.
struct LlmEvalRow {
  std::string subset;  // "whole", "uncertain", "certain"
  int scenes = 0;
  RegressionScores scores;
};
struct LlmEvaluation {
  std::string llm;
  bool synthetic = false;
  std::vector<LlmEvalRow> rows;
  // Zhang et al.: per scene x action, the mean human score vs the expected
  // score; RMSE over those pairs. Renormalised (the published numbers) and
  // with the probabilities as stored, when raw scores are given.
  double scene_mean_rmse = 0;
  std::optional<double> scene_mean_rmse_raw;
  int scene_action_pairs = 0;
  nlohmann::json ToJson() const;
};

// weak_labels: per scene of the dataset, 0 certain / 1 uncertain (empty:
// whole data only). raw (optional) the stored-probability scores.
LlmEvaluation EvaluateLlm(const data::Dataset& dataset, const LlmScores& llm, const std::vector<int>& weak_labels,
                          const LlmScores* raw = nullptr, uint64_t fold_seed = 0);

// Table III.
enum class Approach { kTrainMean, kMlp, kRawLlm, kAe, kVae, kDae, kGrace, kGraceN };
std::string_view ApproachName(Approach a);
StatusOr<Approach> ParseApproach(std::string_view name);
bool UsesLlm(Approach a);
bool NeedsExplanations(Approach a);

struct GridPoint {
  double lr = 1e-3;
  int latent = 32;
  nlohmann::json ToJson() const { return {{"lr", lr}, {"latent", latent}}; }
};
// "paper": the paper's grid-search result only (256, 64, latent 32, lr 1e-3);
// "small": latent {16, 32} x lr {1e-3, 3e-4}.
StatusOr<std::vector<GridPoint>> NamedGrid(const std::string& name);

struct EvalOptions {
  int outer_folds = 5;
  int inner_folds = 5;
  int inner_rounds = 1;
  uint64_t seed = 0;
  std::vector<GridPoint> grid = {GridPoint{}};
  std::string grid_name = "paper";
  nn::TrainOptions train;  // lr is overridden by the grid point
  // Progress: called after every trained model (approach, outer fold).
  std::function<void(const std::string& what)> on_model;
  std::function<void(int epoch, double train_loss, double val_loss, double lr)> on_epoch;
};

struct ApproachResult {
  Approach approach;
  std::string llm;  // empty for feature-based approaches
  int scenes = 0;
  int annotations = 0;
  RegressionScores scores;
  std::vector<double> fold_rmse;
  std::vector<nlohmann::json> fold_details;  // epochs, best epoch, chosen grid point
  nlohmann::json ToJson() const;
};

// Runs one approach. llm may be null for feature-based approaches; for the
// others only scenes with LLM scores take part.
StatusOr<ApproachResult> EvaluateApproach(const data::Dataset& dataset, const LlmScores* llm, Approach approach,
                                          const EvalOptions& options);

// Several approaches at once on a pool of `threads`, one task per (approach,
// outer fold), the most expensive tasks first. Each fold has its own seeds,
// so the results are identical to EvaluateApproach one by one, in any
// thread count. One result per job, in job order.
struct ApproachJob {
  Approach approach;
  const LlmScores* llm = nullptr;  // null for feature-based approaches
};
std::vector<StatusOr<ApproachResult>> EvaluateApproaches(const data::Dataset& dataset,
                                                         const std::vector<ApproachJob>& jobs,
                                                         const EvalOptions& options, int threads);

// The protocol and architecture choices, for JSON outputs and artifacts.
nlohmann::json ProtocolJson(const EvalOptions& options);
nn::AeConfig ConfigFor(Approach approach, int slots, const GridPoint& point);

// One trained corrector on all scenes with LLM scores (a grouped 20%
// validation split for early stopping), wrapped as an artifact.
struct TrainAeOptions {
  Approach approach = Approach::kGrace;
  nn::TrainOptions train;
  GridPoint point;
  uint64_t seed = 0;
};
StatusOr<std::unique_ptr<GraceModel>> TrainCorrector(const data::Dataset& dataset, const LlmScores& llm,
                                                     const TrainAeOptions& options);

// Fingerprint of the data a model saw (scenes, scores, labels, LLM scores):
// FNV-1a 64, hex.
std::string TrainingDataHash(const data::Dataset& dataset, const LlmScores* llm, const std::vector<int>& annotations);

// Per-annotation CSV with the folds of EvaluateApproach (for the PyTorch
// reference): scene_id, outer, inner_0..inner_{k-1} (inner fold when the
// outer fold k is tested elsewhere, -1 when this row is in the test fold),
// llm_1..n, human_1..n, label_1..7.
Status ExportFolds(const data::Dataset& dataset, const LlmScores& llm, const EvalOptions& options,
                   const std::string& path);

}  // namespace grace::ml
