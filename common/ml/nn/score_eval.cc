#include "common/ml/nn/score_eval.h"

#include <atomic>
#include <cmath>
#include <fstream>
#include <map>
#include <numeric>
#include <optional>
#include <sstream>
#include <thread>

#include "common/data/sim_llm.h"
#include "common/data/splits.h"
#include "common/ml/nn/dense_kernels.h"
#include "common/ml/nn/mlp.h"

namespace grace::ml {

using nn::Matrix;

int LlmScores::scenes_with_scores() const {
  int n = 0;
  for (const auto& s : per_scene) n += s.empty() ? 0 : 1;
  return n;
}

StatusOr<LlmScores> LlmScoresFromResults(const data::Dataset& dataset, const std::vector<data::LlmResultRow>& rows,
                                         std::string name, bool renormalize) {
  std::map<std::string, int> index;
  for (size_t i = 0; i < dataset.scenes.size(); ++i) index[dataset.scenes[i].id] = static_cast<int>(i);
  LlmScores out;
  out.name = std::move(name);
  out.per_scene.assign(dataset.scenes.size(), {});
  std::vector<std::vector<bool>> seen(dataset.scenes.size());
  const int slots = dataset.slot_count();
  for (const auto& row : rows) {
    auto it = index.find(row.scene_id);
    if (it == index.end())
      return NotFound("LLM results line " + std::to_string(row.line) + ": scene '" + row.scene_id +
                      "' is not in the dataset " + dataset.source);
    const core::Scene& scene = dataset.scenes[it->second];
    const auto slot = core::ActionSlot(dataset.kind, row.action, scene.using_circle());
    if (!slot)
      return InvalidArgument("LLM results line " + std::to_string(row.line) + ": action '" +
                             std::string(core::ActionKey(row.action)) + "' has no slot in scene " + row.scene_id);
    auto& v = out.per_scene[it->second];
    if (v.empty()) {
      v.assign(slots, 0.0);
      seen[it->second].assign(slots, false);
    }
    double score;
    if (renormalize) {
      score = data::ExpectedScore(row.probs);
    } else {
      score = 0;
      for (int j = 0; j < 5; ++j) score += (j + 1) * row.probs[j];
    }
    v[*slot] = score;
    seen[it->second][*slot] = true;
  }
  for (size_t s = 0; s < seen.size(); ++s) {
    for (int k = 0; k < static_cast<int>(seen[s].size()); ++k)
      if (!seen[s][k])
        return InvalidArgument("LLM results: scene '" + dataset.scenes[s].id + "' has no row for slot " +
                               std::to_string(k + 1));
  }
  return out;
}

StatusOr<LlmScores> LlmScoresFromPreset(const data::Dataset& dataset, const std::string& preset) {
  const data::SimLlmPreset* p = data::FindSimLlmPreset(preset);
  if (p == nullptr) {
    std::string names;
    for (const auto& q : data::SimLlmPresets()) names += (names.empty() ? "" : ", ") + std::string(q.name);
    return InvalidArgument("unknown --llm preset '" + preset + "' (one of: " + names + ")");
  }
  LlmScores out;
  out.name = preset + " (simulated)";
  out.synthetic = true;
  out.per_scene.resize(dataset.scenes.size());
  for (size_t i = 0; i < dataset.scenes.size(); ++i) {
    const core::Scene& scene = dataset.scenes[i];
    for (int s = 0; s < dataset.slot_count(); ++s) {
      const auto probs = data::SimulatedAnswerProbabilities(*p, scene, core::SlotAction(dataset.kind, s, scene.using_circle()));
      out.per_scene[i].push_back(data::ExpectedScore(probs));
    }
  }
  return out;
}

// ---------------------------------------------------------------- Table II

nlohmann::json LlmEvaluation::ToJson() const {
  nlohmann::json rows_json = nlohmann::json::array();
  for (const auto& r : rows)
    rows_json.push_back({{"subset", r.subset},
                         {"scenes", r.scenes},
                         {"pairs", r.scores.pairs},
                         {"rmse", r.scores.rmse},
                         {"rmse_std", r.scores.rmse_std},
                         {"pcc", r.scores.pcc},
                         {"ccc", r.scores.ccc}});
  nlohmann::json j = {{"llm", llm},
                      {"synthetic", synthetic},
                      {"rows", rows_json},
                      {"scene_mean_rmse", scene_mean_rmse},
                      {"scene_mean_rmse_definition",
                       "per scene x action: mean human score vs sum_j j*p_j with p renormalised to sum 1; RMSE "
                       "over the scene-action pairs (Zhang et al.)"},
                      {"scene_action_pairs", scene_action_pairs}};
  if (scene_mean_rmse_raw) j["scene_mean_rmse_raw_probabilities"] = *scene_mean_rmse_raw;
  return j;
}

namespace {

std::vector<int> SceneIndicesOf(const data::Dataset& ds, const std::vector<int>& annotations) {
  std::vector<int> g;
  g.reserve(annotations.size());
  for (int a : annotations) g.push_back(ds.annotations[a].scene_index);
  return g;
}

double SceneMeanRmse(const data::Dataset& ds, const LlmScores& llm, int* pairs) {
  const int slots = ds.slot_count();
  std::vector<std::vector<double>> sum(ds.scenes.size(), std::vector<double>(slots, 0.0));
  std::vector<int> count(ds.scenes.size(), 0);
  for (const auto& a : ds.annotations) {
    for (int s = 0; s < slots; ++s) sum[a.scene_index][s] += a.scores[s];
    ++count[a.scene_index];
  }
  std::vector<double> truth, pred;
  for (size_t i = 0; i < ds.scenes.size(); ++i) {
    if (llm.per_scene[i].empty() || count[i] == 0) continue;
    for (int s = 0; s < slots; ++s) {
      truth.push_back(sum[i][s] / count[i]);
      pred.push_back(llm.per_scene[i][s]);
    }
  }
  *pairs = static_cast<int>(truth.size());
  return Rmse(truth, pred);
}

}  // namespace

LlmEvaluation EvaluateLlm(const data::Dataset& dataset, const LlmScores& llm, const std::vector<int>& weak_labels,
                          const LlmScores* raw, uint64_t fold_seed) {
  LlmEvaluation ev;
  ev.llm = llm.name;
  ev.synthetic = llm.synthetic || dataset.synthetic;
  std::vector<int> annotations;
  for (size_t a = 0; a < dataset.annotations.size(); ++a)
    if (!llm.per_scene[dataset.annotations[a].scene_index].empty()) annotations.push_back(static_cast<int>(a));
  // RMSE std: over 5 scene-grouped folds of the scored annotations, the
  // same grouping as Table III.
  const std::vector<int> groups = SceneIndicesOf(dataset, annotations);
  const auto folds = data::GroupKFold(groups, 5, fold_seed);
  std::vector<int> fold_of(annotations.size(), 0);
  for (size_t f = 0; f < folds.size(); ++f)
    for (int i : folds[f].test) fold_of[i] = static_cast<int>(f);
  struct Subset {
    std::string name;
    int label;  // -1 = all
  };
  std::vector<Subset> subsets = {{"whole", -1}};
  if (!weak_labels.empty()) {
    subsets.push_back({"uncertain", 1});
    subsets.push_back({"certain", 0});
  }
  for (const auto& sub : subsets) {
    RegressionAccumulator acc;
    std::vector<bool> scene_used(dataset.scenes.size(), false);
    for (int f = 0; f < std::max<int>(1, static_cast<int>(folds.size())); ++f) {
      acc.BeginFold();
      for (size_t i = 0; i < annotations.size(); ++i) {
        if (!folds.empty() && fold_of[i] != f) continue;
        const auto& a = dataset.annotations[annotations[i]];
        if (sub.label >= 0 && weak_labels[a.scene_index] != sub.label) continue;
        scene_used[a.scene_index] = true;
        for (int s = 0; s < dataset.slot_count(); ++s) acc.Add(a.scores[s], llm.per_scene[a.scene_index][s]);
      }
    }
    LlmEvalRow row;
    row.subset = sub.name;
    row.scenes = static_cast<int>(std::count(scene_used.begin(), scene_used.end(), true));
    row.scores = acc.Scores();
    ev.rows.push_back(row);
  }
  ev.scene_mean_rmse = SceneMeanRmse(dataset, llm, &ev.scene_action_pairs);
  if (raw != nullptr) {
    int pairs = 0;
    ev.scene_mean_rmse_raw = SceneMeanRmse(dataset, *raw, &pairs);
  }
  return ev;
}

// --------------------------------------------------------------- Table III

std::string_view ApproachName(Approach a) {
  switch (a) {
    case Approach::kTrainMean: return "train-mean";
    case Approach::kMlp: return "mlp";
    case Approach::kRawLlm: return "llm";
    case Approach::kAe: return "ae";
    case Approach::kVae: return "vae";
    case Approach::kDae: return "dae";
    case Approach::kGrace: return "grace";
    case Approach::kGraceN: return "grace+n";
  }
  return "?";
}

StatusOr<Approach> ParseApproach(std::string_view name) {
  for (Approach a : {Approach::kTrainMean, Approach::kMlp, Approach::kRawLlm, Approach::kAe, Approach::kVae,
                     Approach::kDae, Approach::kGrace, Approach::kGraceN})
    if (ApproachName(a) == name) return a;
  return InvalidArgument("unknown approach/variant '" + std::string(name) +
                         "' (train-mean, mlp, llm, ae, vae, dae, grace, grace+n)");
}

bool UsesLlm(Approach a) { return a != Approach::kTrainMean && a != Approach::kMlp; }
bool NeedsExplanations(Approach a) { return a == Approach::kGrace || a == Approach::kGraceN; }

StatusOr<std::vector<GridPoint>> NamedGrid(const std::string& name) {
  if (name == "paper") return std::vector<GridPoint>{GridPoint{1e-3, 32}};
  if (name == "small")
    return std::vector<GridPoint>{GridPoint{1e-3, 32}, GridPoint{3e-4, 32}, GridPoint{1e-3, 16}, GridPoint{3e-4, 16}};
  return InvalidArgument("unknown --grid '" + name + "' (paper, small)");
}

nn::AeConfig ConfigFor(Approach approach, int slots, const GridPoint& point) {
  nn::AeConfig c;
  c.slots = slots;
  c.latent = point.latent;
  c.explanations = NeedsExplanations(approach);
  c.variational = approach == Approach::kVae;
  c.input_noise = (approach == Approach::kDae || approach == Approach::kGraceN) ? 0.2 : 0.0;
  return c;
}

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
          {"fold_rmse", fold_rmse},
          {"folds", fold_details}};
}

