// L2 in Redis, shared by every replica: one hash (HGET/HSET/HLEN/HSCAN)
// holding the whole record per key, over store::RedisClient's pool.
#include <vector>

#include <spdlog/spdlog.h>

#include "common/llm/l2_cache.h"
#include "common/store/redis_client.h"

namespace grace::llm {
namespace {

using store::RedisReply;

class RedisCache final : public L2Cache {
 public:
  RedisCache(std::string host, int port, int db, std::string prefix)
      : redis_(std::move(host), port, db, "L2 cache"), hash_(std::move(prefix)) {}

  std::string_view kind() const override { return "redis"; }
  std::string location() const override { return redis_.location(); }

  Status Ping() {
    auto reply = Command({"PING"});
    if (!reply.ok()) return FailedPrecondition(reply.status().message() + " (start Redis or change --cache-l2)");
    return Status::Ok();
  }

  StatusOr<std::optional<TopK>> Get(const CacheKey& key) override {
    GRACE_ASSIGN_OR_RETURN(const RedisReply reply, Command({"HGET", hash_, key.Hex()}));
    if (reply->type == REDIS_REPLY_NIL) return std::optional<TopK>();
    if (reply->type != REDIS_REPLY_STRING) return Unavailable(location() + ": unexpected HGET reply");
    GRACE_ASSIGN_OR_RETURN(CacheRecord record,
                           ParseRecord(std::string_view(reply->str, reply->len), location() + " " + key.Hex()));
    return std::optional<TopK>(std::move(record.topk));
  }

  Status Put(const CacheKey& key, const CacheRecord& record) override {
    auto reply = Command({"HSET", hash_, key.Hex(), SerializeRecord(record)});
    return reply.ok() ? Status::Ok() : reply.status();
  }

  StatusOr<int64_t> Count() override {
    GRACE_ASSIGN_OR_RETURN(const RedisReply reply, Command({"HLEN", hash_}));
    return static_cast<int64_t>(reply->integer);
  }

  Status ForEach(const std::function<Status(const CacheRecord&)>& fn) override {
    std::string cursor = "0";
    do {
      GRACE_ASSIGN_OR_RETURN(const RedisReply reply, Command({"HSCAN", hash_, cursor, "COUNT", "500"}));
      const redisReply* r = reply.get();
      if (r->type != REDIS_REPLY_ARRAY || r->elements != 2) return Unavailable(location() + ": bad HSCAN reply");
      cursor.assign(r->element[0]->str, r->element[0]->len);
      const redisReply* items = r->element[1];
      for (size_t i = 0; i + 1 < items->elements; i += 2) {
        GRACE_ASSIGN_OR_RETURN(
            const CacheRecord record,
            ParseRecord(std::string_view(items->element[i + 1]->str, items->element[i + 1]->len),
                        location() + " " + std::string(items->element[i]->str, items->element[i]->len)));
        GRACE_RETURN_IF_ERROR(fn(record));
      }
    } while (cursor != "0");
    return Status::Ok();
  }

 private:
  StatusOr<RedisReply> Command(const std::vector<std::string>& args) { return redis_.Command(args); }

  store::RedisClient redis_;
  std::string hash_;
};

}  // namespace

StatusOr<std::unique_ptr<L2Cache>> OpenRedisCache(const std::string& host, int port, int db, std::string key_prefix) {
  auto cache = std::make_unique<RedisCache>(host, port, db, std::move(key_prefix));
  GRACE_RETURN_IF_ERROR(cache->Ping());
  return std::unique_ptr<L2Cache>(std::move(cache));
}

}  // namespace grace::llm
