// L2 in Redis, shared by every replica: one string key per entry,
// PREFIX + the key's hex, holding the whole record, written with SET EX so
// entries expire and Redis's LRU eviction (maxmemory-policy allkeys-lru)
// drops single entries (one hash for everything was evicted all at once).
// hiredis contexts are not thread-safe, so connections come from a small
// pool; a broken one is dropped and reopened on the next call. Timeouts are
// short: a dead Redis costs one probe now and then (the cache's circuit
// breaker skips it in between), not seconds per lookup.
#include <hiredis/hiredis.h>

#include <mutex>
#include <vector>

#include <spdlog/spdlog.h>

#include "common/llm/l2_cache.h"

namespace grace::llm {
namespace {

struct ReplyDeleter {
  void operator()(redisReply* r) const {
    if (r) freeReplyObject(r);
  }
};
using Reply = std::unique_ptr<redisReply, ReplyDeleter>;
struct ContextDeleter {
  void operator()(redisContext* c) const {
    if (c) redisFree(c);
  }
};
using Context = std::unique_ptr<redisContext, ContextDeleter>;

class RedisCache final : public L2Cache {
 public:
  RedisCache(RedisTarget target, L2Options options)
      : host_(std::move(target.host)), port_(target.port), db_(target.db), password_(std::move(target.password)),
        options_(std::move(options)) {}

  std::string_view kind() const override { return "redis"; }
  std::string location() const override {
    return "redis://" + host_ + ":" + std::to_string(port_) + (db_ ? "/" + std::to_string(db_) : "");
  }

  Status Ping() {
    auto reply = Command({"PING"});
    if (!reply.ok()) return FailedPrecondition(reply.status().message() + " (start Redis or change --cache-l2)");
    return Status::Ok();
  }

  StatusOr<std::optional<TopK>> Get(const CacheKey& key) override {
    GRACE_ASSIGN_OR_RETURN(const Reply reply, Command({"GET", options_.redis_key_prefix + key.Hex()}));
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
      GRACE_ASSIGN_OR_RETURN(const Reply reply,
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
      GRACE_ASSIGN_OR_RETURN(const Reply got, Command(mget));
      if (got->type != REDIS_REPLY_ARRAY) return Unavailable(location() + ": bad MGET reply");
      for (size_t i = 0; i < got->elements; ++i) GRACE_RETURN_IF_ERROR(fn(*got->element[i]));
    } while (cursor != "0");
    return Status::Ok();
  }

  StatusOr<Context> Connect() {
    timeval connect_timeout{0, 250 * 1000};
    Context c(redisConnectWithTimeout(host_.c_str(), port_, connect_timeout));
    if (!c || c->err) {
      return Unavailable("L2 cache " + location() + ": cannot connect: " + (c ? c->errstr : "out of memory"));
    }
    timeval io_timeout{1, 0};
    redisSetTimeout(c.get(), io_timeout);
    if (!password_.empty()) {
      const char* argv[] = {"AUTH", password_.c_str()};
      const size_t lens[] = {4, password_.size()};
      Reply r(static_cast<redisReply*>(redisCommandArgv(c.get(), 2, argv, lens)));
      // The reply text, never the password.
      if (!r) return Unavailable("L2 cache " + location() + ": AUTH: " + c->errstr);
      if (r->type == REDIS_REPLY_ERROR) {
        return Unavailable("L2 cache " + location() + ": AUTH refused: " + std::string(r->str, r->len) +
                           " (check the password in --cache-l2 or --redis-password-file)");
      }
    }
    if (db_ != 0) {
      Reply r(static_cast<redisReply*>(redisCommand(c.get(), "SELECT %d", db_)));
      if (!r || r->type == REDIS_REPLY_ERROR) return Unavailable("L2 cache " + location() + ": SELECT failed");
    }
    return c;
  }

  StatusOr<Reply> Command(const std::vector<std::string>& args) {
    Context c;
    {
      std::lock_guard lock(mu_);
      if (!idle_.empty()) {
        c = std::move(idle_.back());
        idle_.pop_back();
      }
    }
    if (!c) {
      GRACE_ASSIGN_OR_RETURN(c, Connect());
    }
    std::vector<const char*> argv;
    std::vector<size_t> lens;
    for (const auto& a : args) {
      argv.push_back(a.data());
      lens.push_back(a.size());
    }
    Reply reply(static_cast<redisReply*>(
        redisCommandArgv(c.get(), static_cast<int>(args.size()), argv.data(), lens.data())));
    if (!reply) {
      // The connection is unusable after an I/O error; drop it.
      return Unavailable("L2 cache " + location() + ": " + args[0] + ": " + c->errstr);
    }
    if (reply->type == REDIS_REPLY_ERROR) {
      std::string m(reply->str, reply->len);
      Release(std::move(c));
      if (m.rfind("NOAUTH", 0) == 0) m += " (Redis wants a password: redis://:PASSWORD@host:port or --redis-password-file)";
      return Unavailable("L2 cache " + location() + ": " + args[0] + ": " + m);
    }
    Release(std::move(c));
    return reply;
  }

  void Release(Context c) {
    std::lock_guard lock(mu_);
    if (idle_.size() < 16) idle_.push_back(std::move(c));
  }

  std::string host_;
  int port_;
  int db_;
  std::string password_;
  L2Options options_;
  std::mutex mu_;
  std::vector<Context> idle_;
};

}  // namespace

StatusOr<std::unique_ptr<L2Cache>> OpenRedisCache(const RedisTarget& target, const L2Options& options) {
  auto cache = std::make_unique<RedisCache>(target, options);
  GRACE_RETURN_IF_ERROR(cache->Ping());
  return std::unique_ptr<L2Cache>(std::move(cache));
}

}  // namespace grace::llm
