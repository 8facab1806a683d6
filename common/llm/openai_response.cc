#include "common/llm/openai_response.h"

#include "common/llm/http_client.h"

#include <algorithm>

namespace grace::llm {
namespace {

using nlohmann::json;

// The member `key` of an object, or null when absent (never operator[] on a
// const json: that is undefined for a missing key).
const json* Member(const json& j, const char* key) {
  if (!j.is_object()) return nullptr;
  auto it = j.find(key);
  return it == j.end() ? nullptr : &*it;
}

std::string AnswerText(const json& choice) {
  if (const json* m = Member(choice, "message")) {
    if (const json* c = Member(*m, "content"); c && c->is_string()) return c->get<std::string>();
  }
  if (const json* t = Member(choice, "text"); t && t->is_string()) return t->get<std::string>();
  return "";
}

Status NoLogprobs(const std::string& url, const std::string& answer) {
  return FailedPrecondition("backend " + url + " answered '" + answer +
                            "' without logprobs; the server and model must support logprobs/top_logprobs");
}

const json& FirstChoice(const json& answer) { return answer.at("choices").at(0); }

void SortBestFirst(TopK* t) {
  std::stable_sort(t->tokens.begin(), t->tokens.end(),
                   [](const auto& a, const auto& b) { return a.logprob > b.logprob; });
}

}  // namespace

StatusOr<json> ParseOpenAiAnswer(std::string_view content_type, std::string_view body, const std::string& url) {
  if (content_type.find("json") == std::string_view::npos) {
    return Internal("backend " + url + " answered content type '" + std::string(content_type) +
                    "', expected application/json (is --base-url an OpenAI-compatible API?)");
  }
  json j = json::parse(body, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    LogBodyExcerpt(url, "malformed JSON", body);
    return Internal("backend " + url + " answered malformed JSON (its start is in grace-llm's log)");
  }
  const json* choices = Member(j, "choices");
  if (!choices || !choices->is_array() || choices->empty() || !(*choices)[0].is_object()) {
    LogBodyExcerpt(url, "JSON without choices", body);
    return Internal("backend " + url + " answered without choices (its start is in grace-llm's log)");
  }
  return j;
}

StatusOr<TopK> ChatTopK(const json& answer, const std::string& url) {
  const json& choice = FirstChoice(answer);
  TopK t;
  t.answer = AnswerText(choice);
  const json* top = nullptr;
  if (const json* lp = Member(choice, "logprobs")) {
    if (const json* content = Member(*lp, "content"); content && content->is_array() && !content->empty()) {
      top = Member((*content)[0], "top_logprobs");
    }
  }
  if (!top || !top->is_array()) return NoLogprobs(url, t.answer);
  for (const auto& e : *top) {
    const json* token = Member(e, "token");
    const json* logprob = Member(e, "logprob");
    if (token && token->is_string() && logprob && logprob->is_number()) {
      t.tokens.push_back({token->get<std::string>(), logprob->get<double>()});
    }
  }
  if (t.tokens.empty()) return NoLogprobs(url, t.answer);
  return t;
}

StatusOr<TopK> NextTokenTopK(const json& answer, const std::string& url) {
  const json& choice = FirstChoice(answer);
  TopK t;
  t.answer = AnswerText(choice);
  const json* top = nullptr;
  if (const json* lp = Member(choice, "logprobs")) top = Member(*lp, "top_logprobs");
  if (!top || !top->is_array() || top->empty() || !(*top)[0].is_object()) return NoLogprobs(url, t.answer);
  for (const auto& [token, lp] : (*top)[0].items()) {
    if (lp.is_number()) t.tokens.push_back({token, lp.get<double>()});
  }
  SortBestFirst(&t);
  return t;
}

StatusOr<double> EchoLetterLogprob(const json& answer, size_t letter_pos, size_t prompt_size, const std::string& url) {
  const json& choice = FirstChoice(answer);
  const json* logprobs = Member(choice, "logprobs");
  const json* lps = logprobs ? Member(*logprobs, "token_logprobs") : nullptr;
  if (!lps || !lps->is_array() || lps->empty()) return NoLogprobs(url, AnswerText(choice));
  const json* offsets = Member(*logprobs, "text_offset");
  if (offsets && !offsets->is_array()) offsets = nullptr;
  const json* tokens = Member(*logprobs, "tokens");
  if (tokens && !tokens->is_array()) tokens = nullptr;
  double sum = 0;
  bool any = false;
  for (size_t i = 0; i < lps->size(); ++i) {
    bool covers;
    // An offset is a byte position: only a non-negative integer counts (a
    // negative or fractional one would not convert to size_t).
    if (offsets && i < offsets->size() && (*offsets)[i].is_number_unsigned()) {
      const size_t off = (*offsets)[i].get<size_t>();
      size_t len = 1;
      if (tokens && i < tokens->size() && (*tokens)[i].is_string()) len = (*tokens)[i].get_ref<const std::string&>().size();
      covers = off < prompt_size && off + len > letter_pos;
    } else {
      covers = i + 1 == lps->size();  // without offsets: the last token
    }
    if (covers && (*lps)[i].is_number()) {
      sum += (*lps)[i].get<double>();
      any = true;
    }
  }
  if (!any) return NoLogprobs(url, AnswerText(choice));
  return sum;
}

}  // namespace grace::llm
