#include "common/eval/score_cv.h"

#include <algorithm>
#include <atomic>
#include <fstream>
#include <limits>
#include <optional>
#include <thread>

#include "common/data/splits.h"
#include "common/eval/score_training.h"

namespace grace::eval {

nlohmann::json ApproachResult::ToJson() const {
  return {{"approach", std::string(ApproachName(approach))},
          {"llm", llm},
          {"scenes", scenes},
          {"annotations", annotations},
          {"pairs", scores.pairs},
          {"rmse", scores.rmse},
          {"rmse_std", scores.rmse_std},
          {"pcc", scores.pcc},
          {"ccc", scores.ccc},
          {"rmse_pooled", scores.rmse_pooled},
          {"truth_std", scores.truth_std},
          {"pred_std", scores.pred_std},
          {"per_action_mean", {{"rmse", per_action_rmse}, {"pcc", per_action_pcc}, {"ccc", per_action_ccc}}},
          {"fold_rmse", fold_rmse},
          {"folds", fold_details}};
}

namespace {

// One approach's participating annotations and outer folds.
struct Plan {
  std::vector<int> annotations;
  std::vector<int> groups;
  std::vector<data::Fold> outer;
};

StatusOr<Plan> PlanApproach(const data::Dataset& dataset, const LlmScores* llm, Approach approach,
                            const EvalOptions& o) {
  if (UsesLlm(approach) && llm == nullptr)
    return FailedPrecondition(std::string(ApproachName(approach)) + " needs LLM scores (--llm or --llm-results)");
  Plan plan;
  plan.annotations = Participating(dataset, llm, approach);
  if (plan.annotations.empty())
    return FailedPrecondition(std::string(ApproachName(approach)) +
                              (NeedsExplanations(approach) ? ": no annotation with explanations and LLM scores"
                                                           : ": no annotation with LLM scores"));
  plan.groups = data::SceneGroups(dataset, plan.annotations);
  plan.outer = data::GroupKFold(plan.groups, o.outer_folds, o.seed);
  if (plan.outer.empty()) return FailedPrecondition("fewer scenes than outer folds");
  return plan;
}

// What one outer fold contributes: its test annotations, their predictions
// and the fold's details. Folds are independent (own seeds), so they can run
// in any order or in parallel; ResultFromFolds adds them in fold order.
struct FoldOutcome {
  std::vector<int> test;
  std::vector<std::vector<double>> pred;
  nlohmann::json detail;
};

StatusOr<FoldOutcome> RunFold(const data::Dataset& dataset, const LlmScores* llm, Approach approach,
                              const EvalOptions& o, const Plan& plan, size_t k) {
  const std::vector<int> train = Pick(plan.annotations, plan.outer[k].train);
  FoldOutcome f;
  f.test = Pick(plan.annotations, plan.outer[k].test);
  f.detail = {{"outer", k}, {"train_annotations", train.size()}, {"test_annotations", f.test.size()}};
  std::unique_ptr<Trained> best;
  const bool trains = approach != Approach::kTrainMean && approach != Approach::kRawLlm;
  if (trains) {
    const auto inner = data::GroupKFold(data::SceneGroups(dataset, train), o.inner_folds, o.seed + 1 + k);
    if (inner.empty()) return FailedPrecondition("fewer scenes than inner folds in outer fold " + std::to_string(k));
    double best_score = std::numeric_limits<double>::infinity();
    size_t best_point = 0;
    for (size_t g = 0; g < o.grid.size(); ++g) {
      double sum = 0;
      std::unique_ptr<Trained> first;
      const int rounds = std::max(1, std::min<int>(o.inner_rounds, static_cast<int>(inner.size())));
      for (int r = 0; r < rounds; ++r) {
        auto t = std::make_unique<Trained>(TrainOne(dataset, llm, approach, o.grid[g], Pick(train, inner[r].train),
                                                    Pick(train, inner[r].test), o, o.seed * 7919 + k * 31 + r));
        sum += t->val_loss;
        if (r == 0) first = std::move(t);
      }
      const double mean = sum / rounds;
      if (mean < best_score) {
        best_score = mean;
        best_point = g;
        best = std::move(first);
      }
    }
    f.detail["grid_point"] = o.grid[best_point].ToJson();
    f.detail["val_loss"] = best_score;
    f.detail["epochs"] = best->report.epochs;
    f.detail["best_epoch"] = best->report.best_epoch;
    f.detail["final_lr"] = best->report.final_lr;
    f.detail["validation_annotations"] = inner[0].test.size();
  }
  f.pred = Predict(dataset, llm, approach, best.get(), train, f.test);
  if (o.on_model) o.on_model(std::string(ApproachName(approach)) + " fold " + std::to_string(k + 1));
  return f;
}

ApproachResult ResultFromFolds(const data::Dataset& dataset, const LlmScores* llm, Approach approach, const Plan& plan,
                      std::vector<FoldOutcome>& folds) {
  ApproachResult result;
  result.approach = approach;
  result.llm = UsesLlm(approach) ? llm->name : "";
  result.annotations = static_cast<int>(plan.annotations.size());
  {
    std::vector<int> g = plan.groups;
    std::sort(g.begin(), g.end());
    result.scenes = static_cast<int>(std::unique(g.begin(), g.end()) - g.begin());
  }
  RegressionAccumulator acc;
  const int slots = dataset.slot_count();
  std::vector<std::vector<double>> slot_truth(slots), slot_pred(slots);
  for (auto& f : folds) {
    acc.BeginFold();
    std::vector<double> ft, fp;
    for (size_t i = 0; i < f.test.size(); ++i) {
      for (int s = 0; s < slots; ++s) {
        acc.Add(dataset.annotations[f.test[i]].scores[s], f.pred[i][s]);
        ft.push_back(dataset.annotations[f.test[i]].scores[s]);
        fp.push_back(f.pred[i][s]);
        slot_truth[s].push_back(ft.back());
        slot_pred[s].push_back(fp.back());
      }
    }
    result.fold_rmse.push_back(Rmse(ft, fp));
    f.detail["rmse"] = result.fold_rmse.back();
    result.fold_details.push_back(std::move(f.detail));
  }
  result.scores = acc.Scores();
  for (int s = 0; s < slots; ++s) {
    result.per_action_rmse += Rmse(slot_truth[s], slot_pred[s]) / slots;
    result.per_action_pcc += Pearson(slot_truth[s], slot_pred[s]) / slots;
    result.per_action_ccc += Concordance(slot_truth[s], slot_pred[s]) / slots;
  }
  return result;
}

// Rough relative cost of one fold, to start the longest tasks first.
double FoldCost(Approach a) {
  switch (a) {
    case Approach::kTrainMean:
    case Approach::kRawLlm: return 0.0;
    case Approach::kMlp: return 0.5;
    case Approach::kAe:
    case Approach::kDae: return 1.0;
    case Approach::kVae: return 1.5;
    case Approach::kGrace:
    case Approach::kGraceN: return 3.0;
  }
  return 1.0;
}

}  // namespace

StatusOr<ApproachResult> EvaluateApproach(const data::Dataset& dataset, const LlmScores* llm, Approach approach,
                                          const EvalOptions& o) {
  GRACE_ASSIGN_OR_RETURN(auto plan, PlanApproach(dataset, llm, approach, o));
  std::vector<FoldOutcome> folds;
  for (size_t k = 0; k < plan.outer.size(); ++k) {
    GRACE_ASSIGN_OR_RETURN(auto f, RunFold(dataset, llm, approach, o, plan, k));
    folds.push_back(std::move(f));
  }
  return ResultFromFolds(dataset, llm, approach, plan, folds);
}

std::vector<StatusOr<ApproachResult>> EvaluateApproaches(const data::Dataset& dataset,
                                                         const std::vector<ApproachJob>& jobs, const EvalOptions& o,
                                                         int threads) {
  std::vector<std::optional<StatusOr<Plan>>> plans(jobs.size());
  struct Task {
    size_t job, fold;
    double cost;
  };
  std::vector<Task> tasks;
  for (size_t j = 0; j < jobs.size(); ++j) {
    plans[j] = PlanApproach(dataset, jobs[j].llm, jobs[j].approach, o);
    if (!plans[j]->ok()) continue;
    for (size_t k = 0; k < (*plans[j])->outer.size(); ++k) tasks.push_back({j, k, FoldCost(jobs[j].approach)});
  }
  // Longest first (stable: equal costs keep job order), so the pool does
  // not end waiting on one long task.
  std::stable_sort(tasks.begin(), tasks.end(), [](const Task& a, const Task& b) { return a.cost > b.cost; });
  std::vector<std::vector<std::optional<StatusOr<FoldOutcome>>>> outcomes(jobs.size());
  for (size_t j = 0; j < jobs.size(); ++j)
    if (plans[j]->ok()) outcomes[j].resize((*plans[j])->outer.size());
  std::atomic<size_t> next{0};
  auto worker = [&] {
    for (size_t i = next++; i < tasks.size(); i = next++) {
      const Task& t = tasks[i];
      outcomes[t.job][t.fold] =
          RunFold(dataset, jobs[t.job].llm, jobs[t.job].approach, o, **plans[t.job], t.fold);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::max(1, threads); ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  std::vector<StatusOr<ApproachResult>> results;
  for (size_t j = 0; j < jobs.size(); ++j) {
    if (!plans[j]->ok()) {
      results.push_back(plans[j]->status());
      continue;
    }
    std::vector<FoldOutcome> folds;
    Status failed = Status::Ok();
    for (auto& f : outcomes[j]) {
      if (!f->ok()) {
        failed = f->status();
        break;
      }
      folds.push_back(std::move(**f));
    }
    if (!failed.ok()) {
      results.push_back(failed);
      continue;
    }
    results.push_back(ResultFromFolds(dataset, jobs[j].llm, jobs[j].approach, **plans[j], folds));
  }
  return results;
}

Status ExportFolds(const data::Dataset& ds, const LlmScores& llm, const EvalOptions& o, const std::string& path) {
  const Approach approach = Approach::kGrace;
  const std::vector<int> annotations = Participating(ds, &llm, approach);
  if (annotations.empty()) return FailedPrecondition("no annotation with explanations and LLM scores to export");
  const auto outer = data::GroupKFold(data::SceneGroups(ds, annotations), o.outer_folds, o.seed);
  std::vector<int> outer_of(annotations.size(), -1);
  std::vector<std::vector<int>> inner_of(outer.size(), std::vector<int>(annotations.size(), -1));
  for (size_t k = 0; k < outer.size(); ++k) {
    for (int p : outer[k].test) outer_of[p] = static_cast<int>(k);
    const std::vector<int> train = Pick(annotations, outer[k].train);
    const auto inner = data::GroupKFold(data::SceneGroups(ds, train), o.inner_folds, o.seed + 1 + k);
    for (size_t f = 0; f < inner.size(); ++f)
      for (int q : inner[f].test) inner_of[k][outer[k].train[q]] = static_cast<int>(f);
  }
  std::ofstream out(path);
  if (!out) return Unavailable("cannot write '" + path + "'");
  out << "scene_id,outer";
  for (size_t k = 0; k < outer.size(); ++k) out << ",inner_" << k;
  for (int s = 0; s < ds.slot_count(); ++s) out << ",llm_" << s + 1;
  for (int s = 0; s < ds.slot_count(); ++s) out << ",human_" << s + 1;
  for (int c = 0; c < core::kCategoryCount; ++c) out << ",label_" << c + 1;
  out << "\n";
  out.precision(17);
  for (size_t i = 0; i < annotations.size(); ++i) {
    const auto& a = ds.annotations[annotations[i]];
    out << ds.scenes[a.scene_index].id << "," << outer_of[i];
    for (size_t k = 0; k < outer.size(); ++k) out << "," << inner_of[k][i];
    for (double v : llm.per_scene[a.scene_index]) out << "," << v;
    for (double v : a.scores) out << "," << v;
    for (double v : *a.explanation) out << "," << v;
    out << "\n";
  }
  if (!out) return Unavailable("writing '" + path + "' failed");
  return Status::Ok();
}

}  // namespace grace::eval
