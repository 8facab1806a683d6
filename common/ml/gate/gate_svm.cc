// SVM with an RBF kernel, trained by libsvm (C-SVC, the solver scikit-learn's
// SVC wraps), balanced class weights as per-class C, Platt-scaled
// probabilities (libsvm's internal 5-fold CV, only when FitOptions asks for
// probabilities). After training the support vectors, coefficients, rho and
// Platt (A, B) are copied out; decision values are computed here with Eigen,
// so prediction is thread-safe and exact after a save/load round trip.
//
// Bagged SVM: scikit-learn's BaggingClassifier(SVC(class_weight="balanced"))
// (sklearn/ensemble/_bagging.py, 1.2):
// - n_estimators members (default 10), each on int(max_samples * n) rows
//   drawn with replacement (max_samples default 1.0), all features;
// - SVC accepts sample_weight, so BaggingClassifier fits every member on the
//   whole training set with weight = how often a row was drawn. For an SVM a
//   row drawn k times is the same dual problem as k copies of it (only the
//   sum of their alphas matters, bounded by k C), so we pass the copies to
//   the stock libsvm (which has no per-row weights);
// - SVC computes class_weight="balanced" from the y it is given, which is
//   the whole training set, not the bootstrap: the members use the training
//   set's class weights;
// - aggregation "vote" (default): SVC(probability=False) has no
//   predict_proba, so BaggingClassifier counts votes and predict takes the
//   argmax (a 5-5 tie goes to class 0, certain). "probability": the members
//   are SVC(probability=True) and predict is the argmax of the mean Platt
//   probability. In both cases PredictProbability is the mean member
//   probability (Platt when trained with probabilities).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <mutex>
#include <random>

#include <libsvm/svm.h>

#include "common/ml/gate/gate_families.h"
#include "common/ml/gate/rbf_kernel.h"

namespace grace::ml::internal {
namespace {

void Quiet(const char*) {}

// libsvm's probability CV shuffles with rand(): serialise those trainings and
// seed rand() so they are reproducible.
std::mutex& RandMutex() {
  static std::mutex mu;
  return mu;
}

double Sigmoid(double t) { return t >= 0 ? 1.0 / (1.0 + std::exp(-t)) : std::exp(t) / (1.0 + std::exp(t)); }

// One trained RBF SVM, oriented so a positive decision value means uncertain.
struct RbfSvm {
  double gamma = 0;
  Eigen::MatrixXd support;  // l x d
  Eigen::VectorXd coef;     // l
  double rho = 0;
  bool has_platt = false;
  double platt_a = 0, platt_b = 0;  // P(uncertain) = 1 / (1 + exp(A f + B))

  RbfExpansion expansion;  // built from the fields above by Finish()

  // After training or loading: the evaluator of the decision function.
  void Finish() { expansion = RbfExpansion(support, coef, gamma, rho); }
  Eigen::VectorXd Decision(const Eigen::MatrixXd& x) const { return expansion.Decision(x); }
  double Probability(double f) const {
    // libsvm's sigmoid_predict, in its numerically stable form.
    return has_platt ? Sigmoid(-(platt_a * f + platt_b)) : Sigmoid(f);
  }
  double Threshold() const { return Probability(0.0); }