nlohmann::json ProtocolJson(const EvalOptions& o) {
  nlohmann::json grid = nlohmann::json::array();
  for (const auto& g : o.grid) grid.push_back(g.ToJson());
  return {{"outer_folds", o.outer_folds},
          {"inner_folds", o.inner_folds},
          {"inner_rounds", o.inner_rounds},
          {"grouping", "by scene (GroupKFold): no scene in two of train / validation / test"},
          {"validation", "inner fold 0 of the outer training part; drives LR schedule, early stopping, and the kept "
                         "epoch (best validation loss)"},
          {"grid_name", o.grid_name},
          {"grid", grid},
          {"grid_selection", "lowest mean validation loss over the first inner_rounds inner splits"},
          {"seed", o.seed},
          {"training", o.train.ToJson()},
          {"rmse_std", "population std (ddof 0) of the per-outer-fold RMSE"},
          {"pcc_ccc", "over all (annotation, action) pairs of the outer test folds pooled"},
          {"mlp_baseline", {{"inputs", "scene features (+ robot one-hot), min-max scaled on the training part"},
                            {"hidden", {128, 64}},
                            {"activation", "relu"},
                            {"output", "sigmoid on (s-1)/4"}}},
          {"correction_test_input", "(c0, S_LLM, E_human); explanation generation pairs are training-only"},
          {"dense_kernels", std::string(nn::kernels::Active())}};
}

