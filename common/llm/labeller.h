// Explanation labelling: free text -> the seven categories (docs/METHOD.md 1.6).
// With a language model: one two-shot query per category (one example of
// each pole), answers A = the +1 pole, B = the -1 pole, C = not mentioned.
// Offline (sim backend): a deterministic keyword labeller, SIMULATED.
#pragma once

#include <array>
#include <string>
#include <string_view>

#include "common/core/explanation.h"
#include "common/llm/prompt.h"

namespace grace::llm {

inline constexpr int kLabelLetters = 3;  // A (+1), B (-1), C (not mentioned)
// Template key of the label queries (part of their cache key).
inline constexpr std::string_view kLabelTemplateKey = "label-two-shot@1";

// The two-shot prompt for one category, completion form ending in "{}".
Prompt LabelPrompt(core::Category category, std::string_view explanation);

struct LabelResult {
  core::Labels labels{};  // encoded: 1 (+1 pole), 0 (-1 pole), 0.5 (not mentioned)
  std::array<double, core::kCategoryCount> probability{};  // of the chosen answer
  // Per category P(+1), P(-1), P(not mentioned).
  std::array<std::array<double, kLabelLetters>, core::kCategoryCount> answers{};
};

// Turns one category's letter distribution (A, B, C) into its label.
void SetLabel(LabelResult& result, core::Category category, const std::array<double, kLabelLetters>& abc);

// The keyword labeller: lower-cased phrase matching per sentence, negated
// phrases ("not facing", "not safe") checked before the plain ones. A match
// gives its pole with probability 0.95 (the paper's labeller agreed 95.28%
// with a person); no match gives "not mentioned" with 0.9. Written for the
// MANNERS-DB+ twin's templated explanations and plain English like them.
LabelResult KeywordLabels(std::string_view text);

}  // namespace grace::llm
