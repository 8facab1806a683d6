#include "common/llm/topk.h"

#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

namespace grace::llm {

std::optional<char> TokenLetter(std::string_view token, int count) {
  size_t b = 0, e = token.size();
  auto space = [](char c) { return c == ' ' || c == '\n' || c == '\t' || c == '\r'; };
  while (b < e && space(token[b])) ++b;
  while (e > b && space(token[e - 1])) --e;
  // SentencePiece marks a leading space with U+2581 ("▁A").
  if (e - b >= 3 && token.substr(b, 3) == "\xE2\x96\x81") b += 3;
  if (e > b + 1 && (token[e - 1] == '.' || token[e - 1] == ')' || token[e - 1] == ':' || token[e - 1] == ',')) --e;
  if (e != b + 1) return std::nullopt;
  const char c = token[b];
  if (c < 'A' || c >= 'A' + count) return std::nullopt;
  return c;
}

double LetterDistribution::Expected() const {
  double s = 0;
  for (int j = 0; j < count; ++j) s += static_cast<double>(j + 1) * probability[j];
  return s;
}

StatusOr<LetterDistribution> ReadLetters(const TopK& topk, int count) {
  if (count < 1 || count > kMaxLetters) {
    return InvalidArgument("answer letters: " + std::to_string(count) + " asked for, 1.." +
                           std::to_string(kMaxLetters) + " supported");
  }
  LetterDistribution d;
  d.count = count;
  d.logprob.fill(-std::numeric_limits<double>::infinity());
  std::array<double, kMaxLetters> mass{};
  for (const auto& t : topk.tokens) {
    auto letter = TokenLetter(t.token, count);
    if (!letter || !std::isfinite(t.logprob)) continue;
    mass[*letter - 'A'] += std::exp(t.logprob);
  }
  double total = 0;
  for (int j = 0; j < count; ++j) {
    if (mass[j] > 0) {
      ++d.present;
      d.logprob[j] = std::log(mass[j]);
      total += mass[j];
    }
  }
  if (d.present == 0 || !(total > 0)) {
    std::string tokens;
    for (const auto& t : topk.tokens) tokens += (tokens.empty() ? "'" : ", '") + t.token + "'";
    return FailedPrecondition("the model's answer has none of the letters A.." + std::string(1, 'A' + count - 1) +
                              ": answered '" + topk.answer + "', top tokens [" + tokens + "]");
  }
  for (int j = 0; j < count; ++j) d.probability[j] = mass[j] / total;
  return d;
}

TopK TopKFromProbabilities(const std::vector<double>& probabilities) {
  TopK t;
  for (size_t j = 0; j < probabilities.size(); ++j) {
    const double p = probabilities[j];
    t.tokens.push_back({std::string(1, static_cast<char>('A' + j)),
                        p > 0 ? std::log(p) : -std::numeric_limits<double>::infinity()});
  }
  return t;
}

Status CheckProbabilities(const TopK& topk, std::string_view where) {
  for (const auto& t : topk.tokens) {
    if (std::isnan(t.logprob) || t.logprob > kMaxLogprob) {
      return FailedPrecondition(std::string(where) + ": token '" + t.token + "' has logprob " +
                                std::to_string(t.logprob) + ", which is not the log of a probability");
    }
  }
  return Status::Ok();
}

std::string SerializeTopK(const TopK& topk) {
  nlohmann::json tokens = nlohmann::json::array();
  for (const auto& t : topk.tokens) {
    // JSON has no -inf; an absent letter is simply left out.
    if (std::isfinite(t.logprob)) tokens.push_back({t.token, t.logprob});
  }
  nlohmann::json j{{"top", tokens}};
  if (!topk.answer.empty()) j["answer"] = topk.answer;
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

StatusOr<TopK> ParseTopK(std::string_view json, std::string_view where) {
  nlohmann::json j = nlohmann::json::parse(json, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("top") || !j["top"].is_array()) {
    return DataLoss(std::string(where) + ": not a cached top-k entry");
  }
  TopK t;
  for (const auto& e : j["top"]) {
    if (!e.is_array() || e.size() != 2 || !e[0].is_string() || !e[1].is_number()) {
      return DataLoss(std::string(where) + ": malformed token entry " + e.dump());
    }
    t.tokens.push_back({e[0].get<std::string>(), e[1].get<double>()});
  }
  if (j.contains("answer") && j["answer"].is_string()) t.answer = j["answer"].get<std::string>();
  if (Status s = CheckProbabilities(t, where); !s.ok()) return DataLoss(s.message());
  return t;
}

}  // namespace grace::llm
