// `grace train gate` and `grace eval gate`: the uncertainty gate's artifacts
// and the paper's Table I (nested CV of every family) for a dataset.
#include <chrono>
#include <fstream>
#include <map>
#include <memory>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/data/own_format.h"
#include "common/eval/calibration_eval.h"
#include "common/eval/gate_search.h"
#include "common/eval/gate_training.h"
#include "common/eval/nested_cv.h"
#include "common/eval/weak_labels.h"
#include "common/ml/gate/gate_artifact.h"
#include "tools/grace/command.h"
#include "tools/grace/progress.h"

namespace grace::cli {
namespace {

int Fail(const std::string& cmd, const Status& st) {
  std::cerr << "grace " << cmd << ": " << st.ToString() << "\n";
  return st.code() == StatusCode::kInvalidArgument ? 2 : 1;
}

std::vector<std::string> SplitComma(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

std::string DatasetLabel(const data::Dataset& ds) {
  return fmt::format("{}, {}{} scenes, {} annotations", core::DatasetKindName(ds.kind),
                     ds.synthetic ? "SYNTHETIC twin, " : "real, ", ds.scenes.size(), ds.annotations.size());
}

nlohmann::json WeakLabelsJson(const eval::WeakLabels& w) {
  nlohmann::json clusters = nlohmann::json::array();
  for (int c = 0; c < 2; ++c) {
    clusters.push_back({{"label", c == 0 ? "certain" : "uncertain"},
                        {"scenes", w.count[c]},
                        {"share", static_cast<double>(w.count[c]) / std::max<size_t>(1, w.label.size())},
                        {"mean_log_variance", {{"mean", w.mean_log_var[c]}, {"std", w.std_log_var[c]}}},
                        {"centroid_mean_variance", w.centroids.row(c).mean()}});
  }
  return {{"clusters", clusters},
          {"inertia", w.inertia},
          {"log_variance_epsilon", eval::kLogVarianceEpsilon},
          {"std_kind", "population (ddof=0) over the cluster's scenes"}};
}

// ---- train gate --------------------------------------------------------------

struct TrainArgs {
  std::string data, model, out;
  bool oversample = false;
  uint64_t seed = 0;
  int candidates = 0, threads = 2;
  bool no_cv = false;
  std::string calibration = "platt";
};

int RunTrain(const TrainArgs& a) {
  StatusOr<data::Dataset> ds = data::ReadDataset(a.data);
  if (!ds.ok()) return Fail("train gate", ds.status());
  StatusOr<ml::GateSpec> spec = ml::ParseGateSpec(a.model);
  if (!spec.ok()) return Fail("train gate", spec.status());
  if (a.oversample) spec->oversample = true;
  eval::TrainGateOptions opt;
  StatusOr<ml::CalibrationMethod> calibration = ml::ParseCalibrationMethod(a.calibration);
  if (!calibration.ok()) return Fail("train gate", calibration.status().WithContext("--calibration"));
  opt.calibration = *calibration;
  opt.seed = a.seed;
  opt.run_nested_cv = !a.no_cv;
  opt.cv.candidates = a.candidates;
  opt.cv.threads = a.threads;
  eval::NestedCvOptions count_opt = opt.cv;
  const int64_t search_fits =
      static_cast<int64_t>(a.candidates > 0 ? a.candidates : eval::DefaultCandidateCount(spec->family)) *
      opt.cv.inner_folds;
  const int64_t total = (opt.run_nested_cv ? eval::NestedCvFitCount(*spec, count_opt) : 0) + search_fits;
  Progress progress("train gate " + spec->name(), total);
  opt.cv.on_fits_done = [&](int64_t n) { progress.Add(n); };
  const auto start = std::chrono::steady_clock::now();
  StatusOr<nlohmann::json> artifact = eval::TrainGateArtifact(*ds, *spec, opt);
  progress.Finish();
  if (!artifact.ok()) return Fail("train gate", artifact.status());
  (*artifact)["dataset"]["source"] = a.data;
  Status st = ml::WriteGateArtifact(*artifact, a.out);
  if (!st.ok()) return Fail("train gate", st);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << fmt::format("wrote {} ({})\n", a.out, (*artifact)["model_id"].get<std::string>());
  std::cout << fmt::format("  data: {} [{}]\n", DatasetLabel(*ds), (*artifact)["dataset"]["hash"].get<std::string>());
  std::cout << "  hyper-parameters: " << (*artifact)["hyper_parameters"].dump() << "\n";
  std::cout << fmt::format("  threshold: {:.4f} (on the raw probability)\n", (*artifact)["threshold"].get<double>());
  const auto& cal = (*artifact)["calibration"];
  std::cout << fmt::format("  calibration: {} {} (out-of-fold Brier {:.4f}, ECE {:.4f}; compared: {})\n",
                           cal["method"].get<std::string>(), cal["params"].dump(), cal["oof_brier"].get<double>(),
                           cal["oof_ece"].get<double>(), cal["comparison"].dump());
  if (opt.run_nested_cv) {
    const auto& m = (*artifact)["cv_metrics"];
    std::cout << fmt::format("  nested CV: balanced accuracy {:.3f} ± {:.3f}, macro F1 {:.3f} ± {:.3f}, "
                             "macro precision {:.3f} ± {:.3f}\n",
                             m["balanced_accuracy"]["mean"].get<double>(), m["balanced_accuracy"]["std"].get<double>(),
                             m["f1_macro"]["mean"].get<double>(), m["f1_macro"]["std"].get<double>(),
                             m["precision_macro"]["mean"].get<double>(), m["precision_macro"]["std"].get<double>());
  }
  std::cout << fmt::format("  {:.1f} s\n", secs);
  return 0;
}

// ---- eval gate ---------------------------------------------------------------

struct EvalArgs {
  std::string data, json_out, folds_out, models;
  uint64_t seed = 0;
  int candidates = 0, threads = 2, outer = 5, inner = 5;
};

std::string Cell(const eval::MeanStd& m) { return fmt::format("{:.3f} ± {:.3f}", m.mean, m.std); }

std::string DisplayName(const ml::GateSpec& s) {
  static const std::map<ml::GateFamily, std::string> kNames = {
      {ml::GateFamily::kLr, "LR"},  {ml::GateFamily::kRf, "RF"},   {ml::GateFamily::kSvm, "SVM"},
      {ml::GateFamily::kSvmBagging, "SVM (B)"}, {ml::GateFamily::kGb, "GB"}, {ml::GateFamily::kKnn, "KNN"},
      {ml::GateFamily::kMlp, "MLP"}};
  return kNames.at(s.family) + (s.oversample ? " (Ov)" : "");
}

int RunEval(const EvalArgs& a) {
  StatusOr<data::Dataset> ds = data::ReadDataset(a.data);
  if (!ds.ok()) return Fail("eval gate", ds.status());
  std::vector<ml::GateSpec> specs;
  if (a.models.empty()) {
    specs = ml::TableOneSpecs();
  } else {
    for (const std::string& name : SplitComma(a.models)) {
      StatusOr<ml::GateSpec> s = ml::ParseGateSpec(name);
      if (!s.ok()) return Fail("eval gate", s.status());
      specs.push_back(*s);
    }
  }
  StatusOr<eval::WeakLabels> weak = eval::ComputeWeakLabels(*ds, 10, a.seed);
  if (!weak.ok()) return Fail("eval gate", weak.status());
  const Eigen::MatrixXd x = eval::SceneFeatureMatrix(*ds);
  eval::NestedCvOptions opt;
  opt.outer_folds = a.outer;
  opt.inner_folds = a.inner;
  opt.candidates = a.candidates;
  opt.seed = a.seed;
  opt.threads = a.threads;
  int64_t total = 0;
  for (const ml::GateSpec& s : specs) total += eval::NestedCvFitCount(s, opt);

  std::cerr << fmt::format("Table I on {} ({}): {} models, {}x{} nested CV, {} fits, {} threads\n", a.data,
                           DatasetLabel(*ds), specs.size(), a.outer, a.inner, total, a.threads);
  const auto start = std::chrono::steady_clock::now();
  std::vector<eval::NestedCvResult> results;
  {
    Progress progress("eval gate", total);
    opt.on_fits_done = [&](int64_t n) { progress.Add(n); };
    for (const ml::GateSpec& s : specs) {
      StatusOr<eval::NestedCvResult> r = eval::RunNestedCv(s, x, weak->label, opt);
      if (!r.ok()) return Fail("eval gate", r.status().WithContext(s.name()));
      results.push_back(std::move(*r));
    }
    progress.Finish();
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  // Table.
  std::cout << fmt::format("Table I: uncertainty gate, {} ({})\n", a.data, DatasetLabel(*ds));
  if (ds->synthetic) std::cout << "NOTE: SYNTHETIC data (MANNERS-DB+ twin), not the paper's real MANNERS-DB+.\n";
  std::cout << fmt::format("{}x{} nested stratified CV, randomized search scored by balanced accuracy, seed {}; "
                           "mean ± population std over outer folds\n\n",
                           a.outer, a.inner, a.seed);
  std::cout << fmt::format("{:<10} {:>15} {:>15} {:>17} {:>6} {:>8}\n", "model", "balanced acc", "macro F1",
                           "macro precision", "cand.", "time s");
  for (const eval::NestedCvResult& r : results) {
    const int cand = a.candidates > 0 ? a.candidates : eval::DefaultCandidateCount(r.spec.family);
    std::cout << fmt::format("{:<10} {:>15} {:>15} {:>17} {:>6} {:>8.1f}\n", DisplayName(r.spec),
                             Cell(r.balanced_accuracy), Cell(r.f1_macro), Cell(r.precision_macro), cand, r.seconds);
  }
  // Calibration of P(uncertain) on the pooled outer-fold predictions.
  std::vector<std::vector<eval::CalibrationRow>> calibration;
  for (const eval::NestedCvResult& r : results) {
    StatusOr<std::vector<eval::CalibrationRow>> c = eval::CompareCalibrations(r, weak->label, a.seed);
    if (!c.ok()) return Fail("eval gate", c.status().WithContext(r.spec.name()));
    calibration.push_back(std::move(*c));
  }
  std::cout << "\nP(uncertain) calibration on the outer folds' out-of-fold predictions (each calibrator fitted on "
               "4/5 of them, scored on the rest; ECE 10 bins; lower is better)\n";
  std::cout << fmt::format("{:<10} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8}\n", "model", "Brier", "Platt", "isotonic",
                           "ECE", "Platt", "isotonic");
  for (size_t k = 0; k < results.size(); ++k) {
    const auto& c = calibration[k];
    std::cout << fmt::format("{:<10} {:>8.4f} {:>8.4f} {:>8.4f} {:>8.4f} {:>8.4f} {:>8.4f}\n",
                             DisplayName(results[k].spec), c[0].brier, c[1].brier, c[2].brier, c[0].ece, c[1].ece,
                             c[2].ece);
  }
  std::cout << fmt::format("\nweak labels (k-means++ k=2, 10 restarts, inertia {:.2f}):\n", weak->inertia);
  for (int c = 0; c < 2; ++c) {
    std::cout << fmt::format("  {:<9} {:>4} scenes ({:.1f}%), mean log-variance {:.3f} ± {:.3f}\n",
                             c == 0 ? "certain" : "uncertain", weak->count[c],
                             100.0 * weak->count[c] / std::max<size_t>(1, weak->label.size()), weak->mean_log_var[c],
                             weak->std_log_var[c]);
  }
  std::cout << fmt::format("total {:.1f} s\n", secs);

  if (!a.json_out.empty()) {
    // Top level: one key per model name (lr, rf, svm, ...), plus "weak_labels",
    // "dataset" and "settings".
    nlohmann::json j;
    for (const eval::NestedCvResult& r : results) {
      nlohmann::json m = eval::NestedCvToJson(r, false);
      m["search_space"] = eval::SearchSpaceDescription(r.spec.family);
      m["candidates"] = a.candidates > 0 ? a.candidates : eval::DefaultCandidateCount(r.spec.family);
      m["calibration"] = eval::CalibrationRowsJson(calibration[static_cast<size_t>(&r - results.data())]);
      j[r.spec.name()] = std::move(m);
    }
    j["weak_labels"] = WeakLabelsJson(*weak);
    j["dataset"] = {{"path", a.data},
                    {"kind", std::string(core::DatasetKindName(ds->kind))},
                    {"synthetic", ds->synthetic},
                    {"scenes", ds->scenes.size()},
                    {"annotations", ds->annotations.size()},
                    {"hash", eval::DatasetHash(*ds)}};
    j["settings"] = {{"outer_folds", a.outer}, {"inner_folds", a.inner}, {"seed", a.seed},
                     {"threads", a.threads}, {"seconds", secs}};
    std::ofstream out(a.json_out);
    out << j.dump(2) << "\n";
    if (!out.good()) return Fail("eval gate", NotFound("cannot write " + a.json_out));
    std::cerr << "wrote " << a.json_out << "\n";
  }
  if (!a.folds_out.empty()) {
    // Everything the scikit-learn parity script needs: features, labels and,
    // per model, the outer/inner fold indices, candidates and our scores.
    nlohmann::json j;
    nlohmann::json rows = nlohmann::json::array();
    for (Eigen::Index i = 0; i < x.rows(); ++i) {
      std::vector<double> r(x.cols());
      for (Eigen::Index k = 0; k < x.cols(); ++k) r[k] = x(i, k);
      rows.push_back(std::move(r));
    }
    j["features"] = rows;
    j["labels"] = weak->label;
    j["feature_names"] = ml::ModelFeatureNames(ds->kind);
    for (const eval::NestedCvResult& r : results) j["models"][r.spec.name()] = eval::NestedCvToJson(r, true);
    std::ofstream out(a.folds_out);
    out << j.dump() << "\n";
    if (!out.good()) return Fail("eval gate", NotFound("cannot write " + a.folds_out));
    std::cerr << "wrote " << a.folds_out << "\n";
  }
  return 0;
}

void Register(CLI::App& root) {
  CLI::App* train = GetOrAddSubcommand(root, "train", "Train models and write their artifacts");
  CLI::App* gate_train = train->add_subcommand("gate", "Train an uncertainty-gate classifier on all scenes");
  auto t = std::make_shared<TrainArgs>();
  gate_train->add_option("--data", t->data, "Dataset (MANNERS-DB CSV or the project's own format)")->required();
  gate_train->add_option("--model", t->model, "svm, svm-bagging, lr, rf, gb, knn or mlp")->required();
  gate_train->add_flag("--oversample", t->oversample, "Randomly oversample the minority class (any family)");
  gate_train->add_option("--seed", t->seed, "Seed for weak labels, folds, search and training")->default_val(0);
  gate_train->add_option("--candidates", t->candidates, "Randomized-search candidates (0 = family default)")
      ->default_val(0);
  gate_train->add_option("--threads", t->threads, "Worker threads")->default_val(2);
  gate_train->add_flag("--no-cv", t->no_cv, "Skip the nested CV that fills the artifact's cv_metrics");
  gate_train->add_option("--calibration", t->calibration,
                         "Calibration of P(uncertain), fitted on out-of-fold predictions: none, platt or isotonic "
                         "(platt: measured best, see README)")
      ->capture_default_str();
  gate_train->add_option("--out", t->out, "Artifact file (JSON)")->required();
  gate_train->callback([t] { ExitCode() = RunTrain(*t); });

  CLI::App* eval = GetOrAddSubcommand(root, "eval", "Evaluate models (the paper's tables)");
  CLI::App* gate_eval = eval->add_subcommand("gate", "Table I: nested CV of every gate family, weak-label stats");
  auto e = std::make_shared<EvalArgs>();
  gate_eval->add_option("--data", e->data, "Dataset (MANNERS-DB CSV or the project's own format)")->required();
  gate_eval->add_option("--json", e->json_out, "Also write the table as JSON");
  gate_eval->add_option("--seed", e->seed, "Seed")->default_val(0);
  gate_eval->add_option("--models", e->models,
                        "Comma-separated rows (default all ten: lr,rf,svm,svm_bagging,gb,gb_oversampled,knn,"
                        "knn_oversampled,mlp,mlp_oversampled)");
  gate_eval->add_option("--candidates", e->candidates, "Candidates per family (0 = family defaults)")->default_val(0);
  gate_eval->add_option("--threads", e->threads, "Worker threads")->default_val(2);
  gate_eval->add_option("--outer-folds", e->outer, "Outer folds")->default_val(5);
  gate_eval->add_option("--inner-folds", e->inner, "Inner folds")->default_val(5);
  gate_eval->add_option("--folds-out", e->folds_out,
                        "Write features, labels, fold indices, candidates and scores (for the sklearn parity script)");
  gate_eval->callback([e] { ExitCode() = RunEval(*e); });
}

CommandGroup kGroup("gate", Register);

}  // namespace
}  // namespace grace::cli
