// Multi-layer perceptron classifier in Eigen, following scikit-learn's
// MLPClassifier defaults (sklearn/neural_network/_multilayer_perceptron.py,
// 1.2): ReLU hidden layers, one logistic output unit with log loss (clipped
// at machine epsilon), Glorot-uniform initialisation of weights and biases
// with bound sqrt(6 / (fan_in + fan_out)) for every layer (scikit-learn picks
// the factor from the hidden activation, so the output layer gets 6 too),
// Adam (beta 0.9 / 0.999, eps 1e-8), L2 penalty alpha / 2 * ||W||^2 / batch,
// mini-batches of min(200, n) shuffled every epoch, at most max_iter epochs
// (200), no early stopping; training stops once the epoch's training loss
// has failed to improve on the best by tol for MORE than n_iter_no_change
// (10) epochs in a row, i.e. after 11 such epochs, as scikit-learn.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

#include "common/ml/gate/gate_families.h"

namespace grace::ml::internal {
namespace {

using Matrix = Eigen::MatrixXd;

struct MlpSettings {
  std::vector<int> hidden = {100};
  double alpha = 1e-4;
  double learning_rate = 1e-3;
  int batch_size = 200;
  int max_iter = 200;
  double tol = 1e-4;
  int n_iter_no_change = 10;
};

class Mlp final : public Classifier {
 public:
  explicit Mlp(MlpSettings s) : s_(std::move(s)) {}
  GateFamily family() const override { return GateFamily::kMlp; }

  Status Fit(const Eigen::MatrixXd& x, std::span<const int> y, const FitOptions& options) override {
    const int n = static_cast<int>(x.rows());
    std::mt19937_64 rng(options.seed ^ 0x6d6c70ULL);
    std::vector<int> sizes = {static_cast<int>(x.cols())};
    sizes.insert(sizes.end(), s_.hidden.begin(), s_.hidden.end());
    sizes.push_back(1);
    const size_t layers = sizes.size() - 1;
    w_.assign(layers, Matrix());
    b_.assign(layers, Eigen::RowVectorXd());
    for (size_t l = 0; l < layers; ++l) {
      const double factor = 6.0;  // scikit-learn: 2 only when the hidden activation is logistic
      const double bound = std::sqrt(factor / (sizes[l] + sizes[l + 1]));
      std::uniform_real_distribution<double> u(-bound, bound);
      w_[l].resize(sizes[l], sizes[l + 1]);
      b_[l].resize(sizes[l + 1]);
      for (Eigen::Index i = 0; i < w_[l].size(); ++i) w_[l].data()[i] = u(rng);
      for (Eigen::Index i = 0; i < b_[l].size(); ++i) b_[l][i] = u(rng);
    }
    std::vector<Matrix> mw(layers), vw(layers);
    std::vector<Eigen::RowVectorXd> mb(layers), vb(layers);
    for (size_t l = 0; l < layers; ++l) {
      mw[l] = vw[l] = Matrix::Zero(w_[l].rows(), w_[l].cols());
      mb[l] = vb[l] = Eigen::RowVectorXd::Zero(b_[l].size());
    }
    const int batch = std::clamp(s_.batch_size, 1, n);
    std::vector<int> order(n);
    std::iota(order.begin(), order.end(), 0);
    double best_loss = std::numeric_limits<double>::infinity();
    int no_improvement = 0;
    long step = 0;
    const double beta1 = 0.9, beta2 = 0.999, eps = 1e-8;
    std::vector<Matrix> act(layers + 1);
    for (int epoch = 0; epoch < s_.max_iter; ++epoch) {
      std::shuffle(order.begin(), order.end(), rng);
      double epoch_loss = 0;
      for (int start = 0; start < n; start += batch) {
        const int m = std::min(batch, n - start);
        act[0].resize(m, x.cols());
        Eigen::VectorXd target(m);
        for (int i = 0; i < m; ++i) {
          act[0].row(i) = x.row(order[start + i]);
          target[i] = y[order[start + i]];
        }
        Forward(act);
        const Eigen::VectorXd p = act[layers].col(0);
        // Log loss (clipped as scikit-learn) + L2 penalty.
        double loss = 0;
        for (int i = 0; i < m; ++i) {
          constexpr double kEps = std::numeric_limits<double>::epsilon();
          const double pi = std::clamp(p[i], kEps, 1 - kEps);
          loss -= target[i] * std::log(pi) + (1 - target[i]) * std::log(1 - pi);
        }
        loss /= m;
        double sq = 0;
        for (const Matrix& w : w_) sq += w.squaredNorm();
        loss += 0.5 * s_.alpha * sq / m;
        epoch_loss += loss * m;
        // Backward.
        Matrix delta = (p - target) / m;  // m x 1
        ++step;
        const double lr = s_.learning_rate * std::sqrt(1 - std::pow(beta2, step)) / (1 - std::pow(beta1, step));
        for (size_t l = layers; l-- > 0;) {
          const Matrix gw = act[l].transpose() * delta + (s_.alpha / m) * w_[l];
          const Eigen::RowVectorXd gb = delta.colwise().sum();
          if (l > 0) {
            delta = (delta * w_[l].transpose()).cwiseProduct((act[l].array() > 0).cast<double>().matrix());
          }
          mw[l] = beta1 * mw[l] + (1 - beta1) * gw;
          vw[l] = beta2 * vw[l] + (1 - beta2) * gw.cwiseProduct(gw);
          mb[l] = beta1 * mb[l] + (1 - beta1) * gb;
          vb[l] = beta2 * vb[l] + (1 - beta2) * gb.cwiseProduct(gb);
          w_[l] -= (lr * mw[l].array() / (vw[l].array().sqrt() + eps)).matrix();
          b_[l] -= (lr * mb[l].array() / (vb[l].array().sqrt() + eps)).matrix();
        }
      }
      epoch_loss /= n;
      if (!std::isfinite(epoch_loss)) return Internal("mlp training diverged (loss not finite)");
      if (epoch_loss > best_loss - s_.tol) {
        if (++no_improvement > s_.n_iter_no_change) break;
      } else {
        no_improvement = 0;
      }
      best_loss = std::min(best_loss, epoch_loss);
    }
    return Status::Ok();
  }

