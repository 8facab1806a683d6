// Regression metrics of Tables II and III.
#pragma once

#include <span>
#include <vector>

namespace grace::eval {

double Rmse(std::span<const double> truth, std::span<const double> pred);
// Pearson correlation; 0 when either side has zero variance.
double Pearson(std::span<const double> truth, std::span<const double> pred);
// Lin's concordance correlation, population moments:
//   2 cov / (var_t + var_p + (mean_t - mean_p)^2).
double Concordance(std::span<const double> truth, std::span<const double> pred);
double Mean(std::span<const double> v);
// Population standard deviation (ddof = 0, numpy's default).
double StdDev(std::span<const double> v);

// Accumulates (truth, prediction) pairs, overall and per fold.
struct RegressionScores {
  double rmse = 0, rmse_std = 0, pcc = 0, ccc = 0;
  // Over all pairs pooled: the RMSE (rmse above is the mean of the folds')
  // and both sides' population std, which tie RMSE, PCC and CCC together
  // (prediction_spread.h).
  double rmse_pooled = 0, truth_std = 0, pred_std = 0;
  int folds = 0;
  long pairs = 0;
};

class RegressionAccumulator {
 public:
  void BeginFold() { fold_start_.push_back(truth_.size()); }
  void Add(double truth, double pred) {
    truth_.push_back(truth);
    pred_.push_back(pred);
  }
  // RMSE mean and std over folds (the whole set as one fold if BeginFold
  // was never called), PCC and CCC over all pairs pooled.
  RegressionScores Scores() const;
  const std::vector<double>& truth() const { return truth_; }
  const std::vector<double>& pred() const { return pred_; }

 private:
  std::vector<double> truth_, pred_;
  std::vector<size_t> fold_start_;
};

}  // namespace grace::eval
