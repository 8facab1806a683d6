// L2 in Redis, shared by every replica: one hash (HGET/HSET/HLEN/HSCAN)
// holding the whole record per key. hiredis contexts are not thread-safe,
// so connections come from a small pool; a broken one is dropped and
// reopened on the next call.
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
  RedisCache(std::string host, int port, int db, std::string prefix)
      : host_(std::move(host)), port_(port), db_(db), hash_(std::move(prefix)) {}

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
    GRACE_ASSIGN_OR_RETURN(const Reply reply, Command({"HGET", hash_, key.Hex()}));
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
    GRACE_ASSIGN_OR_RETURN(const Reply reply, Command({"HLEN", hash_}));
    return static_cast<int64_t>(reply->integer);
  }

  Status ForEach(const std::function<Status(const CacheRecord&)>& fn) override {
    std::string cursor = "0";
    do {
      GRACE_ASSIGN_OR_RETURN(const Reply reply, Command({"HSCAN", hash_, cursor, "COUNT", "500"}));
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
  StatusOr<Context> Connect() {
    timeval connect_timeout{2, 0};
    Context c(redisConnectWithTimeout(host_.c_str(), port_, connect_timeout));
    if (!c || c->err) {
      return Unavailable("L2 cache " + location() + ": cannot connect: " + (c ? c->errstr : "out of memory"));
    }
    timeval io_timeout{2, 0};
    redisSetTimeout(c.get(), io_timeout);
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
  std::string hash_;
  std::mutex mu_;
  std::vector<Context> idle_;
};

}  // namespace

StatusOr<std::unique_ptr<L2Cache>> OpenRedisCache(const std::string& host, int port, int db, std::string key_prefix) {
  auto cache = std::make_unique<RedisCache>(host, port, db, std::move(key_prefix));
  GRACE_RETURN_IF_ERROR(cache->Ping());
  return std::unique_ptr<L2Cache>(std::move(cache));
}

}  // namespace grace::llm
