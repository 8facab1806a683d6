// MANNERS-DB CSV reader (common/data/mannersdb.h) on any bytes: the CSV
// parser, then the MANNERS-DB layout and scene validation.
#include <cstdint>
#include <string_view>

#include "common/data/csv/csv.h"
#include "common/data/mannersdb.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto table = grace::data::CsvTableFromText(text, "fuzz.csv");
  if (table.ok()) (void)grace::data::MannersDbFromTable(*table);
  return 0;
}
