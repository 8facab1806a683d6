// Reader for the MANNERS-DB LLM result files (manners_db_t5_results.csv,
// manners_db_davinci_results.csv): per test scene x action the prompt sent
// and the probabilities of the answer letters A..E (= scores 1..5).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "common/core/schema.h"
#include "common/core/status.h"

namespace grace::data {

struct LlmResultRow {
  std::string scene_id;  // stamp_id, equals Scene::id of not_normallized.csv
  core::Action action;   // resolved; never kUnspecified
  std::string prompt;    // exact text sent to the model (multi-line)
  std::array<double, 5> probs;  // A..E as stored (not renormalised)
  double sum_of_prob;           // the file's "sum of prob" column
  int line;                     // 1-based line where the row starts
};

// Columns by name: stamp_id, prompt, action, A, B, C, D, E, sum of prob.
// The action column holds the MANNERS-DB column name; for the shared 8th
// column ("Cleaning (Picking up stuff) / Starting conversation") the action
// is read from the prompt's question: "to clean (pick up stuff)" ->
// kCleaning (circle scenes), "to start conversation" -> kStartingConversation
// (arrow scenes). Probabilities must be finite and in [0, 1]; errors name
// file, line and column.
StatusOr<std::vector<LlmResultRow>> ReadLlmResultsCsv(const std::string& path);

// Expected score sum_j j * p_j with p normalised to sum 1 (docs/METHOD.md 1.3).
double ExpectedScore(const std::array<double, 5>& probs);

}  // namespace grace::data
