// The shared tier: one Redis hash per user (key prefix + user id), field =
// memory id, value = the record. The key expires TTL after the user's last
// new memory, so abandoned users vanish; older records inside a live key
// are dropped when listed.
#include <algorithm>

#include "common/memory/memory_store.h"
#include "common/store/redis_client.h"
#include "common/store/store_spec.h"

namespace grace::memory {
namespace {

class RedisMemory final : public MemoryStore {
 public:
  RedisMemory(const store::StoreSpec& spec, MemoryLimits limits, std::string prefix)
      : redis_(spec.host, spec.port, spec.db, "preference memory",
               {.password = spec.password,
                .password_hint = "redis://:PASSWORD@host:port in --memory, or --memory-password-file"}),
        limits_(limits),
        prefix_(std::move(prefix)) {}

  Status Ping() {
    auto reply = redis_.Command({"PING"});
    if (!reply.ok()) return FailedPrecondition(reply.status().message() + " (start Redis or change --memory)");
    return Status::Ok();
  }

  std::string_view kind() const override { return "redis"; }
  std::string location() const override { return redis_.location(); }

  Status Add(const MemoryRecord& r) override {
    const std::string key = prefix_ + r.user_id;
    GRACE_RETURN_IF_ERROR(redis_.Command({"HSET", key, r.id, SerializeMemory(r)}).status());
    if (limits_.ttl_ms > 0) {
      GRACE_RETURN_IF_ERROR(redis_.Command({"PEXPIRE", key, std::to_string(limits_.ttl_ms)}).status());
    }
    GRACE_ASSIGN_OR_RETURN(const store::RedisReply len, redis_.Command({"HLEN", key}));
    if (len->integer <= limits_.per_user_cap) return Status::Ok();
    GRACE_ASSIGN_OR_RETURN(std::vector<MemoryRecord> all, ReadAll(r.user_id));
    std::vector<std::string> del{"HDEL", key};
    for (size_t i = static_cast<size_t>(limits_.per_user_cap); i < all.size(); ++i) del.push_back(all[i].id);
    if (del.size() > 2) GRACE_RETURN_IF_ERROR(redis_.Command(del).status());
    return Status::Ok();
  }

  StatusOr<std::vector<MemoryRecord>> List(const std::string& user_id, int64_t now_ms) override {
    GRACE_ASSIGN_OR_RETURN(std::vector<MemoryRecord> all, ReadAll(user_id));
    if (limits_.ttl_ms <= 0) return all;
    std::vector<MemoryRecord> live;
    std::vector<std::string> del{"HDEL", prefix_ + user_id};
    for (auto& r : all) {
      if (r.created_unix_ms < now_ms - limits_.ttl_ms) {
        del.push_back(r.id);
      } else {
        live.push_back(std::move(r));
      }
    }
    if (del.size() > 2) GRACE_RETURN_IF_ERROR(redis_.Command(del).status());
    return live;
  }

  StatusOr<int64_t> Forget(const std::string& user_id) override {
    const std::string key = prefix_ + user_id;
    GRACE_ASSIGN_OR_RETURN(const store::RedisReply len, redis_.Command({"HLEN", key}));
    GRACE_RETURN_IF_ERROR(redis_.Command({"DEL", key}).status());
    return static_cast<int64_t>(len->integer);
  }

 private:
  // Newest first.
  StatusOr<std::vector<MemoryRecord>> ReadAll(const std::string& user_id) {
    GRACE_ASSIGN_OR_RETURN(const store::RedisReply reply, redis_.Command({"HGETALL", prefix_ + user_id}));
    if (reply->type != REDIS_REPLY_ARRAY) return Unavailable(location() + ": unexpected HGETALL reply");
    std::vector<MemoryRecord> out;
    for (size_t i = 0; i + 1 < reply->elements; i += 2) {
      const redisReply* v = reply->element[i + 1];
      GRACE_ASSIGN_OR_RETURN(MemoryRecord r, ParseMemory(std::string_view(v->str, v->len), location()));
      if (r.user_id != user_id) continue;  // never cross users
      out.push_back(std::move(r));
    }
    std::sort(out.begin(), out.end(), [](const MemoryRecord& a, const MemoryRecord& b) {
      if (a.created_unix_ms != b.created_unix_ms) return a.created_unix_ms > b.created_unix_ms;
      return a.id > b.id;
    });
    return out;
  }

  store::RedisClient redis_;
  MemoryLimits limits_;
  std::string prefix_;
};

}  // namespace

StatusOr<std::unique_ptr<MemoryStore>> OpenRedisMemory(const store::StoreSpec& spec, MemoryLimits limits,
                                                       std::string key_prefix) {
  auto m = std::make_unique<RedisMemory>(spec, limits, std::move(key_prefix));
  GRACE_RETURN_IF_ERROR(m->Ping());
  return std::unique_ptr<MemoryStore>(std::move(m));
}

}  // namespace grace::memory
