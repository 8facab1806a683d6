// Logistic regression: L2-regularised, trained by liblinear (solver L2R_LR,
// the one scikit-learn's solver="liblinear" calls), bias term as an extra
// constant feature (intercept_scaling 1, regularised like the weights, as in
// liblinear). Prediction is a dot product done here, so it is thread-safe and
// exact after a save/load round trip.
#include <cmath>
#include <mutex>

#include <linear.h>

#include "common/ml/gate/gate_families.h"

namespace grace::ml::internal {
namespace {

void Quiet(const char*) {}

class LogisticRegression final : public Classifier {
 public:
  LogisticRegression(double c, double tolerance) : c_(c), tolerance_(tolerance) {}
  GateFamily family() const override { return GateFamily::kLr; }

  Status Fit(const Eigen::MatrixXd& x, std::span<const int> y, const FitOptions& options) override {
    static std::once_flag quiet;
    std::call_once(quiet, [] { set_print_string_function(&Quiet); });
    const int n = static_cast<int>(x.rows());
    const int d = static_cast<int>(x.cols());
    // Row i: d features, the bias feature (index d+1, value 1), terminator.
    std::vector<feature_node> nodes(static_cast<size_t>(n) * (d + 2));
    std::vector<feature_node*> rows(n);
    std::vector<double> labels(n);
    for (int i = 0; i < n; ++i) {
      feature_node* row = &nodes[static_cast<size_t>(i) * (d + 2)];
      for (int j = 0; j < d; ++j) row[j] = {j + 1, x(i, j)};
      row[d] = {d + 1, 1.0};
      row[d + 1] = {-1, 0.0};
      rows[i] = row;
      labels[i] = y[i];
    }
    problem prob{};
    prob.l = n;
    prob.n = d + 1;
    prob.y = labels.data();
    prob.x = rows.data();
    prob.bias = 1.0;
    const std::array<double, 2> w = ClassWeights(y, options.balanced_class_weights);
    int weight_label[2] = {0, 1};
    double weight[2] = {w[0], w[1]};
    parameter param{};
    param.solver_type = L2R_LR;
    param.eps = tolerance_;
    param.C = c_;
    param.nr_weight = 2;
    param.weight_label = weight_label;
    param.weight = weight;
    param.p = 0.1;
    param.init_sol = nullptr;
    if (const char* err = check_parameter(&prob, &param)) return InvalidArgument(std::string("liblinear: ") + err);
    model* m = train(&prob, &param);
    if (m == nullptr) return Internal("liblinear train failed");
    // Decision value w.x > 0 means label[0]; orient it towards "uncertain".
    const double sign = m->label[0] == 1 ? 1.0 : -1.0;
    coef_.resize(d);
    for (int j = 0; j < d; ++j) coef_[j] = sign * m->w[j];
    intercept_ = sign * m->w[d] * prob.bias;
    free_and_destroy_model(&m);
    return Status::Ok();
  }

  std::vector<int> PredictLabel(const Eigen::MatrixXd& x) const override {
    const Eigen::VectorXd logit = Logits(x);
    std::vector<int> out(x.rows());
    for (Eigen::Index i = 0; i < x.rows(); ++i) out[i] = logit[i] > 0 ? 1 : 0;
    return out;
  }

  std::vector<double> PredictProbability(const Eigen::MatrixXd& x) const override {
    const Eigen::VectorXd logit = Logits(x);
    std::vector<double> out(x.rows());
    for (Eigen::Index i = 0; i < x.rows(); ++i) out[i] = 1.0 / (1.0 + std::exp(-logit[i]));
    return out;
  }

  nlohmann::json SavePayload() const override {
    return {{"library", "liblinear"},
            {"library_version", LIBLINEAR_VERSION},
            {"solver", "L2R_LR"},
            {"coefficients", std::vector<double>(coef_.data(), coef_.data() + coef_.size())},
            {"intercept", intercept_}};
  }

  Status LoadPayload(const nlohmann::json& payload, int feature_count) override {
    GRACE_RETURN_IF_ERROR(RequireKeys(payload, {"coefficients", "intercept"}, "lr payload"));
    try {
      const auto coef = payload["coefficients"].get<std::vector<double>>();
      if (static_cast<int>(coef.size()) != feature_count) {
        return InvalidArgument("lr payload has " + std::to_string(coef.size()) + " coefficients, expected " +
                               std::to_string(feature_count));
      }
      coef_ = Eigen::Map<const Eigen::VectorXd>(coef.data(), feature_count);
      intercept_ = payload["intercept"].get<double>();
    } catch (const nlohmann::json::exception& e) {
      return InvalidArgument(std::string("lr payload: ") + e.what());
    }
    return Status::Ok();
  }

 private:
  Eigen::VectorXd Logits(const Eigen::MatrixXd& x) const { return (x * coef_).array() + intercept_; }

  double c_;
  double tolerance_;
  Eigen::VectorXd coef_;
  double intercept_ = 0;
};

}  // namespace

StatusOr<std::unique_ptr<Classifier>> MakeLogisticRegression(const HyperParams& params) {
  ParamReader r("lr", params);
  const double c = r.Number("C", 1.0, 1e-8, 1e8);
  // scikit-learn's LogisticRegression tol default.
  const double tol = r.Number("tol", 1e-4, 1e-12, 1.0);
  GRACE_RETURN_IF_ERROR(r.Finish());
  return std::unique_ptr<Classifier>(new LogisticRegression(c, tol));
}

}  // namespace grace::ml::internal
