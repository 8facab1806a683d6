// Where a persistent tier lives, as its flag gives it: "none",
// "sqlite:PATH" (an embedded file) or "redis://[[USER]:PASSWORD@]HOST:PORT[/DB]"
// (shared by several processes). Used by the LLM's L2 cache and the orchestrator's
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
  std::string password;  // redis, from the spec's user info; never in a message
};

// flag names the option in errors ("--cache-l2"); errors show the spec
// without its password.
StatusOr<StoreSpec> ParseStoreSpec(std::string_view spec, std::string_view flag);

// spec with a redis password replaced by "***".
std::string RedactStoreSpec(std::string_view spec);

// The first line of a password file, without trailing CR or spaces.
// FAILED_PRECONDITION naming the flag and path (not the content) when it
// cannot be read.
StatusOr<std::string> ReadPasswordFile(const std::string& path, std::string_view flag);

}  // namespace grace::store
