// An L2 cache record (common/llm/l2_cache.h: a Redis value or an export
// line) on any bytes. A record that parses is serialised and parsed again
// and must come back equal (the export/import promise).
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "common/llm/l2_cache.h"
#include "common/llm/prompt.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto record = grace::llm::ParseRecord(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz");
  if (!record.ok()) return 0;
  (void)grace::llm::ReadLetters(record->topk, grace::llm::kScoreLetters);
  auto again = grace::llm::ParseRecord(grace::llm::SerializeRecord(*record), "again");
  if (!again.ok() || again->topk != record->topk || again->prompt != record->prompt) std::abort();
  return 0;
}