namespace {

std::vector<float> ScaledScores(const std::vector<double>& scores) {
  std::vector<float> v(scores.size());
  for (size_t i = 0; i < scores.size(); ++i) v[i] = static_cast<float>((scores[i] - 1.0) / 4.0);
  return v;
}

// Pairs for the autoencoders: GRACE gets both conditions per annotation,
// the no-explanation correctors one (S_LLM -> S_human).
nn::AeSamples BuildAeSamples(const data::Dataset& ds, const LlmScores& llm, const std::vector<int>& annotations,
                             bool explanations, bool both_conditions) {
  const int slots = ds.slot_count();
  const int per = explanations && both_conditions ? 2 : 1;
  const Eigen::Index n = static_cast<Eigen::Index>(annotations.size()) * per;
  nn::AeSamples s;
  s.cond = Matrix::Zero(1, n);
  s.s_in.resize(slots, n);
  s.s_target.resize(slots, n);
  s.e_in = Matrix::Constant(core::kCategoryCount, n, 0.5f);
  s.e_target = Matrix::Constant(core::kCategoryCount, n, 0.5f);
  Eigen::Index col = 0;
  for (int ai : annotations) {
    const auto& a = ds.annotations[ai];
    const auto human = ScaledScores(a.scores);
    const auto llm_scaled = ScaledScores(llm.per_scene[a.scene_index]);
    Eigen::VectorXf labels = Eigen::VectorXf::Constant(core::kCategoryCount, 0.5f);
    if (a.explanation)
      for (int k = 0; k < core::kCategoryCount; ++k) labels(k) = static_cast<float>((*a.explanation)[k]);
    for (int c = 0; c < per; ++c, ++col) {
      s.cond(0, col) = static_cast<float>(c);
      for (int k = 0; k < slots; ++k) {
        s.s_in(k, col) = c == 0 ? llm_scaled[k] : human[k];
        s.s_target(k, col) = human[k];
      }
      if (explanations) {
        if (c == 0) s.e_in.col(col) = labels;  // c1 keeps E_noise = 0.5
        s.e_target.col(col) = labels;
      }
    }
  }
  return s;
}

struct FeatureScaler {
  Eigen::VectorXf min, range;
};

FeatureScaler FitScaler(const data::Dataset& ds, const std::vector<int>& annotations) {
  const int nf = core::ModelFeatureCount(ds.kind);
  FeatureScaler sc;
  sc.min = Eigen::VectorXf::Constant(nf, std::numeric_limits<float>::infinity());
  Eigen::VectorXf max = Eigen::VectorXf::Constant(nf, -std::numeric_limits<float>::infinity());
  for (int ai : annotations) {
    const auto f = core::ModelFeatures(ds.scenes[ds.annotations[ai].scene_index], ds.kind);
    for (int k = 0; k < nf; ++k) {
      sc.min(k) = std::min(sc.min(k), static_cast<float>(f[k]));
      max(k) = std::max(max(k), static_cast<float>(f[k]));
    }
  }
  sc.range = (max - sc.min).cwiseMax(1e-12f);
  return sc;
}

nn::MlpSamples BuildMlpSamples(const data::Dataset& ds, const std::vector<int>& annotations, const FeatureScaler& sc) {
  const int nf = core::ModelFeatureCount(ds.kind);
  nn::MlpSamples s;
  s.x.resize(nf, static_cast<Eigen::Index>(annotations.size()));
  s.y.resize(ds.slot_count(), static_cast<Eigen::Index>(annotations.size()));
  for (size_t i = 0; i < annotations.size(); ++i) {
    const auto& a = ds.annotations[annotations[i]];
    const auto f = core::ModelFeatures(ds.scenes[a.scene_index], ds.kind);
    for (int k = 0; k < nf; ++k) s.x(k, i) = (static_cast<float>(f[k]) - sc.min(k)) / sc.range(k);
    const auto y = ScaledScores(a.scores);
    for (int k = 0; k < ds.slot_count(); ++k) s.y(k, i) = y[k];
  }
  return s;
}

std::vector<int> Pick(const std::vector<int>& from, const std::vector<int>& positions) {
  std::vector<int> out;
  out.reserve(positions.size());
  for (int p : positions) out.push_back(from[p]);
  return out;
}

// A model trained on one inner split, with its validation loss.
struct Trained {
  double val_loss = 0;
  nn::TrainReport report;
  std::unique_ptr<nn::Autoencoder> ae;
  std::unique_ptr<nn::MlpRegressor> mlp;
  FeatureScaler scaler;
};

Trained TrainOne(const data::Dataset& ds, const LlmScores* llm, Approach approach, const GridPoint& point,
                 const std::vector<int>& train, const std::vector<int>& val, const EvalOptions& o, uint64_t seed) {
  Trained t;
  nn::TrainOptions to = o.train;
  to.adam.lr = point.lr;
  to.seed = seed;
  if (o.on_epoch) to.on_epoch = o.on_epoch;
  nn::Rng init(seed ^ 0x9E3779B97F4A7C15ull);
  if (approach == Approach::kMlp) {
    t.scaler = FitScaler(ds, train);
    const auto tr = BuildMlpSamples(ds, train, t.scaler), va = BuildMlpSamples(ds, val, t.scaler);
    t.mlp = std::make_unique<nn::MlpRegressor>(static_cast<int>(tr.x.rows()), ds.slot_count());
    t.mlp->InitTorchDefault(init);
    t.report = nn::Train(*t.mlp, tr, va, to);
  } else {
    const bool expl = NeedsExplanations(approach);
    const auto tr = BuildAeSamples(ds, *llm, train, expl, true), va = BuildAeSamples(ds, *llm, val, expl, true);
    t.ae = std::make_unique<nn::Autoencoder>(ConfigFor(approach, ds.slot_count(), point));
    t.ae->InitTorchDefault(init);
    t.report = nn::Train(*t.ae, tr, va, to);
  }
  t.val_loss = t.report.best_val;
  return t;
}

// Predictions (n x slots, 1..5 scale) for the test annotations.
std::vector<std::vector<double>> Predict(const data::Dataset& ds, const LlmScores* llm, Approach approach,
                                         const Trained* model, const std::vector<int>& train,
                                         const std::vector<int>& test) {
  const int slots = ds.slot_count();
  std::vector<std::vector<double>> out(test.size(), std::vector<double>(slots, 0.0));
  if (approach == Approach::kTrainMean) {
    std::vector<double> mean(slots, 0.0);
    for (int ai : train)
      for (int s = 0; s < slots; ++s) mean[s] += ds.annotations[ai].scores[s];
    for (double& m : mean) m /= std::max<size_t>(1, train.size());
    for (auto& row : out) row = mean;
    return out;
  }
  if (approach == Approach::kRawLlm) {
    for (size_t i = 0; i < test.size(); ++i) out[i] = llm->per_scene[ds.annotations[test[i]].scene_index];
    return out;
  }
  Matrix pred;
  if (approach == Approach::kMlp) {
    const auto s = BuildMlpSamples(ds, test, model->scaler);
    model->mlp->Predict(s.x, pred);
  } else {
    // Correction condition only: (c0, S_LLM, E_human).
    const auto s = BuildAeSamples(ds, *llm, test, NeedsExplanations(approach), false);
    model->ae->Infer(s.cond, s.s_in, s.e_in, &pred, nullptr);
  }
  for (size_t i = 0; i < test.size(); ++i)
    for (int s = 0; s < slots; ++s) out[i][s] = std::clamp(pred(s, i) * 4.0 + 1.0, 1.0, 5.0);
  return out;
}

std::vector<int> Participating(const data::Dataset& ds, const LlmScores* llm, Approach approach) {
  std::vector<int> out;
  for (size_t a = 0; a < ds.annotations.size(); ++a) {
    const auto& ann = ds.annotations[a];
    if (UsesLlm(approach) && (llm == nullptr || llm->per_scene[ann.scene_index].empty())) continue;
    if (NeedsExplanations(approach) && !ann.explanation) continue;
    out.push_back(static_cast<int>(a));
  }
  return out;
}

}  // namespace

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
  plan.groups = SceneIndicesOf(dataset, plan.annotations);
  plan.outer = data::GroupKFold(plan.groups, o.outer_folds, o.seed);
  if (plan.outer.empty()) return FailedPrecondition("fewer scenes than outer folds");
  return plan;
}

