// K-means with k-means++ seeding (Arthur & Vassilvitskii 2007), several
// seeded restarts, the run with the lowest inertia wins. Used for the weak
// certainty labels (docs/METHOD.md 1.1).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Dense>

#include "common/core/status.h"

namespace grace::eval {

struct KMeansOptions {
  int k = 2;
  int restarts = 10;       // independent k-means++ initialisations
  int max_iterations = 300;
  // Lloyd iterations stop when the centroids move less than this (squared
  // Frobenius norm of the shift, relative to the data's mean variance), as
  // scikit-learn's tol.
  double tolerance = 1e-4;
  uint64_t seed = 0;
};

struct KMeansResult {
  Eigen::MatrixXd centroids;    // k x d
  std::vector<int> assignment;  // per point, index of the nearest centroid
  double inertia = 0;           // sum of squared distances to the nearest centroid
  int iterations = 0;           // of the winning restart
};

// points: n x d, one point per row. Needs n >= k and k >= 1.
StatusOr<KMeansResult> KMeansPlusPlus(const Eigen::MatrixXd& points, const KMeansOptions& options);

}  // namespace grace::eval
