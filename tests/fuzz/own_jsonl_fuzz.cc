// The project's own JSONL format (common/data/own_format.h, FORMAT.md
// section 3) on any bytes, with the same round-trip check as own_csv.
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "common/data/own_format.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto dataset = grace::data::DatasetFromJsonl(text, "fuzz.jsonl");
  if (!dataset.ok() || dataset->scenes.empty()) return 0;
  const std::string again = grace::data::DatasetToJsonl(*dataset);
  if (!grace::data::DatasetFromJsonl(again, "again.jsonl").ok()) std::abort();
  return 0;
}
