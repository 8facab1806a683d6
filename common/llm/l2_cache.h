// L2 tiers of the top-k cache: a SQLite file (the embedded default, WAL) or
// Redis shared by all replicas (one key per entry, with a TTL, so Redis's
// LRU eviction drops entries rather than the whole cache). Both store the whole record (model,
// template, prompt, k, top-k), so the cache can be exported and imported.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "common/core/status.h"
#include "common/llm/cache_key.h"
#include "common/llm/topk.h"

namespace grace::llm {

struct CacheRecord {
  std::string model_id;
  std::string template_key;  // "zhang-davinci@1"
  int k = 5;
  std::string prompt;  // the full prompt (Prompt::CacheText)
  TopK topk;
  int64_t created_unix_ms = 0;

  CacheKey Key() const { return MakeCacheKey(model_id, template_key, prompt, k); }
};

// One JSON object per record (export files, Redis values).
std::string SerializeRecord(const CacheRecord& record);
StatusOr<CacheRecord> ParseRecord(std::string_view json, std::string_view where);

class L2Cache {
 public:
  virtual ~L2Cache() = default;
  // "sqlite" or "redis".
  virtual std::string_view kind() const = 0;
  // Where it lives, for logs and stats ("/var/cache/grace/llm.sqlite",
  // "redis://127.0.0.1:6379"). Never contains a password.
  virtual std::string location() const = 0;
  // nullopt on a miss; an error when the tier cannot be read.
  virtual StatusOr<std::optional<TopK>> Get(const CacheKey& key) = 0;
  virtual Status Put(const CacheKey& key, const CacheRecord& record) = 0;
  virtual StatusOr<int64_t> Count() = 0;
  // Calls fn for every record; stops at the first error fn returns.
  virtual Status ForEach(const std::function<Status(const CacheRecord&)>& fn) = 0;
};

// How an L2 tier is opened besides its spec.
struct L2Options {
  // Redis AUTH password; a password in the spec (redis://:PASSWORD@host)
  // wins. Never logged, never in location() or errors.
  std::string redis_password;
  // Lifetime of a Redis entry (EX); 0 = none.
  int64_t redis_ttl_seconds = 30 * 24 * 3600;
  std::string redis_key_prefix = "grace:llm:topk:";
};

// "none" / "" -> nullptr, "sqlite:PATH", "redis://[:PASSWORD@]HOST:PORT[/DB]".
// Opening checks the tier works: a file that is not a SQLite database or an
// unreachable Redis (or a wrong or missing password) is FAILED_PRECONDITION
// saying what to fix; messages show the spec without its password.
StatusOr<std::unique_ptr<L2Cache>> OpenL2Cache(std::string_view spec, const L2Options& options = {});
StatusOr<std::unique_ptr<L2Cache>> OpenSqliteCache(const std::string& path);
struct RedisTarget {
  std::string host;
  int port = 6379;
  int db = 0;
  std::string password;
};
StatusOr<std::unique_ptr<L2Cache>> OpenRedisCache(const RedisTarget& target, const L2Options& options = {});
// spec with a password replaced by "***".
std::string RedactL2Spec(std::string_view spec);

}  // namespace grace::llm
