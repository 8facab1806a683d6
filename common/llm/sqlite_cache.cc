// L2 on a SQLite file in WAL mode: readers do not block the writer, and the
// file survives restarts. One connection guarded by a mutex; L2 is only
// consulted on L1 misses, so it is not the hot path. A file locked by
// another process must not stall every call: a statement waits at most
// kBusyMs for the lock and a call at most kLockWaitMs for the connection,
// then the lookup fails (the cache's circuit breaker then skips L2 for a
// while and the backend answers).
#include <sqlite3.h>

#include <chrono>
#include <filesystem>
#include <mutex>

#include <spdlog/spdlog.h>

#include "common/llm/l2_cache.h"

namespace grace::llm {
namespace {

constexpr int kSchemaVersion = 1;
constexpr int kBusyMs = 50;
constexpr auto kLockWait = std::chrono::milliseconds(100);

class SqliteCache final : public L2Cache {
 public:
  explicit SqliteCache(std::string path) : path_(std::move(path)) {}
  ~SqliteCache() override {
    sqlite3_finalize(get_);
    sqlite3_finalize(put_);
    if (db_) sqlite3_close_v2(db_);
  }

  Status Open() {
    std::error_code ec;
    const auto parent = std::filesystem::path(path_).parent_path();
    if (!parent.empty()) std::filesystem::create_directories(parent, ec);
    if (sqlite3_open_v2(path_.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                        nullptr) != SQLITE_OK) {
      return Problem("cannot open");
    }
    sqlite3_busy_timeout(db_, 5000);
    // The first statement that reads the file finds out whether it is a
    // database at all ("file is not a database").
    GRACE_RETURN_IF_ERROR(Exec("PRAGMA journal_mode=WAL"));
    GRACE_RETURN_IF_ERROR(Exec("PRAGMA synchronous=NORMAL"));
    GRACE_RETURN_IF_ERROR(Exec(
        "CREATE TABLE IF NOT EXISTS grace_meta(name TEXT PRIMARY KEY, value TEXT NOT NULL);"
        "CREATE TABLE IF NOT EXISTS topk(key TEXT PRIMARY KEY, model_id TEXT NOT NULL, template TEXT NOT NULL,"
        " k INTEGER NOT NULL, prompt TEXT NOT NULL, topk TEXT NOT NULL, created_unix_ms INTEGER NOT NULL);"
        "INSERT OR IGNORE INTO grace_meta VALUES('schema_version','" +
        std::to_string(kSchemaVersion) + "');"));
    sqlite3_stmt* v = nullptr;
    if (sqlite3_prepare_v2(db_, "SELECT value FROM grace_meta WHERE name='schema_version'", -1, &v, nullptr) !=
        SQLITE_OK) {
      return Problem("cannot read the schema version of");
    }
    std::string version;
    if (sqlite3_step(v) == SQLITE_ROW) version = reinterpret_cast<const char*>(sqlite3_column_text(v, 0));
    sqlite3_finalize(v);
    if (version != std::to_string(kSchemaVersion)) {
      return FailedPrecondition("L2 cache " + path_ + " has schema version '" + version + "', this build uses " +
                                std::to_string(kSchemaVersion) + "; export it with an older build or delete it");
    }
    if (sqlite3_prepare_v2(db_, "SELECT topk FROM topk WHERE key=?", -1, &get_, nullptr) != SQLITE_OK ||
        sqlite3_prepare_v2(db_,
                           "INSERT OR REPLACE INTO topk(key,model_id,template,k,prompt,topk,created_unix_ms)"
                           " VALUES(?,?,?,?,?,?,?)",
                           -1, &put_, nullptr) != SQLITE_OK) {
      return Problem("cannot prepare statements on");
    }
    // Opening may wait for a lock (5 s above); serving may not.
    sqlite3_busy_timeout(db_, kBusyMs);
    return Status::Ok();
  }