  nlohmann::json ToJson() const {
    nlohmann::json sv = nlohmann::json::array();
    for (Eigen::Index i = 0; i < support.rows(); ++i) {
      std::vector<double> row(support.cols());
      for (Eigen::Index j = 0; j < support.cols(); ++j) row[j] = support(i, j);
      sv.push_back(std::move(row));
    }
    nlohmann::json j = {{"gamma", gamma},
                        {"support_vectors", sv},
                        {"dual_coef", std::vector<double>(coef.data(), coef.data() + coef.size())},
                        {"rho", rho}};
    if (has_platt) j["platt"] = {platt_a, platt_b};
    return j;
  }
  Status FromJson(const nlohmann::json& j, int d) {
    GRACE_RETURN_IF_ERROR(RequireKeys(j, {"gamma", "support_vectors", "dual_coef", "rho"}, "svm payload"));
    try {
      gamma = j["gamma"].get<double>();
      const auto c = j["dual_coef"].get<std::vector<double>>();
      const auto& sv = j["support_vectors"];
      if (!sv.is_array() || sv.size() != c.size()) {
        return InvalidArgument("svm payload: " + std::to_string(sv.size()) + " support vectors but " +
                               std::to_string(c.size()) + " coefficients");
      }
      support.resize(static_cast<Eigen::Index>(c.size()), d);
      for (size_t i = 0; i < c.size(); ++i) {
        const auto row = sv[i].get<std::vector<double>>();
        if (static_cast<int>(row.size()) != d) {
          return InvalidArgument("svm payload: support vector " + std::to_string(i) + " has " +
                                 std::to_string(row.size()) + " values, expected " + std::to_string(d));
        }
        for (int k = 0; k < d; ++k) support(i, k) = row[k];
      }
      coef = Eigen::Map<const Eigen::VectorXd>(c.data(), c.size());
      rho = j["rho"].get<double>();
      has_platt = j.contains("platt");
      if (has_platt) {
        platt_a = j["platt"].at(0).get<double>();
        platt_b = j["platt"].at(1).get<double>();
      }
      Finish();
    } catch (const nlohmann::json::exception& e) {
      return InvalidArgument(std::string("svm payload: ") + e.what());
    }
    return Status::Ok();
  }
};

struct SvmSettings {
  double c = 1.0;
  double gamma = 0.0;  // 0: 1 / (d * var(x)), scikit-learn's "scale"
  double tolerance = 1e-3;
  double cache_mb = 200;
};

// class_weight: per-class C multipliers (certain, uncertain).
StatusOr<RbfSvm> TrainRbfSvm(const Eigen::MatrixXd& x, std::span<const int> y, const SvmSettings& s,
                             const std::array<double, 2>& class_weight, const FitOptions& options) {
  static std::once_flag quiet;
  std::call_once(quiet, [] { svm_set_print_string_function(&Quiet); });
  const int n = static_cast<int>(x.rows());
  const int d = static_cast<int>(x.cols());
  std::vector<svm_node> nodes(static_cast<size_t>(n) * (d + 1));
  std::vector<svm_node*> rows(n);
  std::vector<double> labels(n);
  for (int i = 0; i < n; ++i) {
    svm_node* row = &nodes[static_cast<size_t>(i) * (d + 1)];
    for (int j = 0; j < d; ++j) row[j] = {j + 1, x(i, j)};
    row[d] = {-1, 0.0};
    rows[i] = row;
    labels[i] = y[i];
  }
  svm_problem prob{};
  prob.l = n;
  prob.y = labels.data();
  prob.x = rows.data();
  double gamma = s.gamma;
  if (gamma <= 0) {
    const double var = (x.array() - x.mean()).square().mean();
    gamma = var > 0 ? 1.0 / (d * var) : 1.0;
  }
  int weight_label[2] = {0, 1};
  double weight[2] = {class_weight[0], class_weight[1]};
  svm_parameter param{};
  param.svm_type = C_SVC;
  param.kernel_type = RBF;
  param.gamma = gamma;
  param.cache_size = s.cache_mb;
  param.eps = s.tolerance;
  param.C = s.c;
  param.nr_weight = 2;
  param.weight_label = weight_label;
  param.weight = weight;
  param.shrinking = 1;
  param.probability = options.probability ? 1 : 0;
  if (const char* err = svm_check_parameter(&prob, &param)) return InvalidArgument(std::string("libsvm: ") + err);
  svm_model* m = nullptr;
  if (options.probability) {
    std::lock_guard<std::mutex> lock(RandMutex());
    std::srand(static_cast<unsigned>(options.seed ^ (options.seed >> 32)));
    m = svm_train(&prob, &param);
  } else {
    m = svm_train(&prob, &param);
  }
  if (m == nullptr) return Internal("libsvm train failed");
  // libsvm's decision value is positive for label[0].
  const double sign = m->label[0] == 1 ? 1.0 : -1.0;
  RbfSvm out;
  out.gamma = gamma;
  out.support.resize(m->l, d);
  out.coef.resize(m->l);
  for (int i = 0; i < m->l; ++i) {
    out.support.row(i).setZero();
    for (const svm_node* p = m->SV[i]; p->index != -1; ++p) out.support(i, p->index - 1) = p->value;
    out.coef[i] = sign * m->sv_coef[0][i];
  }
  out.rho = sign * m->rho[0];
  if (options.probability && m->probA != nullptr && m->probB != nullptr) {
    out.has_platt = true;
    out.platt_a = m->probA[0];
    // P(label[0]) = 1/(1+exp(A f0 + B)); with f = sign f0 and
    // P(uncertain) = P(label[0]) or 1 - P(label[0]): B flips with the label.
    out.platt_b = sign * m->probB[0];
  }
  svm_free_and_destroy_model(&m);
  out.Finish();
  return out;
}

enum class Aggregation { kVote, kProbability };

class Svm final : public Classifier {
 public:
  Svm(SvmSettings s, bool bagging, int estimators, double max_samples, Aggregation aggregation)
      : settings_(s),
        bagging_(bagging),
        estimators_(estimators),
        max_samples_(max_samples),
        aggregation_(aggregation) {}
  GateFamily family() const override { return bagging_ ? GateFamily::kSvmBagging : GateFamily::kSvm; }

