// Weak certainty labels (docs/METHOD.md 1.1): per-scene sample variances of the
// human scores per action, k-means++ with k = 2, the centroid with the lower
// mean variance is "certain" (0), the other "uncertain" (1).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Dense>

#include "common/core/status.h"
#include "common/data/dataset.h"

namespace grace::eval {

// Added to every variance before the log in the aleatoric statistics, so a
// scene where all annotators agreed (variance 0) stays finite. 0.01 is below
// the smallest non-zero sample variance integer 1..5 scores can have with up
// to ~100 annotators (about 1/n), so it only affects exact zeros.
inline constexpr double kLogVarianceEpsilon = 1e-2;

struct WeakLabels {
  std::vector<int> label;      // per scene (Dataset::scenes order), 0 certain, 1 uncertain
  Eigen::MatrixXd centroids;   // 2 x slots; row 0 certain, row 1 uncertain
  double inertia = 0;
  // Aleatoric statistics per cluster (index = label): over the cluster's
  // scenes, the mean and the population std of the scene's mean natural-log
  // variance, mean_a log(var_a + kLogVarianceEpsilon).
  double mean_log_var[2] = {0, 0};
  double std_log_var[2] = {0, 0};
  int count[2] = {0, 0};
  // The clustered points: scenes x slots sample variances (ddof = 1).
  Eigen::MatrixXd variances;
};

// Per-scene, per-slot sample variance (ddof = 1) of the annotation scores
// (data::PerSceneActionVariance: a scene with one annotation has variance 0).
StatusOr<Eigen::MatrixXd> SceneScoreVariances(const data::Dataset& dataset);

// restarts: k-means++ initialisations (best inertia wins); seed fixes them.
StatusOr<WeakLabels> ComputeWeakLabels(const data::Dataset& dataset, int restarts = 10, uint64_t seed = 0);

// The same from a precomputed variance matrix (scenes x slots).
StatusOr<WeakLabels> ComputeWeakLabelsFromVariances(const Eigen::MatrixXd& variances, int restarts = 10,
                                                    uint64_t seed = 0);

}  // namespace grace::eval
