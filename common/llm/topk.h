// A backend's top-k answer (tokens with log-probabilities, what the cache
// stores) and the letter distribution and expected score read from it.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/core/status.h"

namespace grace::llm {

struct TokenLogprob {
  std::string token;  // as the backend returned it: "A", " A", "A."
  double logprob = 0;  // natural log
  bool operator==(const TokenLogprob&) const = default;
};

// The cached value. `answer` is what the model actually said (kept for
// error messages; empty when the backend does not report it).
struct TopK {
  std::vector<TokenLogprob> tokens;
  std::string answer;
  bool operator==(const TopK&) const = default;
};

// The letter a token stands for: "A", " A", "A.", "A)", "\nA" -> 'A'. Only
// letters in [first, first + count) count; anything else is nullopt.
std::optional<char> TokenLetter(std::string_view token, int count);

// Most answer letters a question can have (scores use 5, labels 3).
inline constexpr int kMaxLetters = 8;

// Fixed arrays, not vectors: read once per action on every cached answer.
struct LetterDistribution {
  int count = 0;  // letters A.. asked for; entries from count on are unused
  // probability[j] of letter 'A' + j after renormalising the letters present
  // to sum 1; absent letters are 0.
  std::array<double, kMaxLetters> probability{};
  // Summed natural log-probability per letter as reported (-inf if absent).
  std::array<double, kMaxLetters> logprob{};
  int present = 0;  // letters the backend reported
  // sum_j (j + 1) * p_j: the expected score for the five score letters.
  double Expected() const;
};

// Reads `count` letters (A.. ) from the top-k tokens; tokens of one letter in
// several forms (" A" and "A") are summed. No letter at all is
// FAILED_PRECONDITION quoting the model's answer and tokens; count outside
// 1..kMaxLetters is INVALID_ARGUMENT.
StatusOr<LetterDistribution> ReadLetters(const TopK& topk, int count);

// From plain probabilities (replay files, sim): tokens "A".."E" with log(p).
TopK TopKFromProbabilities(const std::vector<double>& probabilities);

// OK when every logprob can be a probability's log: not NaN and not above
// kMaxLogprob (exp(710) overflows a double; a positive log-probability is
// more than certainty). Otherwise FAILED_PRECONDITION naming `where`, the
// token and the value: such an answer is refused, never cached.
inline constexpr double kMaxLogprob = 1e-3;  // rounding above 0 is tolerated
Status CheckProbabilities(const TopK& topk, std::string_view where);

// JSON forms for the L2 tiers and export: [["A",-0.1],[" B",-2.3]] plus the
// answer. Parsing errors are DATA_LOSS naming `where`.
std::string SerializeTopK(const TopK& topk);
StatusOr<TopK> ParseTopK(std::string_view json, std::string_view where);

}  // namespace grace::llm