  std::string_view kind() const override { return "sqlite"; }
  std::string location() const override { return path_; }

  StatusOr<std::optional<TopK>> Get(const CacheKey& key) override {
    const std::string hex = key.Hex();
    std::unique_lock lock(mu_, kLockWait);
    if (!lock.owns_lock()) return Busy();
    sqlite3_reset(get_);
    sqlite3_bind_text(get_, 1, hex.data(), static_cast<int>(hex.size()), SQLITE_TRANSIENT);
    const int rc = sqlite3_step(get_);
    if (rc == SQLITE_DONE) return std::optional<TopK>();
    if (rc != SQLITE_ROW) return Unavailable("L2 cache " + path_ + ": " + sqlite3_errmsg(db_));
    std::string_view json(reinterpret_cast<const char*>(sqlite3_column_text(get_, 0)),
                          static_cast<size_t>(sqlite3_column_bytes(get_, 0)));
    auto topk = ParseTopK(json, path_ + " key " + hex);
    sqlite3_reset(get_);
    GRACE_ASSIGN_OR_RETURN(TopK parsed, std::move(topk));
    return std::optional<TopK>(std::move(parsed));
  }

  Status Put(const CacheKey& key, const CacheRecord& r) override {
    const std::string hex = key.Hex();
    const std::string topk = SerializeTopK(r.topk);
    std::unique_lock lock(mu_, kLockWait);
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
    if (rc != SQLITE_DONE) return Unavailable("L2 cache " + path_ + ": writing: " + sqlite3_errmsg(db_));
    return Status::Ok();
  }

  StatusOr<int64_t> Count() override {
    std::lock_guard lock(mu_);
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db_, "SELECT count(*) FROM topk", -1, &s, nullptr) != SQLITE_OK) {
      return Unavailable("L2 cache " + path_ + ": " + sqlite3_errmsg(db_));
    }
    int64_t n = 0;
    if (sqlite3_step(s) == SQLITE_ROW) n = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    return n;
  }

  Status ForEach(const std::function<Status(const CacheRecord&)>& fn) override {
    std::lock_guard lock(mu_);
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db_, "SELECT key,model_id,template,k,prompt,topk,created_unix_ms FROM topk ORDER BY key",
                           -1, &s, nullptr) != SQLITE_OK) {
      return Unavailable("L2 cache " + path_ + ": " + sqlite3_errmsg(db_));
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
      auto topk = ParseTopK(text(5), path_ + " key " + text(0));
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
    return Unavailable("L2 cache " + path_ + ": busy (another call has held it for " +
                       std::to_string(kLockWait.count()) + " ms; is the file locked by another process?)");
  }
  Status Problem(std::string_view what) {
    return FailedPrecondition("L2 cache: " + std::string(what) + " " + path_ + ": " +
                              (db_ ? sqlite3_errmsg(db_) : "out of memory") +
                              " (is it a grace SQLite cache file? move it away or pick another --cache-l2)");
  }
  Status Exec(const std::string& sql) {
    char* err = nullptr;
    if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
      std::string m = err ? err : sqlite3_errmsg(db_);
      sqlite3_free(err);
      return FailedPrecondition("L2 cache " + path_ + " is not usable: " + m +
                                " (is it a grace SQLite cache file? move it away or pick another --cache-l2)");
    }
    return Status::Ok();
  }

  std::string path_;
  sqlite3* db_ = nullptr;
  sqlite3_stmt* get_ = nullptr;
  sqlite3_stmt* put_ = nullptr;
  std::timed_mutex mu_;
};

}  // namespace

StatusOr<std::unique_ptr<L2Cache>> OpenSqliteCache(const std::string& path) {
  auto cache = std::make_unique<SqliteCache>(path);
  GRACE_RETURN_IF_ERROR(cache->Open());
  return std::unique_ptr<L2Cache>(std::move(cache));
}

}  // namespace grace::llm
