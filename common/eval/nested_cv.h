// Nested cross-validation of a gate spec (docs/METHOD.md 1.2): outer stratified
// folds estimate performance; in each outer training set a randomized search
// over inner stratified folds picks the hyper-parameters (mean inner
// balanced accuracy, first best on ties as scikit-learn), the winner is
// refitted on the outer training set and scored on the outer test fold.
// The standardiser is fitted inside every fit, so only training rows shape
// it. Work runs on `threads` threads; results do not depend on the count.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "common/data/splits.h"
#include "common/eval/classification_metrics.h"
#include "common/ml/gate/gate_model.h"

namespace grace::eval {

struct NestedCvOptions {
  int outer_folds = 5;
  int inner_folds = 5;
  int candidates = 0;  // 0: DefaultCandidateCount(family)
  uint64_t seed = 0;
  int threads = 2;
  // Called (thread-safe) after each fit with the number of fits just done.
  std::function<void(int64_t)> on_fits_done;
};

// Fits one nested CV run makes: outer * (candidates * inner + 1).
int64_t NestedCvFitCount(const ml::GateSpec& spec, const NestedCvOptions& options);

struct SearchResult {
  std::vector<ml::HyperParams> candidates;
  std::vector<double> mean_scores;  // per candidate, mean balanced accuracy over folds
  int best = 0;                     // index into candidates
  std::vector<data::Fold> folds;    // global row indices
};

struct OuterFoldResult {
  data::Fold fold;  // global row indices
  SearchResult search;
  double balanced_accuracy = 0;
  double f1_macro = 0;
  double precision_macro = 0;
  // The winner's raw P(uncertain) on fold.test (same order): pooled over
  // the folds, the out-of-fold predictions calibration is measured on.
  std::vector<double> test_probability;
};

struct NestedCvResult {
  ml::GateSpec spec;
  std::vector<OuterFoldResult> outer;
  MeanStd balanced_accuracy, f1_macro, precision_macro;  // over outer folds, population std
  double seconds = 0;
};

// Outer folds: data::StratifiedKFold(y, outer, seed). Inner folds of outer
// fold f: StratifiedKFold(y[train], inner, seed + 1000 + f), mapped to global
// indices. Candidates: SampleCandidates(family, n, seed), the same for every
// outer fold.
StatusOr<NestedCvResult> RunNestedCv(const ml::GateSpec& spec, const Eigen::MatrixXd& x, std::span<const int> y,
                                     const NestedCvOptions& options);

// Randomized search alone over the given rows (global indices), inner folds
// drawn with fold_seed. Used by `grace train gate` on all rows.
StatusOr<SearchResult> RandomSearch(const ml::GateSpec& spec, const Eigen::MatrixXd& x, std::span<const int> y,
                                    std::span<const int> rows, uint64_t fold_seed,
                                    const NestedCvOptions& options);

// Fold indices, candidates, chosen hyper-parameters and fold scores, for the
// parity script (tests/common/eval/sklearn_parity.py) and for audits.
nlohmann::json NestedCvToJson(const NestedCvResult& result, bool with_folds);

// Raw P(uncertain) of every row from a model fitted (with probability
// outputs) on the other folds: `folds` stratified folds drawn with seed,
// the same hyper-parameters in each. What the artifact's calibrator is
// fitted on.
StatusOr<std::vector<double>> OutOfFoldProbabilities(const ml::GateSpec& spec, const ml::HyperParams& params,
                                                     const Eigen::MatrixXd& x, std::span<const int> y, int folds,
                                                     uint64_t seed, int threads);

// Runs fn(0..n-1) on up to `threads` threads.
void ParallelFor(int n, int threads, const std::function<void(int)>& fn);

}  // namespace grace::eval
