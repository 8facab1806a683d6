// The replay backend's file readers (common/llm/replay_backend.cc: the
// project's JSONL and, through common/data/llm_results, the MANNERS-DB
// result CSV) on any bytes. The backend reads files by path, so the input
// goes to a file per process; the first byte picks the format (odd: JSONL).
// A backend that loads must answer a query for a scene it may not have.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

#include <spdlog/spdlog.h>

#include "common/core/schema.h"
#include "common/llm/backend.h"

namespace {

std::string InputPath(bool jsonl) {
  const auto dir = std::filesystem::temp_directory_path() / ("grace-fuzz-replay-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  return (dir / (jsonl ? "answers.jsonl" : "manners_db_t5_results.csv")).string();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool quiet = (spdlog::set_level(spdlog::level::off), true);  // one load log per input otherwise
  (void)quiet;
  if (size < 1) return 0;
  const bool jsonl = data[0] & 1;
  const std::string path = InputPath(jsonl);
  if (FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data + 1, 1, size - 1, f);
    std::fclose(f);
  } else {
    return 0;
  }
  grace::llm::BackendConfig config;
  config.kind = "replay";
  config.replay_files = {path};
  auto backend = grace::llm::MakeReplayBackend(config);
  std::filesystem::remove(path);
  if (!backend.ok()) return 0;
  grace::core::Scene scene;
  scene.id = "1";
  for (auto action : {grace::core::Action::kVacuumCleaning, grace::core::Action::kCleaning}) {
    grace::llm::BackendQuery q;
    q.scene = &scene;
    q.action = action;
    (void)(*backend)->Query(q);
  }
  return 0;
}
