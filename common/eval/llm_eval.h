// Table II (docs/METHOD.md 1.3): LLM scores against human scores, on the whole
// data and per weak-label cluster, plus Zhang et al.'s scene-mean RMSE.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/data/dataset.h"
#include "common/eval/llm_scores.h"
#include "common/eval/regression_metrics.h"

namespace grace::eval {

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

}  // namespace grace::eval
