// Where a persistent tier lives, as its flag gives it: "none",
// "sqlite:PATH" (an embedded file) or "redis://HOST:PORT[/DB]" (shared by
// several processes). Used by the LLM's L2 cache and the orchestrator's
// preference memory, so both read the same spelling.
#pragma once

#include <string>
#include <string_view>

#include "common/core/status.h"

namespace grace::store {

struct StoreSpec {
  enum class Kind { kNone, kSqlite, kRedis };
  Kind kind = Kind::kNone;
  std::string path;  // sqlite
  std::string host;  // redis
  int port = 6379;
  int db = 0;
};

// flag names the option in errors ("--cache-l2").
StatusOr<StoreSpec> ParseStoreSpec(std::string_view spec, std::string_view flag);

}  // namespace grace::store
