#include "common/eval/nested_cv.h"

#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include "common/eval/gate_search.h"

namespace grace::eval {

using ml::FitOptions;
using ml::GateModel;
using ml::GateSpec;
using ml::HyperParams;

namespace {

Eigen::MatrixXd Rows(const Eigen::MatrixXd& x, std::span<const int> rows) {
  Eigen::MatrixXd out(rows.size(), x.cols());
  for (size_t i = 0; i < rows.size(); ++i) out.row(i) = x.row(rows[i]);
  return out;
}

std::vector<int> Pick(std::span<const int> y, std::span<const int> rows) {
  std::vector<int> out(rows.size());
  for (size_t i = 0; i < rows.size(); ++i) out[i] = y[rows[i]];
  return out;
}

// Stratified folds over a subset, indices mapped back to global rows.
std::vector<data::Fold> SubsetFolds(std::span<const int> y, std::span<const int> rows, int k, uint64_t seed) {
  const std::vector<int> labels = Pick(y, rows);
  std::vector<data::Fold> local = data::StratifiedKFold(labels, k, seed);
  for (data::Fold& f : local) {
    for (int& i : f.train) i = rows[i];
    for (int& i : f.test) i = rows[i];
  }
  return local;
}

// Seeds per fit, so results do not depend on scheduling.
uint64_t FitSeed(uint64_t seed, int outer, int candidate, int inner) {
  uint64_t h = seed * 0x9e3779b97f4a7c15ULL + 0x632be59bd9b4e019ULL;
  for (uint64_t v : {static_cast<uint64_t>(outer + 1), static_cast<uint64_t>(candidate + 1),
                     static_cast<uint64_t>(inner + 1)}) {
    h ^= v + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
  }
  return h;
}

struct Scores {
  double balanced_accuracy, f1_macro, precision_macro;
};

// With `probability`, the model is fitted with probability outputs (libsvm's
// Platt CV; labels do not change) and its raw P(uncertain) on the test rows
// is written there, for calibration.
StatusOr<Scores> FitAndScore(const GateSpec& spec, const HyperParams& params, const Eigen::MatrixXd& x,
                             std::span<const int> y, const data::Fold& fold, uint64_t seed,
                             std::vector<double>* probability = nullptr) {
  const std::vector<int> ytrain = Pick(y, fold.train);
  FitOptions fit;
  fit.seed = seed;
  fit.balanced_class_weights = true;  // GateModel applies it only where the spec says
  fit.probability = probability != nullptr;
  GRACE_ASSIGN_OR_RETURN(GateModel model, GateModel::Fit(spec, params, Rows(x, fold.train), ytrain, fit));
  const Eigen::MatrixXd test = Rows(x, fold.test);
  if (probability != nullptr) *probability = model.PredictProbability(test);
  const std::vector<int> predicted = model.PredictLabel(test);
  const ConfusionMatrix cm = Confusion(Pick(y, fold.test), predicted);
  return Scores{BalancedAccuracy(cm), F1Macro(cm), PrecisionMacro(cm)};
}

int CandidateCount(const GateSpec& spec, const NestedCvOptions& options) {
  return options.candidates > 0 ? options.candidates : DefaultCandidateCount(spec.family);
}

// Scores every (search, candidate, fold) in one parallel pass.
Status RunSearches(const GateSpec& spec, const Eigen::MatrixXd& x, std::span<const int> y,
                   std::vector<SearchResult*> searches, std::span<const int> outer_ids,
                   const NestedCvOptions& options) {
  struct Task {
    int search, candidate, fold;
  };
  std::vector<Task> tasks;
  for (size_t s = 0; s < searches.size(); ++s) {
    searches[s]->mean_scores.assign(searches[s]->candidates.size(), 0.0);
    for (size_t c = 0; c < searches[s]->candidates.size(); ++c) {
      for (size_t f = 0; f < searches[s]->folds.size(); ++f) {
        tasks.push_back({static_cast<int>(s), static_cast<int>(c), static_cast<int>(f)});
      }
    }
  }
  std::vector<double> score(tasks.size(), 0.0);
  std::mutex mu;
  Status first_error;
  ParallelFor(static_cast<int>(tasks.size()), options.threads, [&](int t) {
    const Task& task = tasks[t];
    const SearchResult& s = *searches[task.search];
    StatusOr<Scores> r = FitAndScore(spec, s.candidates[task.candidate], x, y, s.folds[task.fold],
                                     FitSeed(options.seed, outer_ids[task.search], task.candidate, task.fold));
    if (r.ok()) {
      score[t] = r->balanced_accuracy;
    } else {
      std::lock_guard<std::mutex> lock(mu);
      if (first_error.ok()) first_error = r.status();
    }
    if (options.on_fits_done) options.on_fits_done(1);
  });
  GRACE_RETURN_IF_ERROR(first_error);
  for (size_t t = 0; t < tasks.size(); ++t) {
    SearchResult& s = *searches[tasks[t].search];
    s.mean_scores[tasks[t].candidate] += score[t] / s.folds.size();
  }
  for (SearchResult* s : searches) {
    s->best = 0;
    for (size_t c = 1; c < s->mean_scores.size(); ++c) {
      if (s->mean_scores[c] > s->mean_scores[s->best]) s->best = static_cast<int>(c);
    }
  }
  return Status::Ok();
}

Status CheckInputs(const Eigen::MatrixXd& x, std::span<const int> y, const NestedCvOptions& options) {
  if (x.rows() != static_cast<Eigen::Index>(y.size())) {
    return InvalidArgument("nested CV: " + std::to_string(x.rows()) + " rows but " + std::to_string(y.size()) +
                           " labels");
  }
  if (options.outer_folds < 2 || options.inner_folds < 2) return InvalidArgument("nested CV: folds must be >= 2");
  int count[2] = {0, 0};
  for (int v : y) {
    if (v != 0 && v != 1) return InvalidArgument("nested CV: labels must be 0 or 1");
    ++count[v];
  }
  const int need = options.outer_folds * options.inner_folds;
  if (count[0] < need || count[1] < need) {
    return InvalidArgument("nested CV: each class needs at least outer x inner = " + std::to_string(need) +
                           " rows (have " + std::to_string(count[0]) + " certain, " + std::to_string(count[1]) +
                           " uncertain)");
  }
  return Status::Ok();
}

}  // namespace

StatusOr<std::vector<double>> OutOfFoldProbabilities(const GateSpec& spec, const HyperParams& params,
                                                     const Eigen::MatrixXd& x, std::span<const int> y, int folds,
                                                     uint64_t seed, int threads) {
  if (static_cast<Eigen::Index>(y.size()) != x.rows()) return InvalidArgument("out-of-fold: rows and labels differ");
  const std::vector<data::Fold> split = data::StratifiedKFold(y, folds, seed);
  if (static_cast<int>(split.size()) != folds) {
    return InvalidArgument("out-of-fold: cannot make " + std::to_string(folds) + " stratified folds of " +
                           std::to_string(y.size()) + " rows");
  }
  std::vector<double> out(y.size(), 0.0);
  std::vector<Status> errors(split.size());
  ParallelFor(folds, threads, [&](int f) {
    std::vector<double> p;
    StatusOr<Scores> r = FitAndScore(spec, params, x, y, split[f], FitSeed(seed, f, -2, -2), &p);
    if (!r.ok()) {
      errors[f] = r.status();
      return;
    }
    for (size_t i = 0; i < p.size(); ++i) out[split[f].test[i]] = p[i];
  });
  for (const Status& e : errors) GRACE_RETURN_IF_ERROR(e);
  return out;
}

void ParallelFor(int n, int threads, const std::function<void(int)>& fn) {
  const int workers = std::max(1, std::min(threads, n));
  if (workers == 1) {
    for (int i = 0; i < n; ++i) fn(i);
    return;
  }
  std::atomic<int> next{0};
  std::vector<std::thread> pool;
  for (int w = 0; w < workers; ++w) {
    pool.emplace_back([&] {
      for (int i = next++; i < n; i = next++) fn(i);
    });
  }
  for (std::thread& t : pool) t.join();
}

int64_t NestedCvFitCount(const GateSpec& spec, const NestedCvOptions& options) {
  return static_cast<int64_t>(options.outer_folds) *
         (static_cast<int64_t>(CandidateCount(spec, options)) * options.inner_folds + 1);
}

StatusOr<SearchResult> RandomSearch(const GateSpec& spec, const Eigen::MatrixXd& x, std::span<const int> y,
                                    std::span<const int> rows, uint64_t fold_seed,
                                    const NestedCvOptions& options) {
  if (x.rows() != static_cast<Eigen::Index>(y.size())) return InvalidArgument("random search: rows != labels");
  SearchResult s;
  s.candidates = SampleCandidates(spec.family, CandidateCount(spec, options), options.seed);
  s.folds = SubsetFolds(y, rows, options.inner_folds, fold_seed);
  if (s.folds.empty()) return InvalidArgument("random search: too few rows for the inner folds");
  const int id[] = {-1};
  GRACE_RETURN_IF_ERROR(RunSearches(spec, x, y, {&s}, id, options));
  return s;
}

StatusOr<NestedCvResult> RunNestedCv(const GateSpec& spec, const Eigen::MatrixXd& x, std::span<const int> y,
                                     const NestedCvOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  GRACE_RETURN_IF_ERROR(CheckInputs(x, y, options));
  NestedCvResult result;
  result.spec = spec;
  const std::vector<data::Fold> outer = data::StratifiedKFold(y, options.outer_folds, options.seed);
  if (static_cast<int>(outer.size()) != options.outer_folds) return Internal("nested CV: outer folds not made");
  const std::vector<HyperParams> candidates =
      SampleCandidates(spec.family, CandidateCount(spec, options), options.seed);
  result.outer.resize(outer.size());
  std::vector<SearchResult*> searches;
  std::vector<int> ids;
  for (size_t f = 0; f < outer.size(); ++f) {
    OuterFoldResult& o = result.outer[f];
    o.fold = outer[f];
    o.search.candidates = candidates;
    o.search.folds = SubsetFolds(y, o.fold.train, options.inner_folds, options.seed + 1000 + f);
    searches.push_back(&o.search);
    ids.push_back(static_cast<int>(f));
  }
  GRACE_RETURN_IF_ERROR(RunSearches(spec, x, y, searches, ids, options));

  // Refit the winners on the outer training sets, score on the test folds.
  std::vector<Status> errors(outer.size());
  ParallelFor(static_cast<int>(outer.size()), options.threads, [&](int f) {
    OuterFoldResult& o = result.outer[f];
    StatusOr<Scores> r = FitAndScore(spec, o.search.candidates[o.search.best], x, y, o.fold,
                                     FitSeed(options.seed, f, -1, -1), &o.test_probability);
    if (r.ok()) {
      o.balanced_accuracy = r->balanced_accuracy;
      o.f1_macro = r->f1_macro;
      o.precision_macro = r->precision_macro;
    } else {
      errors[f] = r.status();
    }
    if (options.on_fits_done) options.on_fits_done(1);
  });
  for (const Status& e : errors) GRACE_RETURN_IF_ERROR(e);
  std::vector<double> ba, f1, pr;
  for (const OuterFoldResult& o : result.outer) {
    ba.push_back(o.balanced_accuracy);
    f1.push_back(o.f1_macro);
    pr.push_back(o.precision_macro);
  }
  result.balanced_accuracy = MeanAndStd(ba);
  result.f1_macro = MeanAndStd(f1);
  result.precision_macro = MeanAndStd(pr);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

nlohmann::json NestedCvToJson(const NestedCvResult& r, bool with_folds) {
  auto metric = [](const MeanStd& m, const std::vector<double>& folds) {
    return nlohmann::json{{"mean", m.mean}, {"std", m.std}, {"folds", folds}};
  };
  std::vector<double> ba, f1, pr;
  nlohmann::json outer = nlohmann::json::array();
  for (const OuterFoldResult& o : r.outer) {
    ba.push_back(o.balanced_accuracy);
    f1.push_back(o.f1_macro);
    pr.push_back(o.precision_macro);
    nlohmann::json j = {{"best_candidate", o.search.best},
                        {"best_hyper_parameters", o.search.candidates[o.search.best]},
                        {"best_inner_balanced_accuracy", o.search.mean_scores[o.search.best]},
                        {"balanced_accuracy", o.balanced_accuracy},
                        {"f1_macro", o.f1_macro},
                        {"precision_macro", o.precision_macro}};
    if (with_folds) {
      j["train"] = o.fold.train;
      j["test"] = o.fold.test;
      j["inner_mean_scores"] = o.search.mean_scores;
      nlohmann::json inner = nlohmann::json::array();
      for (const data::Fold& f : o.search.folds) inner.push_back({{"train", f.train}, {"test", f.test}});
      j["inner"] = inner;
    }
    outer.push_back(std::move(j));
  }
  nlohmann::json out = {{"balanced_accuracy", metric(r.balanced_accuracy, ba)},
                        {"f1_macro", metric(r.f1_macro, f1)},
                        {"precision_macro", metric(r.precision_macro, pr)},
                        {"std_kind", "population (ddof=0) over outer folds"},
                        {"seconds", r.seconds}};
  if (with_folds) {
    out["candidates"] = r.outer.empty() ? nlohmann::json::array() : nlohmann::json(r.outer[0].search.candidates);
    out["outer_folds"] = outer;
  } else {
    out["outer_folds"] = outer;
  }
  return out;
}

}  // namespace grace::eval
