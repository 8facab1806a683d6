// What an (RMSE, PCC, CCC) triple says about the spread of the predictions
// behind it, without the predictions: the paper publishes only triples, and
// `grace reproduce` sets the paper's beside ours (README, "Reproducing the
// paper"). With pooled population moments (regression_metrics.h),
//   MSE = sy^2 + sp^2 - 2 rho sy sp + d^2,   d = mean_t - mean_p,
//   CCC = 2 rho sy sp / (sy^2 + sp^2 + d^2) = 2 rho sy sp / (MSE + 2 rho sy sp),
// so a triple fixes sy * sp = CCC MSE / (2 rho (1 - CCC)). Given the targets'
// std sy, that is the predictions' std sp and k = sp / sy; an MSE-optimal
// predictor has k = rho (its cov with the targets equals its variance). The
// offset d^2 the triple then implies cannot be negative, which bounds sy:
//   sy^2 in RMSE^2 / (2 (1 - CCC)) * (1 -+ sqrt(1 - (CCC / rho)^2)).
#pragma once

#include <span>
#include <vector>

#include "common/core/status.h"
#include "common/data/dataset.h"

namespace grace::eval {

struct TripleSpread {
  double sy_sp = 0;    // product of the targets' and the predictions' std
  double sp = 0;       // the predictions' std at the given sy
  double k = 0;        // sp / sy
  double offset2 = 0;  // (mean_t - mean_p)^2 implied at sy; < 0: no predictor gives this triple at this sy
};

// Errors (INVALID_ARGUMENT, naming the argument) unless rmse > 0,
// 0 < pcc <= 1, 0 < ccc < 1, ccc <= pcc (|CCC| <= |PCC| always) and sy > 0.
StatusOr<TripleSpread> SpreadFromTriple(double rmse, double pcc, double ccc, double sy);

// The target stds at which some predictor has this triple, widened to every
// triple within +-half_unit of each number (0.005 for the paper's two
// digits); triples of the box that no data can give are left out. Same
// errors as SpreadFromTriple for the triple itself, and for half_unit < 0.
struct StdRange {
  double lo = 0, hi = 0;
};
StatusOr<StdRange> PossibleTargetStd(double rmse, double pcc, double ccc, double half_unit = 0);

// Population std of the human scores of `annotations` (indices into
// dataset.annotations), pooled over every action slot: the sy of Table III's
// pooled metrics. 0 for an empty list.
double PooledScoreStd(const data::Dataset& dataset, std::span<const int> annotations);
// The same annotations' std within each action, root mean square over the
// actions: the sy that counts when a metric is averaged over actions.
double WithinActionScoreStd(const data::Dataset& dataset, std::span<const int> annotations);

}  // namespace grace::eval