  Status Fit(const Eigen::MatrixXd& x, std::span<const int> y, const FitOptions& options) override {
    members_.clear();
    // Balanced weights from the rows given: for the bagged SVM that is the
    // whole training set, as SVC inside BaggingClassifier sees it.
    const std::array<double, 2> class_weight = ClassWeights(y, options.balanced_class_weights);
    if (!bagging_) {
      GRACE_ASSIGN_OR_RETURN(RbfSvm m, TrainRbfSvm(x, y, settings_, class_weight, options));
      members_.push_back(std::move(m));
      return Status::Ok();
    }
    std::mt19937_64 rng(options.seed ^ 0x62616767696e67ULL);
    const int n = static_cast<int>(x.rows());
    // int(max_samples * n) as BaggingClassifier, at least 2 rows.
    const int draw = std::max(2, static_cast<int>(max_samples_ * n));
    std::uniform_int_distribution<int> pick(0, n - 1);
    FitOptions member = options;
    if (aggregation_ == Aggregation::kProbability) member.probability = true;
    for (int e = 0; e < estimators_; ++e) {
      Eigen::MatrixXd xb(draw, x.cols());
      std::vector<int> yb(draw);
      int count[2] = {0, 0};
      for (int i = 0; i < draw; ++i) {
        const int r = pick(rng);
        xb.row(i) = x.row(r);
        yb[i] = y[r];
        ++count[yb[i]];
      }
      // A one-class bootstrap (scikit-learn's SVC would refuse it; with
      // hundreds of rows of each class it does not happen): redraw.
      if (count[0] == 0 || count[1] == 0) {
        --e;
        continue;
      }
      member.seed = options.seed + 7919ULL * (e + 1);
      GRACE_ASSIGN_OR_RETURN(RbfSvm m, TrainRbfSvm(xb, yb, settings_, class_weight, member));
      members_.push_back(std::move(m));
    }
    return Status::Ok();
  }

  std::vector<int> PredictLabel(const Eigen::MatrixXd& x) const override {
    std::vector<int> out(x.rows());
    if (aggregation_ == Aggregation::kProbability) {
      // argmax of the mean probability; a tie goes to class 0.
      const std::vector<double> p = PredictProbability(x);
      for (size_t i = 0; i < p.size(); ++i) out[i] = p[i] > 0.5 ? 1 : 0;
      return out;
    }
    Eigen::VectorXi votes = Eigen::VectorXi::Zero(x.rows());
    for (const RbfSvm& m : members_) votes += (m.Decision(x).array() > 0).cast<int>().matrix();
    for (Eigen::Index i = 0; i < x.rows(); ++i) out[i] = 2 * votes[i] > static_cast<int>(members_.size()) ? 1 : 0;
    return out;
  }

  std::vector<double> PredictProbability(const Eigen::MatrixXd& x) const override {
    std::vector<double> out(x.rows(), 0.0);
    for (const RbfSvm& m : members_) {
      const Eigen::VectorXd f = m.Decision(x);
      for (Eigen::Index i = 0; i < x.rows(); ++i) out[i] += m.Probability(f[i]) / members_.size();
    }
    return out;
  }

  double ProbabilityThreshold() const override {
    if (aggregation_ == Aggregation::kProbability) return 0.5;
    double t = 0;
    for (const RbfSvm& m : members_) t += m.Threshold() / members_.size();
    return t;
  }

  nlohmann::json SavePayload() const override {
    nlohmann::json members = nlohmann::json::array();
    for (const RbfSvm& m : members_) members.push_back(m.ToJson());
    return {{"library", "libsvm"}, {"library_version", LIBSVM_VERSION}, {"kernel", "rbf"}, {"members", members}};
  }

  Status LoadPayload(const nlohmann::json& payload, int feature_count) override {
    GRACE_RETURN_IF_ERROR(RequireKeys(payload, {"members"}, "svm payload"));
    const auto& members = payload["members"];
    if (!members.is_array() || members.empty()) return InvalidArgument("svm payload: 'members' must be a non-empty list");
    if (!bagging_ && members.size() != 1) return InvalidArgument("svm payload: a plain SVM has exactly one member");
    members_.clear();
    for (size_t i = 0; i < members.size(); ++i) {
      RbfSvm m;
      Status st = m.FromJson(members[i], feature_count);
      if (!st.ok()) return st.WithContext("member " + std::to_string(i));
      members_.push_back(std::move(m));
    }
    return Status::Ok();
  }

 private:
  SvmSettings settings_;
  bool bagging_;
  int estimators_;
  double max_samples_;
  Aggregation aggregation_;
  std::vector<RbfSvm> members_;
};

}  // namespace

StatusOr<std::unique_ptr<Classifier>> MakeSvm(const HyperParams& params, bool bagging) {
  ParamReader r(bagging ? "svm_bagging" : "svm", params);
  SvmSettings s;
  s.c = r.Number("C", 1.0, 1e-8, 1e8);
  s.gamma = r.Number("gamma", 0.0, 0.0, 1e6);
  s.tolerance = r.Number("tol", 1e-3, 1e-12, 1.0);
  int estimators = 1;
  double max_samples = 1.0;
  Aggregation aggregation = Aggregation::kVote;
  if (bagging) {
    // scikit-learn's BaggingClassifier defaults.
    estimators = r.Integer("n_estimators", 10, 1, 1000);
    max_samples = r.Number("max_samples", 1.0, 0.05, 1.0);
    static constexpr const char* kAggregations[] = {"vote", "probability"};
    aggregation = r.String("aggregation", "vote", kAggregations) == "probability" ? Aggregation::kProbability
                                                                                   : Aggregation::kVote;
  }
  GRACE_RETURN_IF_ERROR(r.Finish());
  return std::unique_ptr<Classifier>(new Svm(s, bagging, estimators, max_samples, aggregation));
}

}  // namespace grace::ml::internal
