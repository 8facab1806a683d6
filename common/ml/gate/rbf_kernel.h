// Decision values of an RBF-kernel expansion, f(x) = sum_i coef_i
// exp(-gamma ||x - s_i||^2) - rho, for a batch of rows: the SVM gate's
// serving cost (a served twin model has ~2,700 support vectors, so one scene
// is ~90k multiply-adds and 2,700 exponentials).
//
// Evaluated in single precision over support vectors stored feature-major
// (one contiguous run of support vectors per feature), which the compiler
// vectorises; distances are summed as (x_j - s_ij)^2, so there is no
// cancellation, and the sum over support vectors is accumulated in double.
// Against the double-precision formula the decision value differs by about
// 1e-6 relative (tested). The loops are compiled twice, for AVX2+FMA and for
// the x86-64 baseline, and picked at run time, so the binary still runs on
// any x86-64 (the rest of the build has no -march flags: Eigen's ABI).
#pragma once

#include <vector>

#include <Eigen/Dense>

namespace grace::ml {

class RbfExpansion {
 public:
  RbfExpansion() = default;
  // support: l x d, coef: l.
  RbfExpansion(const Eigen::MatrixXd& support, const Eigen::VectorXd& coef, double gamma, double rho);

  // One decision value per row of x (x.cols() == d).
  Eigen::VectorXd Decision(const Eigen::MatrixXd& x) const;

  // "avx2" or "baseline": the variant Decision uses on this CPU.
  static const char* Variant();

 private:
  int vectors_ = 0;  // l
  int padded_ = 0;   // l rounded up to a multiple of 16 (padding has coef 0)
  int features_ = 0; // d
  std::vector<float> support_by_feature_;  // d x padded
  std::vector<float> coef_;                // padded
  float gamma_ = 0;
  double rho_ = 0;
};

// The same decision values in double precision, one row at a time: the
// reference RbfExpansion is tested against.
Eigen::VectorXd RbfDecisionReference(const Eigen::MatrixXd& support, const Eigen::VectorXd& coef, double gamma,
                                     double rho, const Eigen::MatrixXd& x);

}  // namespace grace::ml
