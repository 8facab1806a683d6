// Binary classification metrics as scikit-learn defines them (labels 0/1):
// balanced accuracy = mean per-class recall; macro F1 / precision = unweighted
// mean over both classes, a class with no predictions has precision 0 (the
// scikit-learn zero_division default, which also warns).
#pragma once

#include <span>
#include <vector>

namespace grace::eval {

struct ConfusionMatrix {
  // [true][predicted]
  long counts[2][2] = {{0, 0}, {0, 0}};
  long total() const { return counts[0][0] + counts[0][1] + counts[1][0] + counts[1][1]; }
};

ConfusionMatrix Confusion(std::span<const int> truth, std::span<const int> predicted);
double BalancedAccuracy(const ConfusionMatrix& cm);
double PrecisionMacro(const ConfusionMatrix& cm);
double RecallMacro(const ConfusionMatrix& cm);
double F1Macro(const ConfusionMatrix& cm);
double Accuracy(const ConfusionMatrix& cm);

// Calibration of probabilities p of class 1 against labels y (same length):
// Brier score = mean (p - y)^2; expected calibration error = sum over
// `bins` equal-width bins of [0, 1] of (share of rows) * |mean y - mean p|
// (p = 1 falls in the last bin). 0 for empty input.
double BrierScore(std::span<const double> p, std::span<const int> y);
double ExpectedCalibrationError(std::span<const double> p, std::span<const int> y, int bins = 10);

struct MeanStd {
  double mean = 0;
  double std = 0;  // population std (ddof = 0), as numpy's default
};
MeanStd MeanAndStd(std::span<const double> values);

}  // namespace grace::eval
