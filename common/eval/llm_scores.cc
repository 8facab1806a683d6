#include "common/eval/llm_scores.h"

#include <filesystem>
#include <map>

#include "common/data/sim_llm/sim_llm.h"

namespace grace::eval {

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

namespace {

std::string ResultsName(const std::string& path) {
  const std::string f = std::filesystem::path(path).filename().string();
  if (f.find("t5") != std::string::npos) return "flan-t5-xxl (real outputs)";
  if (f.find("davinci") != std::string::npos) return "text-davinci-003 (real outputs)";
  return f;
}

}  // namespace

std::vector<LlmSource> ResolveLlmSources(const data::Dataset& dataset, const std::string& data_path,
                                         const std::vector<std::string>& results,
                                         const std::vector<std::string>& presets, bool defaults) {
  std::vector<LlmSource> out;
  for (const auto& r : results) out.push_back({r, ""});
  for (const auto& p : presets) {
    if (p == "all") {
      for (const auto& q : data::SimLlmPresets()) out.push_back({"", std::string(q.name)});
    } else {
      out.push_back({"", p});
    }
  }
  if (out.empty() && defaults) {
    if (dataset.synthetic) {
      for (const auto& q : data::SimLlmPresets()) out.push_back({"", std::string(q.name)});
    } else {
      const auto dir = std::filesystem::path(data_path).parent_path();
      for (const char* f : {"manners_db_t5_results.csv", "manners_db_davinci_results.csv"})
        if (std::filesystem::exists(dir / f)) out.push_back({(dir / f).string(), ""});
    }
  }
  return out;
}

StatusOr<LlmScores> LoadLlmScores(const data::Dataset& dataset, const LlmSource& source, bool renormalize) {
  if (!source.preset.empty()) return LlmScoresFromPreset(dataset, source.preset);
  GRACE_ASSIGN_OR_RETURN(const auto rows, data::ReadLlmResultsCsv(source.results));
  return LlmScoresFromResults(dataset, rows, ResultsName(source.results), renormalize);
}

}  // namespace grace::eval
