// The GRACE autoencoder and score evaluation commands:
//   grace eval llm     Table II for LLM outputs (real result files or presets)
//   grace eval scores  Table III (scene-feature models; LLM-score correctors)
//   grace train ae     train one corrector and write its artifact
//   grace explain      most likely explanations for human scores (Figure 3)
#include <chrono>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/core/explanation.h"
#include "common/data/own_format.h"
#include "common/eval/approaches.h"
#include "common/eval/corrector_training.h"
#include "common/eval/llm_eval.h"
#include "common/eval/llm_scores.h"
#include "common/eval/score_cv.h"
#include "common/eval/weak_labels.h"
#include "common/ml/nn/grace_model.h"
#include "tools/grace/command.h"
#include "tools/grace/progress.h"

namespace grace::cli {
namespace {

int FailWith(const std::string& cmd, const Status& st) {
  std::cerr << "grace " << cmd << ": " << st.ToString() << "\n";
  return st.code() == StatusCode::kInvalidArgument ? 2 : 1;
}

std::string DataLabel(const data::Dataset& ds) {
  return fmt::format("{} ({}), {} scenes, {} annotations", ds.source,
                     ds.synthetic ? "SYNTHETIC twin" : "real", ds.scenes.size(), ds.annotations.size());
}

Status WriteJson(const nlohmann::json& j, const std::string& path) {
  std::ofstream out(path);
  if (!out) return Unavailable("cannot write '" + path + "'");
  out << j.dump(2) << "\n";
  return out ? Status::Ok() : Unavailable("writing '" + path + "' failed");
}

StatusOr<std::vector<int>> WeakLabelsOf(const data::Dataset& ds) {
  GRACE_ASSIGN_OR_RETURN(const eval::WeakLabels w, eval::ComputeWeakLabels(ds, 10, 0));
  return w.label;
}

// ---- eval llm -----------------------------------------------------------------

struct EvalLlmArgs {
  std::string data, json_out;
  std::vector<std::string> results, presets;
  uint64_t seed = 0;
};

int RunEvalLlm(const EvalLlmArgs& a) {
  auto ds = data::ReadDataset(a.data);
  if (!ds.ok()) return FailWith("eval llm", ds.status());
  const auto sources = eval::ResolveLlmSources(*ds, a.data, a.results, a.presets, true);
  if (sources.empty())
    return FailWith("eval llm", InvalidArgument("no LLM outputs: give --llm-results CSV or --llm PRESET"));
  auto weak = WeakLabelsOf(*ds);
  if (!weak.ok()) return FailWith("eval llm", weak.status());
  std::cout << "Table II: LLM scores vs human scores. Data: " << DataLabel(*ds) << "\n";
  std::cout << "  weak labels: k-means++ (k=2, 10 restarts, seed 0) on per-scene score variances of all scenes\n";
  std::cout << "  RMSE ± std over 5 scene-grouped folds; PCC, CCC over all (annotation, action) pairs\n\n";
  nlohmann::json out = {{"data", ds->source}, {"synthetic", ds->synthetic}, {"llms", nlohmann::json::array()}};
  for (const auto& src : sources) {
    auto llm = eval::LoadLlmScores(*ds, src, true);
    if (!llm.ok()) return FailWith("eval llm", llm.status());
    std::optional<eval::LlmScores> raw;
    if (!src.results.empty()) {
      auto r = eval::LoadLlmScores(*ds, src, false);
      if (!r.ok()) return FailWith("eval llm", r.status());
      raw = std::move(*r);
    }
    const auto ev = eval::EvaluateLlm(*ds, *llm, *weak, raw ? &*raw : nullptr, a.seed);
    std::cout << fmt::format("{}{}\n", ev.llm, ev.synthetic ? "  [SYNTHETIC]" : "");
    std::cout << fmt::format("  {:<10} {:>6} {:>7} {:>16} {:>7} {:>7}\n", "subset", "scenes", "pairs", "RMSE", "PCC", "CCC");
    for (const auto& r : ev.rows)
      std::cout << fmt::format("  {:<10} {:>6} {:>7} {:>8.4f} ± {:.4f} {:>7.4f} {:>7.4f}\n", r.subset, r.scenes,
                               r.scores.pairs, r.scores.rmse, r.scores.rmse_std, r.scores.pcc, r.scores.ccc);
    std::cout << fmt::format("  scene-mean RMSE (Zhang et al.; renormalised probabilities): {:.4f} over {} scene-action pairs\n",
                             ev.scene_mean_rmse, ev.scene_action_pairs);
    if (ev.scene_mean_rmse_raw)
      std::cout << fmt::format("  scene-mean RMSE with the probabilities as stored (not renormalised): {:.4f}\n",
                               *ev.scene_mean_rmse_raw);
    std::cout << "\n";
    out["llms"].push_back(ev.ToJson());
  }
  if (!a.json_out.empty()) {
    Status st = WriteJson(out, a.json_out);
    if (!st.ok()) return FailWith("eval llm", st);
  }
  return 0;
}

// ---- eval scores --------------------------------------------------------------

struct EvalScoresArgs {
  std::string data, json_out, export_folds, grid = "paper", approaches;
  std::vector<std::string> results, presets;
  uint64_t seed = 0;
  int max_epochs = 200, inner_rounds = 1, threads = 1, outer = 5, inner = 5;
};

// One row of Table III: an approach, with the LLM whose scores it corrects.
struct TableRow {
  eval::Approach approach;
  int llm = -1;  // index into llms, -1 for feature models
};

void PrintResult(const eval::ApproachResult& r) {
  std::cout << fmt::format("  {:<11} {:>6} {:>7} {:>8.4f} ± {:.4f} {:>7.4f} {:>7.4f}\n", eval::ApproachName(r.approach),
                           r.scenes, r.annotations, r.scores.rmse, r.scores.rmse_std, r.scores.pcc, r.scores.ccc);
}

int RunEvalScores(const EvalScoresArgs& a) {
  auto ds = data::ReadDataset(a.data);
  if (!ds.ok()) return FailWith("eval scores", ds.status());
  auto grid = eval::NamedGrid(a.grid);
  if (!grid.ok()) return FailWith("eval scores", grid.status());
  eval::EvalOptions opt;
  opt.seed = a.seed;
  opt.grid = *grid;
  opt.grid_name = a.grid;
  opt.inner_rounds = a.inner_rounds;
  opt.outer_folds = a.outer;
  opt.inner_folds = a.inner;
  opt.train.max_epochs = a.max_epochs;
  const auto sources = eval::ResolveLlmSources(*ds, a.data, a.results, a.presets, true);
  std::vector<eval::LlmScores> llms;
  for (const auto& src : sources) {
    auto l = eval::LoadLlmScores(*ds, src);
    if (!l.ok()) return FailWith("eval scores", l.status());
    llms.push_back(std::move(*l));
  }
  if (!a.export_folds.empty()) {
    if (llms.empty()) return FailWith("eval scores", InvalidArgument("--export-folds needs an LLM"));
    Status st = eval::ExportFolds(*ds, llms[0], opt, a.export_folds);
    if (!st.ok()) return FailWith("eval scores", st);
    std::cerr << "wrote folds of " << llms[0].name << " to " << a.export_folds << "\n";
  }
  bool has_explanations = false;
  for (const auto& ann : ds->annotations) has_explanations |= ann.explanation.has_value();
  std::vector<eval::Approach> wanted;
  if (a.approaches.empty()) {
    wanted = {eval::Approach::kTrainMean, eval::Approach::kMlp, eval::Approach::kRawLlm, eval::Approach::kAe,
              eval::Approach::kVae,       eval::Approach::kDae};
    if (has_explanations) {
      wanted.push_back(eval::Approach::kGrace);
      wanted.push_back(eval::Approach::kGraceN);
    }
  } else {
    std::stringstream in(a.approaches);
    std::string item;
    while (std::getline(in, item, ',')) {
      auto ap = eval::ParseApproach(item);
      if (!ap.ok()) return FailWith("eval scores", ap.status());
      if (eval::NeedsExplanations(*ap) && !has_explanations)
        return FailWith("eval scores", FailedPrecondition(item + " needs explanation labels; " + a.data + " has none"));
      wanted.push_back(*ap);
    }
  }
  std::vector<TableRow> rows;
  for (auto ap : wanted) {
    if (!eval::UsesLlm(ap)) {
      rows.push_back({ap, -1});
    } else {
      for (size_t l = 0; l < llms.size(); ++l) rows.push_back({ap, static_cast<int>(l)});
    }
  }
  int64_t total = 0;
  for (const auto& j : rows) total += j.approach == eval::Approach::kRawLlm || j.approach == eval::Approach::kTrainMean ? 0 : opt.outer_folds;
  Progress progress("eval scores (models trained)", total);
  opt.on_model = [&](const std::string& what) {
    if (what.rfind("llm ", 0) != 0 && what.rfind("train-mean ", 0) != 0) progress.Add(1);
  };
  std::vector<eval::ApproachJob> tasks;
  for (const auto& j : rows) tasks.push_back({j.approach, j.llm >= 0 ? &llms[j.llm] : nullptr});
  const auto start = std::chrono::steady_clock::now();
  // One task per (approach, outer fold) on the pool; same results as one by one.
  std::vector<StatusOr<eval::ApproachResult>> results = eval::EvaluateApproaches(*ds, tasks, opt, a.threads);
  progress.Finish();
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  nlohmann::json out = {{"data", ds->source},
                        {"synthetic", ds->synthetic},
                        {"protocol", eval::ProtocolJson(opt)},
                        {"feature_models", nlohmann::json::array()},
                        {"correctors", nlohmann::json::array()},
                        {"seconds", secs}};
  std::cout << "Table III: score models, nested " << opt.outer_folds << "x" << opt.inner_folds
            << " CV grouped by scene. Data: " << DataLabel(*ds) << "\n";
  std::cout << fmt::format("  {:<11} {:>6} {:>7} {:>16} {:>7} {:>7}\n", "approach", "scenes", "annots", "RMSE", "PCC", "CCC");
  std::cout << "Left: from scene features\n";
  for (size_t i = 0; i < rows.size(); ++i) {
    if (rows[i].llm >= 0) continue;
    if (!results[i].ok()) return FailWith("eval scores", results[i].status());
    PrintResult(results[i].value());
    out["feature_models"].push_back(results[i].value().ToJson());
  }
  for (size_t l = 0; l < llms.size(); ++l) {
    std::cout << "Right: correcting " << llms[l].name << (llms[l].synthetic || ds->synthetic ? "  [SYNTHETIC]" : "") << "\n";
    for (size_t i = 0; i < rows.size(); ++i) {
      if (rows[i].llm != static_cast<int>(l)) continue;
      if (!results[i].ok()) return FailWith("eval scores", results[i].status());
      PrintResult(results[i].value());
      out["correctors"].push_back(results[i].value().ToJson());
    }
  }
  std::cout << fmt::format("({:.0f} s)\n", secs);
  if (!a.json_out.empty()) {
    Status st = WriteJson(out, a.json_out);
    if (!st.ok()) return FailWith("eval scores", st);
  }
  return 0;
}

// ---- train ae -----------------------------------------------------------------

struct TrainAeArgs {
  std::string data, results, preset, variant = "grace", out;
  uint64_t seed = 0;
  int max_epochs = 200;
};

int RunTrainAe(const TrainAeArgs& a) {
  auto ds = data::ReadDataset(a.data);
  if (!ds.ok()) return FailWith("train ae", ds.status());
  if (a.results.empty() == a.preset.empty())
    return FailWith("train ae", InvalidArgument("give exactly one of --llm PRESET or --llm-results CSV"));
  auto llm = eval::LoadLlmScores(*ds, eval::LlmSource{a.results, a.preset});
  if (!llm.ok()) return FailWith("train ae", llm.status());
  auto approach = eval::ParseApproach(a.variant);
  if (!approach.ok()) return FailWith("train ae", approach.status());
  eval::TrainAeOptions opt;
  opt.approach = *approach;
  opt.seed = a.seed;
  opt.train.max_epochs = a.max_epochs;
  Progress progress("train ae " + a.variant + " (epochs)", a.max_epochs);
  double last_val = 0;
  opt.train.on_epoch = [&](int epoch, double, double val, double) {
    progress.Set(epoch);
    last_val = val;
  };
  const auto start = std::chrono::steady_clock::now();
  auto model = eval::TrainCorrector(*ds, *llm, opt);
  progress.Finish();
  if (!model.ok()) return FailWith("train ae", model.status());
  Status st = (*model)->Save(a.out);
  if (!st.ok()) return FailWith("train ae", st);
  const auto& m = (*model)->metadata();
  std::cout << fmt::format("wrote {} ({}){}\n", a.out, (*model)->model_id(),
                           m.value("synthetic", false) ? "  [SYNTHETIC data]" : "");
  std::cout << fmt::format("  data: {}; LLM: {}\n", DataLabel(*ds), llm->name);
  std::cout << fmt::format("  epochs {} (kept {}), validation loss {:.5f}\n", m["training"]["report"]["epochs"].get<int>(),
                           m["training"]["report"]["best_epoch"].get<int>(),
                           m["training"]["report"]["best_val_loss"].get<double>());
  std::cout << fmt::format("  validation (correction): RMSE {:.4f}, PCC {:.4f}, CCC {:.4f}\n",
                           m["metrics"]["validation"]["rmse"].get<double>(),
                           m["metrics"]["validation"]["pcc"].get<double>(),
                           m["metrics"]["validation"]["ccc"].get<double>());
  std::cout << fmt::format("  {:.1f} s\n",
                           std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return 0;
}

// ---- explain ------------------------------------------------------------------

struct ExplainArgs {
  std::string model, scores;
  int top = 3;
  bool json = false;
};

int RunExplain(const ExplainArgs& a) {
  auto model = ml::GraceModel::Load(a.model);
  if (!model.ok()) return FailWith("explain", model.status());
  const ml::GraceModel& m = **model;
  if (!m.has_explanations())
    return FailWith("explain", FailedPrecondition(a.model + " is a '" + m.metadata().value("variant", "?") +
                                                  "' model without explanations; train --variant grace"));
  std::vector<double> scores;
  {
    std::stringstream in(a.scores);
    std::string item;
    while (std::getline(in, item, ',')) {
      try {
        size_t used = 0;
        const double v = std::stod(item, &used);
        if (used != item.size()) throw std::invalid_argument(item);
        scores.push_back(v);
      } catch (const std::exception&) {
        return FailWith("explain", InvalidArgument("--scores: '" + item + "' is not a number"));
      }
    }
  }
  if (static_cast<int>(scores.size()) != m.slot_count())
    return FailWith("explain", InvalidArgument(fmt::format("--scores: {} values, the model has {} action slots",
                                                           scores.size(), m.slot_count())));
  Eigen::MatrixXf in(1, m.slot_count());
  for (int s = 0; s < m.slot_count(); ++s) {
    Status st = core::ValidateScore(scores[s], fmt::format("--scores[{}]", s));
    if (!st.ok()) return FailWith("explain", st);
    in(0, s) = static_cast<float>(scores[s]);
  }
  const auto out = m.Explain(in);
  std::array<double, core::kCategoryCount> e;
  for (int c = 0; c < core::kCategoryCount; ++c) e[c] = out.explanations(0, c);
  const auto readings = core::ReadExplanation(e);
  nlohmann::json j = {{"model", m.model_id()}, {"scores", scores}, {"explanations", nlohmann::json::array()}};
  if (!a.json) {
    std::cout << fmt::format("model {}{}\n", m.model_id(), m.metadata().value("synthetic", false) ? " (trained on SYNTHETIC data)" : "");
    std::cout << "scores:";
    const auto& names = m.metadata()["actions"];
    for (int s = 0; s < m.slot_count(); ++s) std::cout << fmt::format(" {}={}", names[s].get<std::string>(), scores[s]);
    std::cout << "\nmost likely explanations:\n";
  }
  for (size_t i = 0; i < readings.size(); ++i) {
    const auto& r = readings[i];
    const auto& spec = core::Categories()[static_cast<int>(r.category)];
    const std::string_view pole = r.pole > 0 ? spec.positive : r.pole < 0 ? spec.negative : "neutral";
    j["explanations"].push_back({{"category", spec.key}, {"pole", r.pole}, {"reading", pole},
                                 {"probability", r.probability}, {"value", r.value}});
    if (!a.json)
      std::cout << fmt::format("  {}{} {:<17} {:<10} p={:.3f}  (E'={:.3f})\n", i < static_cast<size_t>(a.top) ? "*" : " ",
                               i + 1, spec.key, pole, r.probability, r.value);
  }
  if (a.json) std::cout << j.dump(2) << "\n";
  return 0;
}

void Register(CLI::App& root) {
  CLI::App* eval = GetOrAddSubcommand(root, "eval", "Evaluate models (the paper's tables)");

  CLI::App* llm = eval->add_subcommand("llm", "Table II: LLM scores vs human scores (whole, uncertain, certain)");
  auto l = std::make_shared<EvalLlmArgs>();
  llm->add_option("--data", l->data, "Dataset (MANNERS-DB CSV or the project's own format)")->required();
  llm->add_option("--llm-results", l->results, "MANNERS-DB LLM result CSV (repeatable)");
  llm->add_option("--llm", l->presets, "Simulated LLM preset, or 'all' (repeatable; SYNTHETIC)");
  llm->add_option("--json", l->json_out, "Also write the table as JSON");
  llm->add_option("--seed", l->seed, "Seed of the folds for the RMSE std")->default_val(0);
  llm->callback([l] { ExitCode() = RunEvalLlm(*l); });

  CLI::App* sc = eval->add_subcommand("scores", "Table III: score models from scene features and LLM-score correctors");
  auto s = std::make_shared<EvalScoresArgs>();
  sc->add_option("--data", s->data, "Dataset (MANNERS-DB CSV or the project's own format)")->required();
  sc->add_option("--llm-results", s->results, "MANNERS-DB LLM result CSV (repeatable)");
  sc->add_option("--llm", s->presets, "Simulated LLM preset or 'all' (repeatable). Default: every LLM available");
  sc->add_option("--approaches", s->approaches, "Comma list of train-mean,mlp,llm,ae,vae,dae,grace,grace+n");
  sc->add_option("--grid", s->grid, "Inner-loop grid: paper (1 point) or small (4 points)")->default_val("paper");
  sc->add_option("--inner-rounds", s->inner_rounds, "Inner splits per grid point (1..inner folds)")->default_val(1);
  sc->add_option("--outer-folds", s->outer, "Outer folds")->default_val(5);
  sc->add_option("--inner-folds", s->inner, "Inner folds")->default_val(5);
  sc->add_option("--max-epochs", s->max_epochs, "Epoch limit")->default_val(200);
  sc->add_option("--seed", s->seed, "Seed of folds, initialisation and shuffling")->default_val(0);
  sc->add_option("--threads", s->threads, "Models trained in parallel (one task per approach and outer fold)")->default_val(1);
  sc->add_option("--json", s->json_out, "Also write the tables as JSON");
  sc->add_option("--export-folds", s->export_folds,
                 "Write the first LLM's samples with their folds (CSV) for tests/common/eval/torch_reference.py");
  sc->callback([s] { ExitCode() = RunEvalScores(*s); });

  CLI::App* train = GetOrAddSubcommand(root, "train", "Train models and write their artifacts");
  CLI::App* ae = train->add_subcommand("autoencoder", "Train the GRACE autoencoder (or a baseline corrector); write its artifact (alias: ae)");
  ae->alias("ae");
  auto t = std::make_shared<TrainAeArgs>();
  ae->add_option("--data", t->data, "Dataset (MANNERS-DB CSV or the project's own format)")->required();
  ae->add_option("--llm", t->preset, "Simulated LLM preset (SYNTHETIC)");
  ae->add_option("--llm-results", t->results, "MANNERS-DB LLM result CSV");
  ae->add_option("--variant", t->variant, "grace, grace+n, ae, vae or dae")->default_val("grace");
  ae->add_option("--seed", t->seed, "Seed")->default_val(0);
  ae->add_option("--max-epochs", t->max_epochs, "Epoch limit")->default_val(200);
  ae->add_option("--out", t->out, "Artifact file (JSON)")->required();
  ae->callback([t] { ExitCode() = RunTrainAe(*t); });

  CLI::App* ex = root.add_subcommand("explain", "Most likely explanations for human scores (GRACE model)");
  auto e = std::make_shared<ExplainArgs>();
  ex->add_option("--model", e->model, "GRACE model artifact")->required();
  ex->add_option("--scores", e->scores, "Human scores, one per action slot, comma-separated")->required();
  ex->add_option("--top", e->top, "Marked as most likely")->default_val(3);
  ex->add_flag("--json", e->json, "JSON output");
  ex->callback([e] { ExitCode() = RunExplain(*e); });
}

CommandGroup kGroup("autoencoder", Register);

}  // namespace
}  // namespace grace::cli
