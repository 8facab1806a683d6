// LLM expected scores per scene and slot, the input of Table II and of the
// correctors of Table III: from the MANNERS-DB result files (real model
// outputs) or from a simulated-LLM preset (SYNTHETIC).
#pragma once

#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/data/dataset.h"
#include "common/data/llm_results/llm_results.h"

namespace grace::eval {

// LLM expected scores per scene and slot (empty vector: no output for the
// scene).
struct LlmScores {
  std::string name;       // "flan-t5-xxl (real)", "gpt-4o (simulated)"
  bool synthetic = false;
  std::vector<std::vector<double>> per_scene;
  int scenes_with_scores() const;
};

// From a MANNERS-DB result file: per row, the expected score with the
// probabilities renormalised (renormalize) or as stored. Rows whose scene is
// not in the dataset are NOT_FOUND; a scene must get all its slots.
StatusOr<LlmScores> LlmScoresFromResults(const data::Dataset& dataset, const std::vector<data::LlmResultRow>& rows,
                                         std::string name, bool renormalize = true);
// From a simulated-LLM preset, for every scene.
StatusOr<LlmScores> LlmScoresFromPreset(const data::Dataset& dataset, const std::string& preset);

// LLM outputs named on the command line: a result file (CSV path) or a
// simulated-LLM preset.
struct LlmSource {
  std::string results;
  std::string preset;
};
// The sources named ("all" among the presets = every preset). With none
// named and `defaults`: the real result files beside a real dataset file
// (in data_path's folder), or every preset for a synthetic dataset.
std::vector<LlmSource> ResolveLlmSources(const data::Dataset& dataset, const std::string& data_path,
                                         const std::vector<std::string>& results,
                                         const std::vector<std::string>& presets, bool defaults);
// One source's scores for the dataset. Result files are named for people:
// "flan-t5-xxl (real outputs)", "text-davinci-003 (real outputs)".
StatusOr<LlmScores> LoadLlmScores(const data::Dataset& dataset, const LlmSource& source, bool renormalize = true);

}  // namespace grace::eval
