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

struct MeanStd {
  double mean = 0;
  double std = 0;  // population std (ddof = 0), as numpy's default
};
MeanStd MeanAndStd(std::span<const double> values);

}  // namespace grace::eval
