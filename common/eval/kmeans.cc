#include "common/eval/kmeans.h"

#include <cmath>
#include <limits>
#include <random>
#include <string>

namespace grace::eval {
namespace {

// Squared distance from every point to every centroid: n x k.
Eigen::MatrixXd SquaredDistances(const Eigen::MatrixXd& points, const Eigen::MatrixXd& centroids) {
  Eigen::MatrixXd d(points.rows(), centroids.rows());
  for (Eigen::Index c = 0; c < centroids.rows(); ++c) {
    d.col(c) = (points.rowwise() - centroids.row(c)).rowwise().squaredNorm();
  }
  return d;
}

// k-means++ seeding: first centre uniform, each next one drawn with
// probability proportional to the squared distance to the nearest chosen
// centre.
Eigen::MatrixXd SeedPlusPlus(const Eigen::MatrixXd& points, int k, std::mt19937_64& rng) {
  const Eigen::Index n = points.rows();
  Eigen::MatrixXd centroids(k, points.cols());
  std::uniform_int_distribution<Eigen::Index> first(0, n - 1);
  centroids.row(0) = points.row(first(rng));
  Eigen::VectorXd nearest = (points.rowwise() - centroids.row(0)).rowwise().squaredNorm();
  for (int c = 1; c < k; ++c) {
    const double total = nearest.sum();
    Eigen::Index chosen = 0;
    if (total <= 0) {
      chosen = first(rng);  // all points coincide with chosen centres
    } else {
      std::uniform_real_distribution<double> u(0.0, total);
      double r = u(rng);
      for (chosen = 0; chosen < n - 1; ++chosen) {
        r -= nearest[chosen];
        if (r <= 0) break;
      }
    }
    centroids.row(c) = points.row(chosen);
    nearest = nearest.cwiseMin((points.rowwise() - centroids.row(c)).rowwise().squaredNorm());
  }
  return centroids;
}

KMeansResult Lloyd(const Eigen::MatrixXd& points, Eigen::MatrixXd centroids, const KMeansOptions& options,
                   double tolerance) {
  const Eigen::Index n = points.rows();
  const int k = static_cast<int>(centroids.rows());
  KMeansResult result;
  result.assignment.assign(n, 0);
  for (int it = 1; it <= options.max_iterations; ++it) {
    const Eigen::MatrixXd d = SquaredDistances(points, centroids);
    for (Eigen::Index i = 0; i < n; ++i) d.row(i).minCoeff(&result.assignment[i]);
    Eigen::MatrixXd next = Eigen::MatrixXd::Zero(k, points.cols());
    std::vector<int> count(k, 0);
    for (Eigen::Index i = 0; i < n; ++i) {
      next.row(result.assignment[i]) += points.row(i);
      ++count[result.assignment[i]];
    }
    for (int c = 0; c < k; ++c) {
      // An emptied cluster keeps its old centre (rare with ++ seeding).
      next.row(c) = count[c] > 0 ? Eigen::RowVectorXd(next.row(c) / count[c]) : Eigen::RowVectorXd(centroids.row(c));
    }
    const double shift = (next - centroids).squaredNorm();
    centroids = std::move(next);
    result.iterations = it;
    if (shift <= tolerance) break;
  }
  // Final assignment and inertia against the final centroids.
  const Eigen::MatrixXd d = SquaredDistances(points, centroids);
  result.inertia = 0;
  for (Eigen::Index i = 0; i < n; ++i) result.inertia += d.row(i).minCoeff(&result.assignment[i]);
  result.centroids = std::move(centroids);
  return result;
}

}  // namespace

StatusOr<KMeansResult> KMeansPlusPlus(const Eigen::MatrixXd& points, const KMeansOptions& options) {
  if (options.k < 1) return InvalidArgument("k-means: k must be >= 1, got " + std::to_string(options.k));
  if (points.rows() < options.k) {
    return InvalidArgument("k-means: need at least k=" + std::to_string(options.k) + " points, got " +
                           std::to_string(points.rows()));
  }
  if (!points.allFinite()) return InvalidArgument("k-means: points contain NaN or infinity");
  if (options.restarts < 1) return InvalidArgument("k-means: restarts must be >= 1");
  // scikit-learn scales tol by the mean per-feature variance of the data.
  const Eigen::RowVectorXd mean = points.colwise().mean();
  const double mean_variance =
      points.cols() == 0 ? 0.0 : (points.rowwise() - mean).array().square().colwise().mean().mean();
  const double tolerance = options.tolerance * mean_variance;

  std::mt19937_64 rng(options.seed);
  KMeansResult best;
  best.inertia = std::numeric_limits<double>::infinity();
  for (int r = 0; r < options.restarts; ++r) {
    KMeansResult run = Lloyd(points, SeedPlusPlus(points, options.k, rng), options, tolerance);
    if (run.inertia < best.inertia) best = std::move(run);
  }
  return best;
}

}  // namespace grace::eval
