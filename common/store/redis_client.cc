#include "common/store/redis_client.h"

namespace grace::store {

RedisClient::RedisClient(std::string host, int port, int db, std::string what)
    : host_(std::move(host)), port_(port), db_(db), what_(std::move(what)) {}

RedisClient::~RedisClient() = default;

std::string RedisClient::location() const {
  return "redis://" + host_ + ":" + std::to_string(port_) + (db_ ? "/" + std::to_string(db_) : "");
}

StatusOr<RedisClient::Context> RedisClient::Connect() {
  timeval connect_timeout{2, 0};
  Context c(redisConnectWithTimeout(host_.c_str(), port_, connect_timeout));
  if (!c || c->err) {
    return Unavailable(what_ + " " + location() + ": cannot connect: " + (c ? c->errstr : "out of memory"));
  }
  timeval io_timeout{2, 0};
  redisSetTimeout(c.get(), io_timeout);
  if (db_ != 0) {
    RedisReply r(static_cast<redisReply*>(redisCommand(c.get(), "SELECT %d", db_)));
    if (!r || r->type == REDIS_REPLY_ERROR) return Unavailable(what_ + " " + location() + ": SELECT failed");
  }
  return c;
}

StatusOr<RedisReply> RedisClient::Command(const std::vector<std::string>& args) {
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
  RedisReply reply(static_cast<redisReply*>(
      redisCommandArgv(c.get(), static_cast<int>(args.size()), argv.data(), lens.data())));
  if (!reply) {
    // The connection is unusable after an I/O error; drop it.
    return Unavailable(what_ + " " + location() + ": " + args[0] + ": " + c->errstr);
  }
  if (reply->type == REDIS_REPLY_ERROR) {
    std::string m(reply->str, reply->len);
    Release(std::move(c));
    return Unavailable(what_ + " " + location() + ": " + args[0] + ": " + m);
  }
  Release(std::move(c));
  return reply;
}

void RedisClient::Release(Context c) {
  std::lock_guard lock(mu_);
  if (idle_.size() < 16) idle_.push_back(std::move(c));
}

}  // namespace grace::store
