#include "common/ml/gate/rbf_kernel.h"

#include <algorithm>
#include <bit>
#include <cstdint>

namespace grace::ml {
namespace {

// exp(t) for t <= 0, single precision, as straight-line arithmetic so that
// the loop around it vectorises: t = n ln2 + r with |r| <= ln2/2, exp(r) by
// its degree-6 Taylor polynomial (relative error < 2e-7 on that range, the
// size of float rounding), 2^n by building the exponent bits. t is clamped
// at -87 (exp = 1.6e-38) so the exponent stays a normal float.
[[gnu::always_inline]] inline float ExpNonPositive(float t) {
  t = t < -87.0f ? -87.0f : t;
  // Adding and subtracting 1.5 * 2^23 rounds to the nearest integer in plain
  // float arithmetic (no rounding instruction needed on the baseline).
  const float n = (t * 1.44269504f + 12582912.0f) - 12582912.0f;
  const float r = t - n * 0.693359375f + n * 2.12194440e-4f;  // ln2 in two parts
  float p = 1.0f / 720;
  p = p * r + 1.0f / 120;
  p = p * r + 1.0f / 24;
  p = p * r + 1.0f / 6;
  p = p * r + 0.5f;
  p = p * r + 1.0f;
  p = p * r + 1.0f;
  const int32_t bits = (static_cast<int32_t>(n) + 127) << 23;
  return p * std::bit_cast<float>(bits);
}

struct Kernel {
  const float* support_by_feature;
  const float* coef;
  int padded;
  int features;
  float gamma;
};

// One scene: distances to every support vector, feature by feature, then the
// kernel values and their weighted sum. dist is scratch of `padded` floats.
[[gnu::always_inline]] inline double DecideOne(const Kernel& k, const double* x, float* dist) {
  const int l = k.padded;
  for (int i = 0; i < l; ++i) dist[i] = 0.0f;
  for (int j = 0; j < k.features; ++j) {
    const float xj = static_cast<float>(x[j]);
    const float* s = k.support_by_feature + static_cast<size_t>(j) * l;
    for (int i = 0; i < l; ++i) {
      const float diff = xj - s[i];
      dist[i] += diff * diff;
    }
  }
  for (int i = 0; i < l; ++i) dist[i] = ExpNonPositive(-k.gamma * dist[i]);
  // 16 running sums (one vector register or two) keep the loop vectorised
  // without reassociating a single sum; they are added in double.
  float acc[16] = {};
  for (int start = 0; start < l; start += 16) {
    for (int q = 0; q < 16; ++q) acc[q] += k.coef[start + q] * dist[start + q];
  }
  double total = 0;
  for (float a : acc) total += a;
  return total;
}

// x: rows x d, column-major (Eigen's default), so a row is strided: copy it.
[[gnu::always_inline]] inline void DecideAll(const Kernel& k, const Eigen::MatrixXd& x, double* out) {
  thread_local std::vector<float> dist;
  thread_local std::vector<double> row;
  dist.resize(static_cast<size_t>(k.padded));
  row.resize(static_cast<size_t>(k.features));
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    for (int j = 0; j < k.features; ++j) row[j] = x(r, j);
    out[r] = DecideOne(k, row.data(), dist.data());
  }
}

[[gnu::target("avx2,fma")]] void DecideAllAvx2(const Kernel& k, const Eigen::MatrixXd& x, double* out) {
  DecideAll(k, x, out);
}

void DecideAllBaseline(const Kernel& k, const Eigen::MatrixXd& x, double* out) { DecideAll(k, x, out); }

bool HasAvx2() {
  static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return has;
}

}  // namespace

RbfExpansion::RbfExpansion(const Eigen::MatrixXd& support, const Eigen::VectorXd& coef, double gamma, double rho)
    : vectors_(static_cast<int>(support.rows())),
      padded_((static_cast<int>(support.rows()) + 15) / 16 * 16),
      features_(static_cast<int>(support.cols())),
      gamma_(static_cast<float>(gamma)),
      rho_(rho) {
  support_by_feature_.assign(static_cast<size_t>(features_) * padded_, 0.0f);
  coef_.assign(static_cast<size_t>(padded_), 0.0f);
  for (int i = 0; i < vectors_; ++i) {
    coef_[i] = static_cast<float>(coef[i]);
    for (int j = 0; j < features_; ++j) {
      support_by_feature_[static_cast<size_t>(j) * padded_ + i] = static_cast<float>(support(i, j));
    }
  }
}

const char* RbfExpansion::Variant() { return HasAvx2() ? "avx2" : "baseline"; }

Eigen::VectorXd RbfExpansion::Decision(const Eigen::MatrixXd& x) const {
  Eigen::VectorXd out(x.rows());
  if (vectors_ == 0) {
    out.setConstant(-rho_);
    return out;
  }
  const Kernel k{support_by_feature_.data(), coef_.data(), padded_, features_, gamma_};
  if (HasAvx2()) {
    DecideAllAvx2(k, x, out.data());
  } else {
    DecideAllBaseline(k, x, out.data());
  }
  out.array() -= rho_;
  return out;
}

Eigen::VectorXd RbfDecisionReference(const Eigen::MatrixXd& support, const Eigen::VectorXd& coef, double gamma,
                                     double rho, const Eigen::MatrixXd& x) {
  Eigen::VectorXd out(x.rows());
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    const Eigen::VectorXd d2 = (support.rowwise() - x.row(r)).rowwise().squaredNorm();
    out[r] = (-gamma * d2.array()).exp().matrix().dot(coef) - rho;
  }
  return out;
}

}  // namespace grace::ml
