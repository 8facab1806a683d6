// The SVM gate's decision function for a batch of scenes, per scene.
// Sizes of the served twin gate: 2,736 support vectors x 32 features.
// "Reference" is the double-precision Eigen expression the gate used before
// (one kernel matrix for the whole batch); "RbfExpansion" is what it uses now.
#include <random>

#include <benchmark/benchmark.h>

#include "common/ml/gate/rbf_kernel.h"

namespace grace::ml {
namespace {

constexpr int kVectors = 2736;
constexpr int kFeatures = 32;
constexpr double kGamma = 0.0098;

struct Model {
  Eigen::MatrixXd support;
  Eigen::VectorXd coef;
  RbfExpansion expansion;
};

Eigen::MatrixXd Gaussian(int rows, int cols, std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::MatrixXd m(rows, cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) m(i, j) = normal(rng);
  return m;
}

const Model& Shared() {
  static const Model* m = [] {
    std::mt19937_64 rng(3);
    auto* model = new Model();
    model->support = Gaussian(kVectors, kFeatures, rng);
    model->coef = Gaussian(kVectors, 1, rng);
    model->expansion = RbfExpansion(model->support, model->coef, kGamma, 0.1);
    return model;
  }();
  return *m;
}

Eigen::MatrixXd Batch(int rows) {
  std::mt19937_64 rng(5);
  return Gaussian(rows, kFeatures, rng);
}

void BM_Reference(benchmark::State& state) {
  const Model& m = Shared();
  const Eigen::MatrixXd x = Batch(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    const Eigen::VectorXd xn = x.rowwise().squaredNorm();
    const Eigen::RowVectorXd sn = m.support.rowwise().squaredNorm().transpose();
    Eigen::MatrixXd d2 = -2.0 * x * m.support.transpose();
    d2.colwise() += xn;
    d2.rowwise() += sn;
    const Eigen::MatrixXd k = (-kGamma * d2.array().max(0.0)).exp().matrix();
    Eigen::VectorXd f = (k * m.coef).array() - 0.1;
    benchmark::DoNotOptimize(f.data());
  }
  state.SetItemsProcessed(state.iterations() * x.rows());
}
BENCHMARK(BM_Reference)->ArgName("scenes")->Arg(1)->Arg(100);

void BM_RbfExpansion(benchmark::State& state) {
  const Model& m = Shared();
  const Eigen::MatrixXd x = Batch(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    Eigen::VectorXd f = m.expansion.Decision(x);
    benchmark::DoNotOptimize(f.data());
  }
  state.SetItemsProcessed(state.iterations() * x.rows());
  state.SetLabel(RbfExpansion::Variant());
}
BENCHMARK(BM_RbfExpansion)->ArgName("scenes")->Arg(1)->Arg(100);

}  // namespace
}  // namespace grace::ml

BENCHMARK_MAIN();
