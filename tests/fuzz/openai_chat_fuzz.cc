// An OpenAI-compatible chat completions answer (common/llm/openai_response.h)
// on any bytes, read as the backend reads it: JSON, top logprobs, letters.
#include <cstdint>
#include <string>
#include <string_view>

#include "common/llm/openai_response.h"
#include "common/llm/prompt.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string url = "http://fuzz/v1/chat/completions";
  auto answer = grace::llm::ParseOpenAiAnswer(
      "application/json", std::string_view(reinterpret_cast<const char*>(data), size), url);
  if (!answer.ok()) return 0;
  auto topk = grace::llm::ChatTopK(*answer, url);
  if (topk.ok()) (void)grace::llm::ReadLetters(*topk, grace::llm::kScoreLetters);
  return 0;
}
