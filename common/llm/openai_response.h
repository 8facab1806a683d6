// Reading the answers of OpenAI-compatible servers (chat completions and
// completions with logprobs). Pure functions of the HTTP response, apart
// from the backend that sends the requests (openai_backend.cc), so tests
// and the fuzz targets (tests/fuzz) read any bytes a server may send.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "common/core/status.h"
#include "common/llm/topk.h"

namespace grace::llm {

// The answer as JSON with a non-empty `choices` array whose first entry is
// an object. Protocol violations (not JSON, wrong content type, no choices)
// are INTERNAL naming `url`: the server broke the API contract.
StatusOr<nlohmann::json> ParseOpenAiAnswer(std::string_view content_type, std::string_view body,
                                           const std::string& url);

// The first choice's top logprobs of a chat completion
// (choices[0].logprobs.content[0].top_logprobs). Missing logprobs are
// FAILED_PRECONDITION: the server or model must be configured to give them.
// `answer` must have passed ParseOpenAiAnswer.
StatusOr<TopK> ChatTopK(const nlohmann::json& answer, const std::string& url);

// The first choice's next-token logprobs of a completion
// (choices[0].logprobs.top_logprobs[0], token -> logprob), best first.
StatusOr<TopK> NextTokenTopK(const nlohmann::json& answer, const std::string& url);

// The davinci method's echoed prompt: the summed logprob of the tokens that
// cover byte `letter_pos` of the `prompt_size`-byte prompt (the last token
// when the server gives no text_offset). FAILED_PRECONDITION when no token
// covers it.
StatusOr<double> EchoLetterLogprob(const nlohmann::json& answer, size_t letter_pos, size_t prompt_size,
                                   const std::string& url);

}  // namespace grace::llm
