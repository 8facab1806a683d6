#include "common/eval/weak_labels.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/data/stats.h"
#include "common/eval/kmeans.h"

namespace grace::eval {

StatusOr<Eigen::MatrixXd> SceneScoreVariances(const data::Dataset& dataset) {
  const int slots = dataset.slot_count();
  for (size_t a = 0; a < dataset.annotations.size(); ++a) {
    const data::Annotation& ann = dataset.annotations[a];
    if (ann.scene_index < 0 || ann.scene_index >= static_cast<int>(dataset.scenes.size())) {
      return InvalidArgument("annotations[" + std::to_string(a) + "].scene_index " +
                             std::to_string(ann.scene_index) + " out of range (" +
                             std::to_string(dataset.scenes.size()) + " scenes)");
    }
    if (static_cast<int>(ann.scores.size()) != slots) {
      return InvalidArgument("annotations[" + std::to_string(a) + "] has " + std::to_string(ann.scores.size()) +
                             " scores, dataset has " + std::to_string(slots) + " slots");
    }
  }
  if (dataset.scenes.size() < 2) return InvalidArgument("weak labels need at least 2 scenes");
  // The data layer's definition (ddof = 1; a single-annotation scene has
  // variance 0), shared with every other user of V_x.
  const std::vector<std::vector<double>> v = data::PerSceneActionVariance(dataset);
  Eigen::MatrixXd out(static_cast<Eigen::Index>(v.size()), slots);
  for (size_t s = 0; s < v.size(); ++s) {
    for (int j = 0; j < slots; ++j) out(s, j) = v[s][j];
  }
  return out;
}

StatusOr<WeakLabels> ComputeWeakLabelsFromVariances(const Eigen::MatrixXd& variances, int restarts,
                                                    uint64_t seed) {
  KMeansOptions options;
  options.k = 2;
  options.restarts = restarts;
  options.seed = seed;
  StatusOr<KMeansResult> km = KMeansPlusPlus(variances, options);
  if (!km.ok()) return km.status().WithContext("weak labels");
  // Certain = the centroid with the lower mean variance.
  const int uncertain = km->centroids.row(1).mean() > km->centroids.row(0).mean() ? 1 : 0;
  WeakLabels out;
  out.inertia = km->inertia;
  out.centroids.resize(2, variances.cols());
  out.centroids.row(0) = km->centroids.row(1 - uncertain);
  out.centroids.row(1) = km->centroids.row(uncertain);
  out.label.resize(variances.rows());
  double sum[2] = {0, 0}, sum_sq[2] = {0, 0};
  for (Eigen::Index s = 0; s < variances.rows(); ++s) {
    const int label = km->assignment[s] == uncertain ? 1 : 0;
    out.label[s] = label;
    const double mean_log = (variances.row(s).array() + kLogVarianceEpsilon).log().mean();
    ++out.count[label];
    sum[label] += mean_log;
    sum_sq[label] += mean_log * mean_log;
  }
  for (int c = 0; c < 2; ++c) {
    if (out.count[c] == 0) continue;
    out.mean_log_var[c] = sum[c] / out.count[c];
    out.std_log_var[c] = std::sqrt(std::max(0.0, sum_sq[c] / out.count[c] - out.mean_log_var[c] * out.mean_log_var[c]));
  }
  out.variances = variances;
  return out;
}

StatusOr<WeakLabels> ComputeWeakLabels(const data::Dataset& dataset, int restarts, uint64_t seed) {
  StatusOr<Eigen::MatrixXd> v = SceneScoreVariances(dataset);
  if (!v.ok()) return v.status().WithContext("weak labels");
  return ComputeWeakLabelsFromVariances(*v, restarts, seed);
}

}  // namespace grace::eval
