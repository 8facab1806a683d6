// L2 on a SQLite file in WAL mode: readers do not block the writer, and the
// file survives restarts. One connection guarded by a mutex; L2 is only
// consulted on L1 misses, so it is not the hot path. A file locked by
// another process must not stall every call: a statement waits at most
// kBusyMs for the lock and a call at most kLockWaitMs for the connection,
// then the lookup fails (the cache's circuit breaker then skips L2 for a
// while and the backend answers).
#include <sqlite3.h>

#include <chrono>
#include <mutex>

#include "common/llm/l2_cache.h"
#include "common/store/sqlite_db.h"

namespace grace::llm {
namespace {

constexpr int kSchemaVersion = 1;
constexpr int kBusyMs = 50;
constexpr auto kLockWait = std::chrono::milliseconds(100);

class SqliteCache final : public L2Cache {
 public:
  explicit SqliteCache(std::string path)
      : db_(std::move(path), "L2 cache", "is it a grace SQLite cache file? move it away or pick another --cache-l2") {}
  ~SqliteCache() override {
    sqlite3_finalize(get_);
    sqlite3_finalize(put_);
  }

  Status Open() {
    GRACE_RETURN_IF_ERROR(db_.Open(
        "CREATE TABLE IF NOT EXISTS topk(key TEXT PRIMARY KEY, model_id TEXT NOT NULL, template TEXT NOT NULL,"
        " k INTEGER NOT NULL, prompt TEXT NOT NULL, topk TEXT NOT NULL, created_unix_ms INTEGER NOT NULL);",
        kSchemaVersion));
    if (sqlite3_prepare_v2(db_.db(), "SELECT topk FROM topk WHERE key=?", -1, &get_, nullptr) != SQLITE_OK ||
        sqlite3_prepare_v2(db_.db(),
                           "INSERT OR REPLACE INTO topk(key,model_id,template,k,prompt,topk,created_unix_ms)"
                           " VALUES(?,?,?,?,?,?,?)",
                           -1, &put_, nullptr) != SQLITE_OK) {
      return db_.Error("preparing statements");
    }
    // Opening may wait for a lock (5 s); serving may not.
    db_.SetBusyTimeout(kBusyMs);
    return Status::Ok();
  }

  std::string_view kind() const override { return "sqlite"; }
  std::string location() const override { return db_.path(); }

  StatusOr<std::optional<TopK>> Get(const CacheKey& key) override {
    const std::string hex = key.Hex();
    std::unique_lock lock(db_.mu(), kLockWait);
    if (!lock.owns_lock()) return Busy();
    sqlite3_reset(get_);
    sqlite3_bind_text(get_, 1, hex.data(), static_cast<int>(hex.size()), SQLITE_TRANSIENT);
    const int rc = sqlite3_step(get_);
    if (rc == SQLITE_DONE) return std::optional<TopK>();
    if (rc != SQLITE_ROW) return db_.Error("reading");
    std::string_view json(reinterpret_cast<const char*>(sqlite3_column_text(get_, 0)),
                          static_cast<size_t>(sqlite3_column_bytes(get_, 0)));
    auto topk = ParseTopK(json, db_.path() + " key " + hex);
    sqlite3_reset(get_);
    GRACE_ASSIGN_OR_RETURN(TopK parsed, std::move(topk));
    return std::optional<TopK>(std::move(parsed));
  }

  Status Put(const CacheKey& key, const CacheRecord& r) override {
    const std::string hex = key.Hex();
    const std::string topk = SerializeTopK(r.topk);
    std::unique_lock lock(db_.mu(), kLockWait);
    if (!lock.owns_lock()) return Busy();
    sqlite3_reset(put_);
    sqlite3_bind_text(put_, 1, hex.data(), static_cast<int>(hex.size()), SQLITE_TRANSIENT);
    sqlite3_bind_text(put_, 2, r.model_id.data(), static_cast<int>(r.model_id.size()), SQLITE_TRANSIENT);
    sqlite3_bind_text(put_, 3, r.template_key.data(), static_cast<int>(r.template_key.size()), SQLITE_TRANSIENT);
    sqlite3_bind_int(put_, 4, r.k);
    sqlite3_bind_text(put_, 5, r.prompt.data(), static_cast<int>(r.prompt.size()), SQLITE_TRANSIENT);
    sqlite3_bind_text(put_, 6, topk.data(), static_cast<int>(topk.size()), SQLITE_TRANSIENT);
    sqlite3_bind_int64(put_, 7, r.created_unix_ms);
    const int rc = sqlite3_step(put_);
    sqlite3_reset(put_);
    if (rc != SQLITE_DONE) return db_.Error("writing");
    return Status::Ok();
  }

  StatusOr<int64_t> Count() override {
    std::lock_guard lock(db_.mu());
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db_.db(), "SELECT count(*) FROM topk", -1, &s, nullptr) != SQLITE_OK) {
      return db_.Error("counting");
    }
    int64_t n = 0;
    if (sqlite3_step(s) == SQLITE_ROW) n = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    return n;
  }

  Status ForEach(const std::function<Status(const CacheRecord&)>& fn) override {
    std::lock_guard lock(db_.mu());
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db_.db(), "SELECT key,model_id,template,k,prompt,topk,created_unix_ms FROM topk ORDER BY key",
                           -1, &s, nullptr) != SQLITE_OK) {
      return db_.Error("listing");
    }
    Status status;
    while (status.ok() && sqlite3_step(s) == SQLITE_ROW) {
      auto text = [&](int c) {
        return std::string(reinterpret_cast<const char*>(sqlite3_column_text(s, c)),
                           static_cast<size_t>(sqlite3_column_bytes(s, c)));
      };
      CacheRecord r;
      r.model_id = text(1);
      r.template_key = text(2);
      r.k = sqlite3_column_int(s, 3);
      r.prompt = text(4);
      auto topk = ParseTopK(text(5), db_.path() + " key " + text(0));
      if (!topk.ok()) {
        status = topk.status();
        break;
      }
      r.topk = std::move(*topk);
      r.created_unix_ms = sqlite3_column_int64(s, 6);
      status = fn(r);
    }
    sqlite3_finalize(s);
    return status;
  }

 private:
  Status Busy() const {
    return Unavailable("L2 cache " + db_.path() + ": busy (another call has held it for " +
                       std::to_string(kLockWait.count()) + " ms; is the file locked by another process?)");
  }
  store::SqliteDb db_;
  sqlite3_stmt* get_ = nullptr;
  sqlite3_stmt* put_ = nullptr;
};

}  // namespace

StatusOr<std::unique_ptr<L2Cache>> OpenSqliteCache(const std::string& path) {
  auto cache = std::make_unique<SqliteCache>(path);
  GRACE_RETURN_IF_ERROR(cache->Open());
  return std::unique_ptr<L2Cache>(std::move(cache));
}

}  // namespace grace::llm
