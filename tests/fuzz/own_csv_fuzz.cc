// The project's own CSV format (common/data/own_format.h, FORMAT.md section
// 2) on any bytes. A dataset that reads is written and read again: the
// format promises a lossless round trip, so a second read that fails is a
// defect too (abort = finding).
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "common/data/own_format.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto dataset = grace::data::DatasetFromOwnCsv(text, "fuzz.csv");
  if (!dataset.ok() || dataset->scenes.empty()) return 0;
  const std::string again = grace::data::DatasetToCsv(*dataset);
  if (!grace::data::DatasetFromOwnCsv(again, "again.csv").ok()) std::abort();
  return 0;
}
