#include "common/eval/classification_metrics.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace grace::eval {
namespace {
double Ratio(double num, double den) { return den > 0 ? num / den : 0.0; }
double Precision(const ConfusionMatrix& cm, int c) {
  return Ratio(cm.counts[c][c], cm.counts[0][c] + cm.counts[1][c]);
}
double Recall(const ConfusionMatrix& cm, int c) {
  return Ratio(cm.counts[c][c], cm.counts[c][0] + cm.counts[c][1]);
}
}  // namespace

ConfusionMatrix Confusion(std::span<const int> truth, std::span<const int> predicted) {
  assert(truth.size() == predicted.size());
  ConfusionMatrix cm;
  for (size_t i = 0; i < truth.size(); ++i) ++cm.counts[truth[i] != 0][predicted[i] != 0];
  return cm;
}

double BalancedAccuracy(const ConfusionMatrix& cm) {
  // scikit-learn averages the recall of the classes present in truth.
  int present = 0;
  double sum = 0;
  for (int c = 0; c < 2; ++c) {
    if (cm.counts[c][0] + cm.counts[c][1] == 0) continue;
    ++present;
    sum += Recall(cm, c);
  }
  return present ? sum / present : 0.0;
}

double PrecisionMacro(const ConfusionMatrix& cm) { return (Precision(cm, 0) + Precision(cm, 1)) / 2; }
double RecallMacro(const ConfusionMatrix& cm) { return (Recall(cm, 0) + Recall(cm, 1)) / 2; }

double F1Macro(const ConfusionMatrix& cm) {
  double sum = 0;
  for (int c = 0; c < 2; ++c) {
    // F1 = 2 tp / (2 tp + fp + fn): 0 when the class is neither true nor predicted.
    const double tp = cm.counts[c][c];
    const double fp = cm.counts[1 - c][c];
    const double fn = cm.counts[c][1 - c];
    sum += Ratio(2 * tp, 2 * tp + fp + fn);
  }
  return sum / 2;
}

double Accuracy(const ConfusionMatrix& cm) {
  return Ratio(cm.counts[0][0] + cm.counts[1][1], cm.total());
}

double BrierScore(std::span<const double> p, std::span<const int> y) {
  if (p.empty() || p.size() != y.size()) return 0;
  double sum = 0;
  for (size_t i = 0; i < p.size(); ++i) sum += (p[i] - y[i]) * (p[i] - y[i]);
  return sum / p.size();
}

double ExpectedCalibrationError(std::span<const double> p, std::span<const int> y, int bins) {
  if (p.empty() || p.size() != y.size() || bins < 1) return 0;
  std::vector<double> sum_p(bins, 0), sum_y(bins, 0), n(bins, 0);
  for (size_t i = 0; i < p.size(); ++i) {
    const int b = std::clamp(static_cast<int>(p[i] * bins), 0, bins - 1);
    sum_p[b] += p[i];
    sum_y[b] += y[i];
    n[b] += 1;
  }
  double ece = 0;
  for (int b = 0; b < bins; ++b) {
    if (n[b] > 0) ece += std::abs(sum_y[b] - sum_p[b]) / p.size();
  }
  return ece;
}

MeanStd MeanAndStd(std::span<const double> values) {
  MeanStd out;
  if (values.empty()) return out;
  for (double v : values) out.mean += v;
  out.mean /= values.size();
  double ss = 0;
  for (double v : values) ss += (v - out.mean) * (v - out.mean);
  out.std = std::sqrt(ss / values.size());
  return out;
}

}  // namespace grace::eval
