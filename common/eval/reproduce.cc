#include "common/eval/reproduce.h"
#include "common/eval/reproduce_steps.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "common/core/explanation.h"
#include "common/data/mannersdb.h"
#include "common/data/sim_llm/sim_llm.h"
#include "common/data/twin.h"
#include "common/eval/corrector_training.h"
#include "common/eval/gate_training.h"
#include "common/eval/llm_eval.h"
#include "common/eval/llm_scores.h"
#include "common/eval/nested_cv.h"
#include "common/eval/paper_figures.h"
#include "common/eval/score_cv.h"
#include "common/eval/weak_labels.h"
#include "common/ml/gate/gate_model.h"

namespace grace::eval {
namespace internal {

void Say(const ReproduceOptions& o, const std::string& line) {
  if (o.progress) o.progress(line);
}

void Add(ReproduceResult& r, std::string section, std::string item, double paper, double ours, std::string kind,
         std::string note) {
  r.rows.push_back({std::move(section), std::move(item), paper, ours, std::move(kind), std::move(note)});
}

EvalOptions ScoreOptions(const Budget& b, uint64_t seed) {
  EvalOptions opt;
  opt.outer_folds = b.outer_folds;
  opt.inner_folds = b.inner_folds;
  opt.seed = seed;
  opt.train.max_epochs = b.max_epochs;
  return opt;
}

}  // namespace internal

namespace {

using internal::Add;
using internal::Budget;
using internal::FigureThree;
using internal::Say;
using internal::ScoreOptions;
using internal::Sensitivity;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Budget BudgetFor(const ReproduceOptions& o) {
  Budget b;
  if (o.quick) {
    b = {40, 4, 2, 3, 3, {"lr", "svm"}, {0.3, 0.9}, 40};
  } else {
    b = {300, 60, 8, 5, 5,
         {"lr", "rf", "svm", "gb", "gb_oversampled", "knn", "knn_oversampled", "mlp", "mlp_oversampled"},
         {0.2, 0.4, 0.6, 0.8, 0.95}, 200};
  }
  if (o.scenes_per_robot > 0) b.scenes_per_robot = b.sensitivity_scenes_per_robot = o.scenes_per_robot;
  if (o.max_epochs > 0) b.max_epochs = o.max_epochs;
  if (o.gate_candidates > 0) b.gate_candidates = o.gate_candidates;
  return b;
}

// Table I on one dataset: the rows the budget runs, plus the paper's other
// numbers with no value of ours.
Status TableOne(ReproduceResult& r, const data::Dataset& ds, bool plus, const Budget& b, const ReproduceOptions& o,
                nlohmann::json& fig) {
  const std::string section = plus ? "Table I, MANNERS-DB+ (twin, SYNTHETIC)" : "Table I, MANNERS-DB (real)";
  const std::string kind = plus ? "prediction" : "real";
  GRACE_ASSIGN_OR_RETURN(const WeakLabels weak, ComputeWeakLabels(ds, 10, 0));
  const Eigen::MatrixXd x = SceneFeatureMatrix(ds);
  NestedCvOptions cv;
  cv.outer_folds = b.outer_folds;
  cv.inner_folds = b.inner_folds;
  cv.candidates = b.gate_candidates;
  cv.threads = o.threads;
  std::map<std::string, NestedCvResult> done;
  for (const std::string& name : b.gate_rows) {
    Say(o, fmt::format("{}: {} ({} candidates, {}x{} folds)", section, name, b.gate_candidates, b.outer_folds,
                       b.inner_folds));
    GRACE_ASSIGN_OR_RETURN(const ml::GateSpec spec, ml::ParseGateSpec(name));
    GRACE_ASSIGN_OR_RETURN(NestedCvResult res, RunNestedCv(spec, x, weak.label, cv));
    done.emplace(name, std::move(res));
  }
  const char* metric[3] = {"balanced accuracy", "macro F1", "macro precision"};
  nlohmann::json bars = nlohmann::json::array();
  for (const auto& row : paper::kTableOne) {
    for (int variant = 0; variant < 2; ++variant) {
      const std::string spec = std::string(variant ? row.variant : row.family);
      if (variant && spec.empty()) continue;
      const double* published = plus ? (variant ? row.plus_variant : row.plus) : (variant ? row.db_variant : row.db);
      const auto it = spec.empty() ? done.end() : done.find(spec);
      const std::string label = spec.empty() ? std::string(row.name) : spec;
      for (int m = 0; m < 3; ++m) {
        double ours = kNaN;
        if (it != done.end()) {
          const MeanStd& v = m == 0 ? it->second.balanced_accuracy : m == 1 ? it->second.f1_macro : it->second.precision_macro;
          ours = v.mean;
        }
        // On the twin, the disagreement gain was chosen on LR's and SVM's
        // balanced accuracy (kDisagreementGain): those two are fitted, the
        // rest predicted.
        const bool fitted = plus && m == 0 && (spec == "lr" || spec == "svm");
        Add(r, section, label + " " + metric[m], published[m], ours, fitted ? "fitted" : kind,
            spec.empty() ? "human baseline: not reproducible (needs the paper's human raters)"
            : it == done.end() ? "not run in this mode" : "");
      }
      bars.push_back({{"row", label}, {"paper", published[0]},
                      {"ours", it == done.end() ? nlohmann::json(nullptr) : nlohmann::json(it->second.balanced_accuracy.mean)},
                      {"ours_std", it == done.end() ? nlohmann::json(nullptr) : nlohmann::json(it->second.balanced_accuracy.std)}});
    }
  }
  fig[plus ? "table1_plus" : "table1_db"] = bars;
  return Status::Ok();
}

// The gate's reliability on the twin: LR trained on a scene-stratified 80%,
// P(uncertain) on the held-out 20%, binned.
Status GateReliability(ReproduceResult& r, const data::Dataset& twin, const ReproduceOptions& o) {
  (void)o;
  GRACE_ASSIGN_OR_RETURN(const WeakLabels weak, ComputeWeakLabels(twin, 10, 0));
  const Eigen::MatrixXd x = SceneFeatureMatrix(twin);
  GRACE_ASSIGN_OR_RETURN(const ml::GateSpec spec, ml::ParseGateSpec("lr"));
  std::vector<int> train, test;
  for (int i = 0; i < static_cast<int>(weak.label.size()); ++i) (i % 5 == 4 ? test : train).push_back(i);
  Eigen::MatrixXd xt(train.size(), x.cols()), xs(test.size(), x.cols());
  std::vector<int> yt;
  for (size_t i = 0; i < train.size(); ++i) {
    xt.row(i) = x.row(train[i]);
    yt.push_back(weak.label[train[i]]);
  }
  for (size_t i = 0; i < test.size(); ++i) xs.row(i) = x.row(test[i]);
  ml::FitOptions fit;
  fit.balanced_class_weights = spec.balanced_class_weights();
  GRACE_ASSIGN_OR_RETURN(const ml::GateModel model, ml::GateModel::Fit(spec, ml::HyperParams{{"C", 1.0}}, xt, yt, fit));
  const std::vector<double> p = model.PredictProbability(xs);
  const int bins = 10;
  std::vector<double> sum_p(bins, 0), sum_y(bins, 0), n(bins, 0);
  for (size_t i = 0; i < test.size(); ++i) {
    const int k = std::min(bins - 1, static_cast<int>(p[i] * bins));
    sum_p[k] += p[i];
    sum_y[k] += weak.label[test[i]];
    n[k] += 1;
  }
  nlohmann::json pts = nlohmann::json::array();
  for (int k = 0; k < bins; ++k) {
    if (n[k] == 0) continue;
    pts.push_back({{"mean_p", sum_p[k] / n[k]}, {"observed", sum_y[k] / n[k]}, {"n", n[k]}});
  }
  r.figures["gate_reliability"] = pts;
  return Status::Ok();
}

void TableTwo(ReproduceResult& r, const data::Dataset& twin, const std::vector<int>& labels, const ReproduceOptions& o,
              nlohmann::json& fig) {
  Say(o, "Table II on the twin (five simulated LLMs)");
  const auto presets = data::SimLlmPresets();
  nlohmann::json cells = nlohmann::json::array();
  const auto& cal = r.calibration;
  for (size_t i = 0; i < presets.size(); ++i) {
    const data::LlmFit fit = data::FitSimLlm(twin, presets[i], labels);
    struct Row {
      const char* name;
      const data::LlmRowFit& ours;
      const data::PublishedLlmRow& paper;
      const char* kind;
    };
    for (const Row& row : {Row{"whole", fit.whole, presets[i].whole, "fitted"},
                           Row{"uncertain", fit.uncertain, presets[i].uncertain, "prediction"},
                           Row{"certain", fit.certain, presets[i].certain, "prediction"}}) {
      const std::string item = fmt::format("{} {}", presets[i].name, row.name);
      const std::string section = "Table II, MANNERS-DB+ (twin, SYNTHETIC)";
      Add(r, section, item + " RMSE", row.paper.rmse, row.ours.rmse, row.kind);
      Add(r, section, item + " RMSE std", row.paper.rmse_std, row.ours.rmse_std, "prediction",
          "std over annotations of the per-annotation RMSE (the paper does not define its std)");
      Add(r, section, item + " PCC", row.paper.pcc, row.ours.pcc, row.kind);
      Add(r, section, item + " CCC", row.paper.ccc, row.ours.ccc, row.kind);
      cells.push_back({{"llm", presets[i].name}, {"subset", row.name}, {"paper_rmse", row.paper.rmse},
                       {"ours_rmse", row.ours.rmse}, {"paper_pcc", row.paper.pcc}, {"ours_pcc", row.ours.pcc},
                       {"paper_ccc", row.paper.ccc}, {"ours_ccc", row.ours.ccc}});
    }
  }
  (void)cal;
  fig["table2"] = cells;
}

// Table II on real MANNERS-DB: the two real result files (Zhang et al.'s
// models; the paper's Table II is on MANNERS-DB+, so these have no paper
// cell: rows with paper = NaN are the project's real numbers alone).
Status TableTwoReal(ReproduceResult& r, const data::Dataset& real, const std::string& dir, const ReproduceOptions& o) {
  Say(o, "Table II on real MANNERS-DB (real flan-t5-xxl and text-davinci-003 outputs)");
  GRACE_ASSIGN_OR_RETURN(const WeakLabels weak, ComputeWeakLabels(real, 10, 0));
  for (const char* file : {"manners_db_t5_results.csv", "manners_db_davinci_results.csv"}) {
    LlmSource src;
    src.results = dir + "/" + file;
    GRACE_ASSIGN_OR_RETURN(const LlmScores llm, LoadLlmScores(real, src));
    const LlmEvaluation ev = EvaluateLlm(real, llm, weak.label);
    for (const auto& row : ev.rows) {
      const std::string item = llm.name + " " + row.subset;
      Add(r, "Table II, MANNERS-DB (real outputs; no paper counterpart)", item + " RMSE", kNaN, row.scores.rmse, "real");
      Add(r, "Table II, MANNERS-DB (real outputs; no paper counterpart)", item + " PCC", kNaN, row.scores.pcc, "real");
      Add(r, "Table II, MANNERS-DB (real outputs; no paper counterpart)", item + " CCC", kNaN, row.scores.ccc, "real");
    }
    // Zhang et al.'s published scene-mean RMSE (the anchor of docs/METHOD.md 1.3).
    const double published = std::string(file).find("t5") != std::string::npos ? 0.7390 : 0.7370;
    Add(r, "Table II, MANNERS-DB (real outputs; no paper counterpart)", llm.name + " scene-mean RMSE (Zhang et al.)",
        published, ev.scene_mean_rmse, "real");
  }
  return Status::Ok();
}

Status TableThreeTwin(ReproduceResult& r, const data::Dataset& twin, const Budget& b, const ReproduceOptions& o,
                      nlohmann::json& fig) {
  const auto presets = data::SimLlmPresets();
  std::vector<LlmScores> llms;
  for (const auto& p : presets) {
    GRACE_ASSIGN_OR_RETURN(LlmScores s, LlmScoresFromPreset(twin, std::string(p.name)));
    llms.push_back(std::move(s));
  }
  std::vector<ApproachJob> jobs = {{Approach::kMlp, nullptr}};
  const Approach correctors[5] = {Approach::kAe, Approach::kVae, Approach::kDae, Approach::kGrace, Approach::kGraceN};
  for (size_t l = 0; l < llms.size(); ++l) {
    for (Approach a : correctors) jobs.push_back({a, &llms[l]});
  }
  Say(o, fmt::format("Table III on the twin: {} models x {} outer folds, at most {} epochs, {} threads", jobs.size(),
                     b.outer_folds, b.max_epochs, o.threads));
  EvalOptions opt = ScoreOptions(b, 0);
  int trained = 0;
  const int total = static_cast<int>(jobs.size()) * b.outer_folds;
  opt.on_model = [&](const std::string& what) {
    if (++trained % 5 == 0 || trained == total) Say(o, fmt::format("  Table III: {}/{} models ({})", trained, total, what));
  };
  const auto results = EvaluateApproaches(twin, jobs, opt, o.threads);
  const std::string section = "Table III, MANNERS-DB+ (twin, SYNTHETIC)";
  nlohmann::json cells = nlohmann::json::array();
  for (size_t j = 0; j < jobs.size(); ++j) {
    if (!results[j].ok()) return results[j].status().WithContext(std::string(ApproachName(jobs[j].approach)));
    const RegressionScores& s = results[j]->scores;
    if (jobs[j].approach == Approach::kMlp) {
      const auto& p = paper::kMlpOnFeatures;
      Add(r, section, "MLP on features RMSE", p.rmse, s.rmse, "prediction");
      Add(r, section, "MLP on features PCC", p.pcc, s.pcc, "prediction");
      Add(r, section, "MLP on features CCC", p.ccc, s.ccc, "prediction");
      continue;
    }
    const size_t l = (j - 1) / 5;
    const std::string approach(ApproachName(jobs[j].approach));
    for (const auto& row : paper::kTableThree) {
      if (row.approach != approach) continue;
      const auto& p = row.cells[l];
      const std::string item = fmt::format("{} with {}", approach, presets[l].name);
      const bool grace = jobs[j].approach == Approach::kGrace || jobs[j].approach == Approach::kGraceN;
      const std::string kind = "prediction";
      const std::string note = grace ? "GRACE rows are never fitted" : "";
      Add(r, section, item + " RMSE", p.rmse, s.rmse, kind, note);
      Add(r, section, item + " PCC", p.pcc, s.pcc, kind, note);
      Add(r, section, item + " CCC", p.ccc, s.ccc, kind, note);
      cells.push_back({{"llm", presets[l].name}, {"approach", approach}, {"paper_rmse", p.rmse}, {"ours_rmse", s.rmse},
                       {"paper_pcc", p.pcc}, {"ours_pcc", s.pcc}});
    }
  }
  Add(r, section, "GRACE with GPT-4o (left side) RMSE", paper::kGraceGpt4oLeftSide.rmse, kNaN, "prediction",
      "the left side's GRACE row is the right side's GRACE with gpt-4o on all scenes; see that row");
  Add(r, section, "GRACE with GPT-4o (left side) PCC", paper::kGraceGpt4oLeftSide.pcc, kNaN, "prediction");
  Add(r, section, "GRACE with GPT-4o (left side) CCC", paper::kGraceGpt4oLeftSide.ccc, kNaN, "prediction");
  fig["table3"] = cells;
  return Status::Ok();
}

Status TableThreeReal(ReproduceResult& r, const data::Dataset& real, const std::string& dir, const Budget& b,
                      const ReproduceOptions& o) {
  std::vector<LlmScores> llms;
  for (const char* file : {"manners_db_t5_results.csv", "manners_db_davinci_results.csv"}) {
    LlmSource src;
    src.results = dir + "/" + file;
    GRACE_ASSIGN_OR_RETURN(LlmScores s, LoadLlmScores(real, src));
    llms.push_back(std::move(s));
  }
  std::vector<ApproachJob> jobs = {{Approach::kMlp, nullptr}};
  for (auto& l : llms) {
    for (Approach a : {Approach::kRawLlm, Approach::kAe, Approach::kVae, Approach::kDae}) jobs.push_back({a, &l});
  }
  Say(o, fmt::format("Table III on real MANNERS-DB: {} models", jobs.size()));
  const auto results = EvaluateApproaches(real, jobs, ScoreOptions(b, 0), o.threads);
  const std::string section = "Table III, MANNERS-DB (real; the paper's Table III is MANNERS-DB+)";
  for (size_t j = 0; j < jobs.size(); ++j) {
    if (!results[j].ok()) return results[j].status().WithContext(std::string(ApproachName(jobs[j].approach)));
    const RegressionScores& s = results[j]->scores;
    const std::string item = jobs[j].llm ? fmt::format("{} with {}", ApproachName(jobs[j].approach), jobs[j].llm->name)
                                         : std::string("MLP on features");
    const bool mlp = jobs[j].approach == Approach::kMlp;
    Add(r, section, item + " RMSE", mlp ? paper::kMlpOnFeatures.rmse : kNaN, s.rmse, "real",
        mlp ? "paper value is MANNERS-DB+'s" : "");
    Add(r, section, item + " PCC", mlp ? paper::kMlpOnFeatures.pcc : kNaN, s.pcc, "real");
    Add(r, section, item + " CCC", mlp ? paper::kMlpOnFeatures.ccc : kNaN, s.ccc, "real");
  }
  return Status::Ok();
}

}  // namespace

StatusOr<ReproduceResult> RunReproduce(const ReproduceOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  const Budget b = BudgetFor(o);
  ReproduceResult r;
  r.settings = fmt::format(
      "mode {}; twin seed {}, {} scenes per robot (sensitivity: {}); score models at most {} epochs, {}x{} folds; "
      "gate rows {} with {} candidates each; {} threads",
      o.quick ? "quick" : "full", o.seed, b.scenes_per_robot, b.sensitivity_scenes_per_robot, b.max_epochs,
      b.outer_folds, b.inner_folds, fmt::join(b.gate_rows, ", "), b.gate_candidates, o.threads);
  Say(o, "reading real MANNERS-DB from " + o.mannersdb_dir);
  GRACE_ASSIGN_OR_RETURN(const data::Dataset real, data::ReadMannersDbCsv(o.mannersdb_dir + "/not_normallized.csv"));

  // Calibration on the default-size twin (what `grace data calibrate` checks).
  Say(o, "calibration checks on the default twin (3 x 1,000 scenes)");
  data::TwinOptions full;
  full.seed = o.seed;
  GRACE_ASSIGN_OR_RETURN(const data::Dataset default_twin, data::GenerateTwin(real, full));
  r.calibration = data::CalibrateTwin(default_twin, real);
  for (const auto& k : r.calibration.checks) {
    Add(r, "Calibration checks (twin, SYNTHETIC)", k.name, k.target, k.twin, k.kind,
        fmt::format("bound {:.3f}, {}; target from {}", k.bound, k.passed ? "passed" : "FAILED", k.source));
  }
  const std::vector<int> labels = data::UncertainClusterLabels(default_twin);
  TableTwo(r, default_twin, labels, o, r.figures);
  GRACE_RETURN_IF_ERROR(TableTwoReal(r, real, o.mannersdb_dir, o));

  // The twin the trained models run on.
  data::TwinOptions small;
  small.seed = o.seed;
  small.scenes_per_robot = b.scenes_per_robot;
  GRACE_ASSIGN_OR_RETURN(const data::Dataset twin, data::GenerateTwin(real, small));
  r.twin_seed = o.seed;
  r.twin_scenes_per_robot = b.scenes_per_robot;
  GRACE_ASSIGN_OR_RETURN(r.twin_statistics, TwinStatisticsOf(twin));

  GRACE_RETURN_IF_ERROR(TableOne(r, real, false, b, o, r.figures));
  GRACE_RETURN_IF_ERROR(TableOne(r, default_twin, true, b, o, r.figures));
  GRACE_RETURN_IF_ERROR(GateReliability(r, default_twin, o));
  GRACE_RETURN_IF_ERROR(TableThreeReal(r, real, o.mannersdb_dir, b, o));
  GRACE_RETURN_IF_ERROR(TableThreeTwin(r, twin, b, o, r.figures));
  GRACE_RETURN_IF_ERROR(FigureThree(r, twin, b, o, r.figures));
  GRACE_RETURN_IF_ERROR(Sensitivity(r, real, b, o));
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

}  // namespace grace::eval