// What one outer fold contributes: its test annotations, their predictions
// and the fold's details. Folds are independent (own seeds), so they can run
// in any order or in parallel; Finish adds them in fold order.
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
    const auto inner = data::GroupKFold(SceneIndicesOf(dataset, train), o.inner_folds, o.seed + 1 + k);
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

ApproachResult Finish(const data::Dataset& dataset, const LlmScores* llm, Approach approach, const Plan& plan,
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
  for (auto& f : folds) {
    acc.BeginFold();
    std::vector<double> ft, fp;
    for (size_t i = 0; i < f.test.size(); ++i) {
      for (int s = 0; s < dataset.slot_count(); ++s) {
        acc.Add(dataset.annotations[f.test[i]].scores[s], f.pred[i][s]);
        ft.push_back(dataset.annotations[f.test[i]].scores[s]);
        fp.push_back(f.pred[i][s]);
      }
    }
    result.fold_rmse.push_back(Rmse(ft, fp));
    f.detail["rmse"] = result.fold_rmse.back();
    result.fold_details.push_back(std::move(f.detail));
  }
  result.scores = acc.Scores();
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
  auto plan = PlanApproach(dataset, llm, approach, o);
  if (!plan.ok()) return plan.status();
  std::vector<FoldOutcome> folds;
  for (size_t k = 0; k < plan->outer.size(); ++k) {
    auto f = RunFold(dataset, llm, approach, o, *plan, k);
    if (!f.ok()) return f.status();
    folds.push_back(std::move(*f));
  }
  return Finish(dataset, llm, approach, *plan, folds);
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
    results.push_back(Finish(dataset, jobs[j].llm, jobs[j].approach, **plans[j], folds));
  }
  return results;
}

