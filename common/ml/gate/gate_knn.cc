// k-nearest neighbours (brute force, Eigen): Minkowski p = 1 or 2, uniform
// or inverse-distance weights as scikit-learn's KNeighborsClassifier. The
// model is the standardised training set. P(uncertain) is the (weighted)
// share of uncertain neighbours; label = share > 0.5 (ties -> certain, as
// scikit-learn's argmax).
#include <algorithm>
#include <numeric>

#include "common/ml/gate/gate_families.h"

namespace grace::ml::internal {
namespace {

class Knn final : public Classifier {
 public:
  Knn(int k, bool distance_weights, int p) : k_(k), distance_weights_(distance_weights), p_(p) {}
  GateFamily family() const override { return GateFamily::kKnn; }

  Status Fit(const Eigen::MatrixXd& x, std::span<const int> y, const FitOptions&) override {
    train_ = x;
    labels_.assign(y.begin(), y.end());
    return Status::Ok();
  }

  std::vector<double> PredictProbability(const Eigen::MatrixXd& x) const override {
    const int n = static_cast<int>(train_.rows());
    const int k = std::min(k_, n);
    std::vector<double> out(x.rows(), 0.0);
    std::vector<double> dist(n);
    std::vector<int> order(n);
    for (Eigen::Index i = 0; i < x.rows(); ++i) {
      if (p_ == 2) {
        const Eigen::VectorXd d2 = (train_.rowwise() - x.row(i)).rowwise().squaredNorm();
        for (int t = 0; t < n; ++t) dist[t] = std::sqrt(d2[t]);
      } else {
        const Eigen::VectorXd d1 = (train_.rowwise() - x.row(i)).cwiseAbs().rowwise().sum();
        for (int t = 0; t < n; ++t) dist[t] = d1[t];
      }
      std::iota(order.begin(), order.end(), 0);
      // Stable on ties: the earlier training row wins, as a stable sort would.
      std::partial_sort(order.begin(), order.begin() + k, order.end(), [&](int a, int b) {
        return dist[a] < dist[b] || (dist[a] == dist[b] && a < b);
      });
      double w_total = 0, w_uncertain = 0;
      bool exact = false;
      if (distance_weights_) {
        for (int j = 0; j < k; ++j) exact = exact || dist[order[j]] == 0.0;
      }
      for (int j = 0; j < k; ++j) {
        const int t = order[j];
        double w = 1.0;
        if (distance_weights_) {
          // scikit-learn: with an exact match only the zero-distance
          // neighbours count.
          w = exact ? (dist[t] == 0.0 ? 1.0 : 0.0) : 1.0 / dist[t];
        }
        w_total += w;
        if (labels_[t] == 1) w_uncertain += w;
      }
      out[i] = w_total > 0 ? w_uncertain / w_total : 0.0;
    }
    return out;
  }

  nlohmann::json SavePayload() const override {
    nlohmann::json rows = nlohmann::json::array();
    for (Eigen::Index i = 0; i < train_.rows(); ++i) {
      std::vector<double> r(train_.cols());
      for (Eigen::Index j = 0; j < train_.cols(); ++j) r[j] = train_(i, j);
      rows.push_back(std::move(r));
    }
    return {{"library", "grace"}, {"training_rows", rows}, {"labels", labels_}};
  }

  Status LoadPayload(const nlohmann::json& payload, int feature_count) override {
    GRACE_RETURN_IF_ERROR(RequireKeys(payload, {"training_rows", "labels"}, "knn payload"));
    try {
      labels_ = payload["labels"].get<std::vector<int>>();
      const auto& rows = payload["training_rows"];
      if (!rows.is_array() || rows.size() != labels_.size() || rows.empty()) {
        return InvalidArgument("knn payload: " + std::to_string(rows.size()) + " rows but " +
                               std::to_string(labels_.size()) + " labels");
      }
      train_.resize(rows.size(), feature_count);
      for (size_t i = 0; i < rows.size(); ++i) {
        const auto r = rows[i].get<std::vector<double>>();
        if (static_cast<int>(r.size()) != feature_count) {
          return InvalidArgument("knn payload row " + std::to_string(i) + " has " + std::to_string(r.size()) +
                                 " values, expected " + std::to_string(feature_count));
        }
        for (int j = 0; j < feature_count; ++j) train_(i, j) = r[j];
      }
      for (int l : labels_) {
        if (l != 0 && l != 1) return InvalidArgument("knn payload: labels must be 0 or 1");
      }
    } catch (const nlohmann::json::exception& e) {
      return InvalidArgument(std::string("knn payload: ") + e.what());
    }
    return Status::Ok();
  }

 private:
  int k_;
  bool distance_weights_;
  int p_;
  Eigen::MatrixXd train_;
  std::vector<int> labels_;
};

}  // namespace

StatusOr<std::unique_ptr<Classifier>> MakeKnn(const HyperParams& params) {
  ParamReader r("knn", params);
  const int k = r.Integer("n_neighbors", 5, 1, 100000);
  static constexpr const char* kWeights[] = {"uniform", "distance"};
  const std::string weights = r.String("weights", "uniform", kWeights);
  const int p = r.Integer("p", 2, 1, 2);
  GRACE_RETURN_IF_ERROR(r.Finish());
  return std::unique_ptr<Classifier>(new Knn(k, weights == "distance", p));
}

}  // namespace grace::ml::internal
