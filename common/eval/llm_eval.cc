#include "common/eval/llm_eval.h"

#include <algorithm>

#include "common/data/splits.h"

namespace grace::eval {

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
  const std::vector<int> groups = data::SceneGroups(dataset, annotations);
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

}  // namespace grace::eval
