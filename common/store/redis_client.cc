#include "common/store/redis_client.h"

namespace grace::store {

namespace {
timeval Timeval(int ms) { return timeval{ms / 1000, (ms % 1000) * 1000}; }
}  // namespace

RedisClient::RedisClient(std::string host, int port, int db, std::string what, RedisClientOptions options)
    : host_(std::move(host)), port_(port), db_(db), what_(std::move(what)), options_(std::move(options)) {}

RedisClient::~RedisClient() = default;

std::string RedisClient::location() const {
  return "redis://" + host_ + ":" + std::to_string(port_) + (db_ ? "/" + std::to_string(db_) : "");
}

StatusOr<RedisClient::Context> RedisClient::Connect() {
  Context c(redisConnectWithTimeout(host_.c_str(), port_, Timeval(options_.connect_timeout_ms)));
  if (!c || c->err) {
    return Unavailable(what_ + " " + location() + ": cannot connect: " + (c ? c->errstr : "out of memory"));
  }
  redisSetTimeout(c.get(), Timeval(options_.io_timeout_ms));
  if (!options_.password.empty()) {
    const char* argv[] = {"AUTH", options_.password.c_str()};
    const size_t lens[] = {4, options_.password.size()};
    RedisReply r(static_cast<redisReply*>(redisCommandArgv(c.get(), 2, argv, lens)));
    // The reply text, never the password.
    if (!r) return Unavailable(what_ + " " + location() + ": AUTH: " + c->errstr);
    if (r->type == REDIS_REPLY_ERROR) {
      return Unavailable(what_ + " " + location() + ": AUTH refused: " + std::string(r->str, r->len) +
                         (options_.password_hint.empty() ? "" : " (check the password in " + options_.password_hint + ")"));
    }
  }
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
    if (m.rfind("NOAUTH", 0) == 0 && !options_.password_hint.empty()) {
      m += " (Redis wants a password: " + options_.password_hint + ")";
    }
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
