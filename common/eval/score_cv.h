// Table III's runner: each approach of approaches.h under the nested,
// scene-grouped cross-validation described there, on a pool of threads.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/core/status.h"
#include "common/data/dataset.h"
#include "common/eval/approaches.h"
#include "common/eval/llm_scores.h"
#include "common/eval/regression_metrics.h"

namespace grace::eval {

struct ApproachResult {
  Approach approach;
  std::string llm;  // empty for feature-based approaches
  int scenes = 0;
  int annotations = 0;
  RegressionScores scores;
  // RMSE, PCC and CCC of each action on its own, averaged over the actions:
  // one reading of the paper's undefined metrics (README, "Reproducing the
  // paper"); `scores` pools every (annotation, action) pair.
  double per_action_rmse = 0, per_action_pcc = 0, per_action_ccc = 0;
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

// Per-annotation CSV with the folds of EvaluateApproach (for the PyTorch
// reference): scene_id, outer, inner_0..inner_{k-1} (inner fold when the
// outer fold k is tested elsewhere, -1 when this row is in the test fold),
// llm_1..n, human_1..n, label_1..7.
Status ExportFolds(const data::Dataset& dataset, const LlmScores& llm, const EvalOptions& options,
                   const std::string& path);

}  // namespace grace::eval
