// An OpenAI-compatible completions answer (common/llm/openai_response.h) on
// any bytes: the next-token form and the davinci echo form (the first two
// bytes choose the letter position in a 1,000-byte prompt).
#include <cstdint>
#include <string>
#include <string_view>

#include "common/llm/openai_response.h"
#include "common/llm/prompt.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 2) return 0;
  const size_t letter_pos = (data[0] | (data[1] << 8)) % 1000;
  const std::string url = "http://fuzz/v1/completions";
  auto answer = grace::llm::ParseOpenAiAnswer(
      "application/json", std::string_view(reinterpret_cast<const char*>(data + 2), size - 2), url);
  if (!answer.ok()) return 0;
  auto topk = grace::llm::NextTokenTopK(*answer, url);
  if (topk.ok()) (void)grace::llm::ReadLetters(*topk, grace::llm::kScoreLetters);
  (void)grace::llm::EchoLetterLogprob(*answer, letter_pos, 1000, url);
  return 0;
}
