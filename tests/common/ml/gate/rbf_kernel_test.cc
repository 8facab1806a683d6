#include "common/ml/gate/rbf_kernel.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace grace::ml {
namespace {

Eigen::MatrixXd Gaussian(int rows, int cols, std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::MatrixXd m(rows, cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) m(i, j) = normal(rng);
  return m;
}

TEST(RbfExpansionTest, MatchesTheDoublePrecisionFormula) {
  std::mt19937_64 rng(7);
  // 1,003 support vectors: not a multiple of the padding, so the padded
  // tail must contribute nothing.
  for (double gamma : {0.003, 0.03, 0.3}) {
    const Eigen::MatrixXd support = Gaussian(1003, 32, rng);
    const Eigen::VectorXd coef = 10.0 * Gaussian(1003, 1, rng);
    const RbfExpansion f(support, coef, gamma, 0.25);
    const Eigen::MatrixXd x = Gaussian(57, 32, rng);
    const Eigen::VectorXd fast = f.Decision(x);
    const Eigen::VectorXd ref = RbfDecisionReference(support, coef, gamma, 0.25, x);
    // The scale of the sum's terms bounds what float rounding can move.
    const double scale = coef.cwiseAbs().sum();
    for (int r = 0; r < x.rows(); ++r) {
      EXPECT_NEAR(fast[r], ref[r], 1e-6 * scale) << "gamma " << gamma << " row " << r;
    }
  }
}

TEST(RbfExpansionTest, AgreesWithAHandComputedKernel) {
  Eigen::MatrixXd support(2, 2);
  support << 0, 0, 1, 2;
  Eigen::VectorXd coef(2);
  coef << 2.0, -1.0;
  const RbfExpansion f(support, coef, 0.5, 0.1);
  Eigen::MatrixXd x(1, 2);
  x << 1, 0;
  // 2 exp(-0.5 * 1) - exp(-0.5 * 4) - 0.1
  const double expected = 2 * std::exp(-0.5) - std::exp(-2.0) - 0.1;
  EXPECT_NEAR(f.Decision(x)[0], expected, 1e-6);
}

TEST(RbfExpansionTest, FarPointsUnderflowToMinusRho) {
  Eigen::MatrixXd support = Eigen::MatrixXd::Zero(3, 4);
  const RbfExpansion f(support, Eigen::VectorXd::Ones(3), 1.0, 0.5);
  Eigen::MatrixXd x = Eigen::MatrixXd::Constant(1, 4, 1000.0);
  EXPECT_DOUBLE_EQ(f.Decision(x)[0], -0.5);
  EXPECT_TRUE(std::isfinite(f.Decision(x)[0]));
}

TEST(RbfExpansionTest, EmptyExpansionIsMinusRho) {
  const RbfExpansion f(Eigen::MatrixXd(0, 3), Eigen::VectorXd(0), 0.1, -0.2);
  EXPECT_DOUBLE_EQ(f.Decision(Eigen::MatrixXd::Zero(2, 3))[1], 0.2);
}

}  // namespace
}  // namespace grace::ml