std::string TrainingDataHash(const data::Dataset& ds, const LlmScores* llm, const std::vector<int>& annotations) {
  uint64_t h = 1469598103934665603ull;
  auto mix = [&](const void* p, size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) {
      h ^= b[i];
      h *= 1099511628211ull;
    }
  };
  for (int ai : annotations) {
    const auto& a = ds.annotations[ai];
    const auto& scene = ds.scenes[a.scene_index];
    mix(scene.id.data(), scene.id.size());
    mix(scene.features.data(), sizeof(double) * scene.features.size());
    const int robot = static_cast<int>(scene.robot);
    mix(&robot, sizeof robot);
    mix(a.scores.data(), sizeof(double) * a.scores.size());
    if (a.explanation) mix(a.explanation->data(), sizeof(double) * a.explanation->size());
    if (llm != nullptr && !llm->per_scene[a.scene_index].empty())
      mix(llm->per_scene[a.scene_index].data(), sizeof(double) * llm->per_scene[a.scene_index].size());
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

StatusOr<std::unique_ptr<GraceModel>> TrainCorrector(const data::Dataset& dataset, const LlmScores& llm,
                                                     const TrainAeOptions& options) {
  const Approach approach = options.approach;
  if (!UsesLlm(approach) || approach == Approach::kRawLlm)
    return InvalidArgument("--variant must be an autoencoder (grace, grace+n, ae, vae, dae)");
  const std::vector<int> annotations = Participating(dataset, &llm, approach);
  if (annotations.empty())
    return FailedPrecondition(NeedsExplanations(approach)
                                  ? "no annotation with explanations and LLM scores (GRACE needs explanation labels)"
                                  : "no annotation with LLM scores");
  const auto folds = data::GroupKFold(SceneIndicesOf(dataset, annotations), 5, options.seed);
  if (folds.empty()) return FailedPrecondition("fewer than 5 scenes with LLM scores");
  const std::vector<int> train = Pick(annotations, folds[0].train), val = Pick(annotations, folds[0].test);
  EvalOptions eo;
  eo.train = options.train;
  Trained t = TrainOne(dataset, &llm, approach, options.point, train, val, eo, options.seed);
  // Validation metrics of the kept epoch, correction condition.
  const auto pred = Predict(dataset, &llm, approach, &t, train, val);
  RegressionAccumulator acc;
  for (size_t i = 0; i < val.size(); ++i)
    for (int s = 0; s < dataset.slot_count(); ++s) acc.Add(dataset.annotations[val[i]].scores[s], pred[i][s]);
  const RegressionScores sc = acc.Scores();
  const std::string hash = TrainingDataHash(dataset, &llm, annotations);
  nlohmann::json meta;
  meta["model_id"] = std::string(ApproachName(approach)) + "-" + hash.substr(0, 8) + "-s" + std::to_string(options.seed);
  meta["variant"] = std::string(ApproachName(approach));
  meta["synthetic"] = dataset.synthetic || llm.synthetic;
  meta["architecture_notes"] = {
      {"branch_encoders", "phi_score and phi_expl: one dense layer each, width branch_width, ReLU (not in the paper)"},
      {"encoder", "phi_encod: [c; h_score; h_expl] -> 256 -> 64 -> latent, ReLU after each (latent included)"},
      {"decoder", "varphi_decod: [c; h_latent] -> 64 -> 256, ReLU (mirror of the encoder; not in the paper)"},
      {"score_head", "varphi_score: dense to slots, sigmoid (targets are (s-1)/4 in [0,1])"},
      {"explanation_head", "varphi_expl: dense to 7, sigmoid"},
      {"init", "torch.nn.Linear default: kaiming_uniform(a=sqrt(5)), U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for bias"},
      {"loss", "alpha*MSE(S) + (1-alpha)*BCE(E), both means over elements"},
      {"noise", "salt and pepper (p -> 0 or 1, equal odds) on the part the condition reconstructs (+N), on S (DAE)"},
      {"vae", "encoder's last layer gives (mu, logvar); loss MSE + kl_weight * KL per sample; decodes mu at inference"},
      {"conditions", "c0 correction (S_LLM, E_human), c1 explanation generation (S_human, E_noise = 0.5)"}};
  meta["training"] = {{"data", dataset.source},
                      {"data_hash", hash},
                      {"llm", llm.name},
                      {"annotations", annotations.size()},
                      {"train_annotations", train.size()},
                      {"validation_annotations", val.size()},
                      {"validation_split", "GroupKFold(5) fold 0 by scene"},
                      {"dense_kernels", std::string(nn::kernels::Active())},
                      {"options", [&] {
                         auto j = options.train.ToJson();
                         j["lr"] = options.point.lr;
                         j["seed"] = options.seed;
                         return j;
                       }()},
                      {"report", t.report.ToJson()}};
  meta["metrics"] = {{"validation", {{"rmse", sc.rmse}, {"pcc", sc.pcc}, {"ccc", sc.ccc}, {"pairs", sc.pairs}}}};
  return GraceModel::FromTrained(dataset.kind, std::move(*t.ae), std::move(meta));
}

Status ExportFolds(const data::Dataset& ds, const LlmScores& llm, const EvalOptions& o, const std::string& path) {
  const Approach approach = Approach::kGrace;
  const std::vector<int> annotations = Participating(ds, &llm, approach);
  if (annotations.empty()) return FailedPrecondition("no annotation with explanations and LLM scores to export");
  const auto outer = data::GroupKFold(SceneIndicesOf(ds, annotations), o.outer_folds, o.seed);
  std::vector<int> outer_of(annotations.size(), -1);
  std::vector<std::vector<int>> inner_of(outer.size(), std::vector<int>(annotations.size(), -1));
  for (size_t k = 0; k < outer.size(); ++k) {
    for (int p : outer[k].test) outer_of[p] = static_cast<int>(k);
    const std::vector<int> train = Pick(annotations, outer[k].train);
    const auto inner = data::GroupKFold(SceneIndicesOf(ds, train), o.inner_folds, o.seed + 1 + k);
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

}  // namespace grace::ml