  std::vector<double> PredictProbability(const Eigen::MatrixXd& x) const override {
    std::vector<Matrix> act(w_.size() + 1);
    act[0] = x;
    Forward(act);
    return std::vector<double>(act.back().data(), act.back().data() + act.back().rows());
  }

  nlohmann::json SavePayload() const override {
    nlohmann::json layers = nlohmann::json::array();
    for (size_t l = 0; l < w_.size(); ++l) {
      nlohmann::json rows = nlohmann::json::array();
      for (Eigen::Index i = 0; i < w_[l].rows(); ++i) {
        std::vector<double> r(w_[l].cols());
        for (Eigen::Index j = 0; j < w_[l].cols(); ++j) r[j] = w_[l](i, j);
        rows.push_back(std::move(r));
      }
      layers.push_back({{"weights", rows}, {"bias", std::vector<double>(b_[l].data(), b_[l].data() + b_[l].size())}});
    }
    return {{"library", "grace"}, {"activation", "relu"}, {"output", "logistic"}, {"layers", layers}};
  }

  Status LoadPayload(const nlohmann::json& payload, int feature_count) override {
    GRACE_RETURN_IF_ERROR(RequireKeys(payload, {"layers"}, "mlp payload"));
    const auto& layers = payload["layers"];
    if (!layers.is_array() || layers.size() != s_.hidden.size() + 1) {
      return InvalidArgument("mlp payload: expected " + std::to_string(s_.hidden.size() + 1) + " layers");
    }
    std::vector<int> sizes = {feature_count};
    sizes.insert(sizes.end(), s_.hidden.begin(), s_.hidden.end());
    sizes.push_back(1);
    w_.assign(layers.size(), Matrix());
    b_.assign(layers.size(), Eigen::RowVectorXd());
    try {
      for (size_t l = 0; l < layers.size(); ++l) {
        GRACE_RETURN_IF_ERROR(RequireKeys(layers[l], {"weights", "bias"}, "mlp layer"));
        const auto& rows = layers[l]["weights"];
        const auto bias = layers[l]["bias"].get<std::vector<double>>();
        if (!rows.is_array() || static_cast<int>(rows.size()) != sizes[l] ||
            static_cast<int>(bias.size()) != sizes[l + 1]) {
          return InvalidArgument("mlp payload layer " + std::to_string(l) + " must be " + std::to_string(sizes[l]) +
                                 " x " + std::to_string(sizes[l + 1]));
        }
        w_[l].resize(sizes[l], sizes[l + 1]);
        for (int i = 0; i < sizes[l]; ++i) {
          const auto r = rows[i].get<std::vector<double>>();
          if (static_cast<int>(r.size()) != sizes[l + 1]) {
            return InvalidArgument("mlp payload layer " + std::to_string(l) + " row " + std::to_string(i) +
                                   " has " + std::to_string(r.size()) + " values");
          }
          for (int j = 0; j < sizes[l + 1]; ++j) w_[l](i, j) = r[j];
        }
        b_[l] = Eigen::Map<const Eigen::RowVectorXd>(bias.data(), bias.size());
      }
    } catch (const nlohmann::json::exception& e) {
      return InvalidArgument(std::string("mlp payload: ") + e.what());
    }
    return Status::Ok();
  }

 private:
  // act[0] holds the input; fills act[1..L], the last one the probability.
  void Forward(std::vector<Matrix>& act) const {
    const size_t layers = w_.size();
    for (size_t l = 0; l < layers; ++l) {
      act[l + 1] = act[l] * w_[l];
      act[l + 1].rowwise() += b_[l];
      if (l + 1 < layers) {
        act[l + 1] = act[l + 1].cwiseMax(0.0);
      } else {
        act[l + 1] = act[l + 1].unaryExpr([](double t) {
          return t >= 0 ? 1.0 / (1.0 + std::exp(-t)) : std::exp(t) / (1.0 + std::exp(t));
        });
      }
    }
  }

  MlpSettings s_;
  std::vector<Matrix> w_;
  std::vector<Eigen::RowVectorXd> b_;
};

}  // namespace

StatusOr<std::unique_ptr<Classifier>> MakeMlp(const HyperParams& params) {
  ParamReader r("mlp", params);
  MlpSettings s;
  s.hidden = r.IntegerList("hidden_layer_sizes", {100}, 1, 4096);
  s.alpha = r.Number("alpha", 1e-4, 0.0, 1e3);
  s.learning_rate = r.Number("learning_rate_init", 1e-3, 1e-7, 1.0);
  s.batch_size = r.Integer("batch_size", 200, 1, 1 << 20);
  s.max_iter = r.Integer("max_iter", 200, 1, 100000);
  s.tol = r.Number("tol", 1e-4, 0.0, 1.0);
  s.n_iter_no_change = r.Integer("n_iter_no_change", 10, 1, 100000);
  GRACE_RETURN_IF_ERROR(r.Finish());
  return std::unique_ptr<Classifier>(new Mlp(s));
}

}  // namespace grace::ml::internal
