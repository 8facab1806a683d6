#include "common/eval/regression_metrics.h"

#include <cassert>
#include <cmath>

namespace grace::eval {

double Mean(std::span<const double> v) {
  if (v.empty()) return 0.0;
  double s = 0.0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

double StdDev(std::span<const double> v) {
  if (v.empty()) return 0.0;
  const double m = Mean(v);
  double s = 0.0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size()));
}

double Rmse(std::span<const double> truth, std::span<const double> pred) {
  assert(truth.size() == pred.size());
  if (truth.empty()) return 0.0;
  double s = 0.0;
  for (size_t i = 0; i < truth.size(); ++i) s += (truth[i] - pred[i]) * (truth[i] - pred[i]);
  return std::sqrt(s / static_cast<double>(truth.size()));
}

namespace {
struct Moments {
  double mt = 0, mp = 0, vt = 0, vp = 0, cov = 0;
};
Moments ComputeMoments(std::span<const double> t, std::span<const double> p) {
  Moments m;
  m.mt = Mean(t);
  m.mp = Mean(p);
  for (size_t i = 0; i < t.size(); ++i) {
    m.vt += (t[i] - m.mt) * (t[i] - m.mt);
    m.vp += (p[i] - m.mp) * (p[i] - m.mp);
    m.cov += (t[i] - m.mt) * (p[i] - m.mp);
  }
  const double n = static_cast<double>(t.size());
  m.vt /= n;
  m.vp /= n;
  m.cov /= n;
  return m;
}
}  // namespace

double Pearson(std::span<const double> truth, std::span<const double> pred) {
  assert(truth.size() == pred.size());
  if (truth.size() < 2) return 0.0;
  const Moments m = ComputeMoments(truth, pred);
  if (m.vt <= 0 || m.vp <= 0) return 0.0;
  return m.cov / std::sqrt(m.vt * m.vp);
}

double Concordance(std::span<const double> truth, std::span<const double> pred) {
  assert(truth.size() == pred.size());
  if (truth.empty()) return 0.0;
  const Moments m = ComputeMoments(truth, pred);
  const double denom = m.vt + m.vp + (m.mt - m.mp) * (m.mt - m.mp);
  return denom > 0 ? 2.0 * m.cov / denom : 0.0;
}

RegressionScores RegressionAccumulator::Scores() const {
  RegressionScores s;
  s.pairs = static_cast<long>(truth_.size());
  std::vector<size_t> starts = fold_start_;
  if (starts.empty()) starts.push_back(0);
  std::vector<double> fold_rmse;
  for (size_t f = 0; f < starts.size(); ++f) {
    const size_t a = starts[f];
    const size_t b = f + 1 < starts.size() ? starts[f + 1] : truth_.size();
    if (b <= a) continue;
    fold_rmse.push_back(Rmse(std::span(truth_).subspan(a, b - a), std::span(pred_).subspan(a, b - a)));
  }
  s.folds = static_cast<int>(fold_rmse.size());
  s.rmse = Mean(fold_rmse);
  s.rmse_std = StdDev(fold_rmse);
  s.pcc = Pearson(truth_, pred_);
  s.ccc = Concordance(truth_, pred_);
  s.rmse_pooled = Rmse(truth_, pred_);
  s.truth_std = StdDev(truth_);
  s.pred_std = StdDev(pred_);
  return s;
}

}  // namespace grace::eval
