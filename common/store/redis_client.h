// A small pool of hiredis connections to one Redis server. hiredis
// contexts are not thread-safe, so each command takes an idle connection
// (or opens one), and a connection broken by an I/O error is dropped and
// reopened on the next call.
#pragma once

#include <hiredis/hiredis.h>

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace grace::store {

struct ReplyDeleter {
  void operator()(redisReply* r) const {
    if (r) freeReplyObject(r);
  }
};
using RedisReply = std::unique_ptr<redisReply, ReplyDeleter>;

struct RedisClientOptions {
  std::string password{};       // AUTH after connecting when set; never in a message
  std::string password_hint{};  // where the password comes from, for AUTH/NOAUTH errors
  int connect_timeout_ms = 2000;
  int io_timeout_ms = 2000;
};

class RedisClient {
 public:
  // what names the user in errors ("L2 cache", "preference memory").
  RedisClient(std::string host, int port, int db, std::string what, RedisClientOptions options = {});
  ~RedisClient();
  RedisClient(const RedisClient&) = delete;
  RedisClient& operator=(const RedisClient&) = delete;

  // redis://host:port[/db]
  std::string location() const;
  // UNAVAILABLE naming the location and command on a connection or server
  // error.
  StatusOr<RedisReply> Command(const std::vector<std::string>& args);

 private:
  struct ContextDeleter {
    void operator()(redisContext* c) const {
      if (c) redisFree(c);
    }
  };
  using Context = std::unique_ptr<redisContext, ContextDeleter>;
  StatusOr<Context> Connect();
  void Release(Context c);

  std::string host_;
  int port_;
  int db_;
  std::string what_;
  RedisClientOptions options_;
  std::mutex mu_;
  std::vector<Context> idle_;
};

}  // namespace grace::store
