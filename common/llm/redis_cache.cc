// L2 in Redis, shared by every replica: one string key per entry,
// PREFIX + the key's hex, holding the whole record, written with SET EX so
// entries expire and Redis's LRU eviction (maxmemory-policy allkeys-lru)
// drops single entries (one hash for everything was evicted all at once).
// Connections come from store::RedisClient's pool (shared with the
// preference memory).
#include <hiredis/hiredis.h>

#include <vector>

#include <spdlog/spdlog.h>

#include "common/llm/l2_cache.h"
#include "common/store/redis_client.h"

namespace grace::llm {
namespace {

class RedisCache final : public L2Cache {
 public:
  // Short timeouts: a dead Redis costs one probe now and then (the cache's
  // circuit breaker skips it in between), not seconds per lookup.
  RedisCache(RedisTarget target, L2Options options)
      : redis_(std::move(target.host), target.port, target.db, "L2 cache",
               {.password = std::move(target.password),
                .password_hint = "redis://:PASSWORD@host:port in --cache-l2, or --redis-password-file",
                .connect_timeout_ms = 250,
                .io_timeout_ms = 1000}),
        options_(std::move(options)) {}

  std::string_view kind() const override { return "redis"; }
  std::string location() const override { return redis_.location(); }

  Status Ping() {
    auto reply = Command({"PING"});
    if (!reply.ok()) return FailedPrecondition(reply.status().message() + " (start Redis or change --cache-l2)");
    return Status::Ok();
  }

  StatusOr<std::optional<TopK>> Get(const CacheKey& key) override {
    GRACE_ASSIGN_OR_RETURN(const store::RedisReply reply, Command({"GET", options_.redis_key_prefix + key.Hex()}));
    if (reply->type == REDIS_REPLY_NIL) return std::optional<TopK>();
    if (reply->type != REDIS_REPLY_STRING) return Unavailable(location() + ": unexpected GET reply");
    GRACE_ASSIGN_OR_RETURN(CacheRecord record,
                           ParseRecord(std::string_view(reply->str, reply->len), location() + " " + key.Hex()));
    return std::optional<TopK>(std::move(record.topk));
  }

  Status Put(const CacheKey& key, const CacheRecord& record) override {
    std::vector<std::string> args = {"SET", options_.redis_key_prefix + key.Hex(), SerializeRecord(record)};
    if (options_.redis_ttl_seconds > 0) {
      args.push_back("EX");
      args.push_back(std::to_string(options_.redis_ttl_seconds));
    }
    auto reply = Command(args);
    return reply.ok() ? Status::Ok() : reply.status();
  }

  StatusOr<int64_t> Count() override {
    int64_t n = 0;
    GRACE_RETURN_IF_ERROR(Scan([&](const redisReply&) {
      ++n;
      return Status::Ok();
    }, /*values=*/false));
    return n;
  }

  Status ForEach(const std::function<Status(const CacheRecord&)>& fn) override {
    return Scan([&](const redisReply& value) -> Status {
      if (value.type != REDIS_REPLY_STRING) return Status::Ok();  // expired between SCAN and MGET
      GRACE_ASSIGN_OR_RETURN(const CacheRecord record,
                             ParseRecord(std::string_view(value.str, value.len), location()));
      return fn(record);
    }, /*values=*/true);
  }

 private:
  // Every key under the prefix (SCAN MATCH), and with values its MGET reply.
  Status Scan(const std::function<Status(const redisReply&)>& fn, bool values) {
    std::string cursor = "0";
    do {
      GRACE_ASSIGN_OR_RETURN(const store::RedisReply reply,
                             Command({"SCAN", cursor, "MATCH", options_.redis_key_prefix + "*", "COUNT", "1000"}));
      const redisReply* r = reply.get();
      if (r->type != REDIS_REPLY_ARRAY || r->elements != 2) return Unavailable(location() + ": bad SCAN reply");
      cursor.assign(r->element[0]->str, r->element[0]->len);
      const redisReply* keys = r->element[1];
      if (keys->elements == 0) continue;
      if (!values) {
        for (size_t i = 0; i < keys->elements; ++i) GRACE_RETURN_IF_ERROR(fn(*keys->element[i]));
        continue;
      }
      std::vector<std::string> mget = {"MGET"};
      for (size_t i = 0; i < keys->elements; ++i) mget.emplace_back(keys->element[i]->str, keys->element[i]->len);
      GRACE_ASSIGN_OR_RETURN(const store::RedisReply got, Command(mget));
      if (got->type != REDIS_REPLY_ARRAY) return Unavailable(location() + ": bad MGET reply");
      for (size_t i = 0; i < got->elements; ++i) GRACE_RETURN_IF_ERROR(fn(*got->element[i]));
    } while (cursor != "0");
    return Status::Ok();
  }

  StatusOr<store::RedisReply> Command(const std::vector<std::string>& args) { return redis_.Command(args); }

  store::RedisClient redis_;
  L2Options options_;
};

}  // namespace

StatusOr<std::unique_ptr<L2Cache>> OpenRedisCache(const RedisTarget& target, const L2Options& options) {
  auto cache = std::make_unique<RedisCache>(target, options);
  GRACE_RETURN_IF_ERROR(cache->Ping());
  return std::unique_ptr<L2Cache>(std::move(cache));
}

}  // namespace grace::llm
