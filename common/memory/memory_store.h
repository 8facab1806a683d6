// Preference memory (beyond the paper): the explanations a person gave,
// remembered per user with the scene they explained, so a later similar
// scene of the same person can be corrected without asking again. Two
// tiers, as the LLM cache: a SQLite file (embedded default, survives
// restarts) and Redis (shared by several orchestrators). Every operation
// names one user; nothing ever reads across users.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "common/core/explanation.h"
#include "common/core/status.h"

namespace grace::memory {

struct MemoryRecord {
  std::string id;  // random, unique
  std::string user_id;
  std::string scene_id;
  std::vector<double> features;  // the gate's scaled features of the scene
  core::Labels labels{};         // the seven encoded labels used
  int64_t created_unix_ms = 0;
};

struct MemoryLimits {
  // Memories older than this are neither listed nor used (and are deleted
  // when seen). 0 = keep forever.
  int64_t ttl_ms = 365LL * 24 * 3600 * 1000;
  // A user's newest memories kept; older ones are deleted on Add.
  int per_user_cap = 500;
};

class MemoryStore {
 public:
  virtual ~MemoryStore() = default;
  virtual std::string_view kind() const = 0;  // "sqlite", "redis"
  virtual std::string location() const = 0;
  // Stores the record (created_unix_ms as given) and trims the user to the cap.
  virtual Status Add(const MemoryRecord& record) = 0;
  // The user's memories not older than the TTL at now_ms, newest first.
  virtual StatusOr<std::vector<MemoryRecord>> List(const std::string& user_id, int64_t now_ms) = 0;
  // Deletes every memory of the user; how many there were.
  virtual StatusOr<int64_t> Forget(const std::string& user_id) = 0;
};

// spec: none (null store) | sqlite:PATH | redis://[:PASSWORD@]HOST:PORT[/DB];
// flag names the option in errors. Redis keys are key_prefix + user id.
// redis_password (from a password file) is used when the spec has none;
// neither appears in a message or a location().
StatusOr<std::unique_ptr<MemoryStore>> OpenMemoryStore(std::string_view spec, MemoryLimits limits,
                                                       std::string_view flag = "--memory",
                                                       std::string key_prefix = "grace:memory:",
                                                       std::string redis_password = {});

// A new random record id (32 hex digits).
std::string NewMemoryId();

// One record as JSON text and back (the stores' value format).
std::string SerializeMemory(const MemoryRecord& record);
StatusOr<MemoryRecord> ParseMemory(std::string_view json, std::string_view where);

}  // namespace grace::memory
