// The embedded tier: one SQLite file (WAL), one row per memory, indexed by
// user and time. Memory is consulted once per uncertain scene with a user
// id, so one connection under a mutex is enough.
#include <sqlite3.h>

#include "common/memory/memory_store.h"
#include "common/store/sqlite_db.h"

namespace grace::memory {
namespace {

constexpr int kSchemaVersion = 1;

class Statement {
 public:
  Statement(sqlite3* db, const char* sql) { ok_ = sqlite3_prepare_v2(db, sql, -1, &s_, nullptr) == SQLITE_OK; }
  ~Statement() { sqlite3_finalize(s_); }
  bool ok() const { return ok_; }
  sqlite3_stmt* get() { return s_; }
  void Text(int i, const std::string& v) { sqlite3_bind_text(s_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT); }
  void Int(int i, int64_t v) { sqlite3_bind_int64(s_, i, v); }

 private:
  sqlite3_stmt* s_ = nullptr;
  bool ok_ = false;
};

class SqliteMemory final : public MemoryStore {
 public:
  SqliteMemory(std::string path, MemoryLimits limits)
      : db_(std::move(path), "preference memory",
            "is it a grace memory file? move it away or pick another --memory"),
        limits_(limits) {}

  Status Open() {
    return db_.Open(
        "CREATE TABLE IF NOT EXISTS memory(id TEXT PRIMARY KEY, user_id TEXT NOT NULL,"
        " created_unix_ms INTEGER NOT NULL, record TEXT NOT NULL);"
        "CREATE INDEX IF NOT EXISTS memory_by_user ON memory(user_id, created_unix_ms);",
        kSchemaVersion);
  }

  std::string_view kind() const override { return "sqlite"; }
  std::string location() const override { return db_.path(); }

  Status Add(const MemoryRecord& r) override {
    std::lock_guard lock(db_.mu());
    {
      Statement put(db_.db(), "INSERT OR REPLACE INTO memory(id,user_id,created_unix_ms,record) VALUES(?,?,?,?)");
      if (!put.ok()) return db_.Error("preparing");
      put.Text(1, r.id);
      put.Text(2, r.user_id);
      put.Int(3, r.created_unix_ms);
      put.Text(4, SerializeMemory(r));
      if (sqlite3_step(put.get()) != SQLITE_DONE) return db_.Error("writing");
    }
    Statement trim(db_.db(),
                   "DELETE FROM memory WHERE user_id=?1 AND id NOT IN (SELECT id FROM memory WHERE user_id=?1"
                   " ORDER BY created_unix_ms DESC, id DESC LIMIT ?2)");
    if (!trim.ok()) return db_.Error("preparing");
    trim.Text(1, r.user_id);
    trim.Int(2, limits_.per_user_cap);
    if (sqlite3_step(trim.get()) != SQLITE_DONE) return db_.Error("trimming to the per-user cap");
    return Status::Ok();
  }

  StatusOr<std::vector<MemoryRecord>> List(const std::string& user_id, int64_t now_ms) override {
    std::lock_guard lock(db_.mu());
    if (limits_.ttl_ms > 0) {
      Statement expire(db_.db(), "DELETE FROM memory WHERE user_id=? AND created_unix_ms<?");
      if (!expire.ok()) return db_.Error("preparing");
      expire.Text(1, user_id);
      expire.Int(2, now_ms - limits_.ttl_ms);
      if (sqlite3_step(expire.get()) != SQLITE_DONE) return db_.Error("expiring");
    }
    Statement list(db_.db(), "SELECT record FROM memory WHERE user_id=? ORDER BY created_unix_ms DESC, id DESC");
    if (!list.ok()) return db_.Error("preparing");
    list.Text(1, user_id);
    std::vector<MemoryRecord> out;
    int rc;
    while ((rc = sqlite3_step(list.get())) == SQLITE_ROW) {
      std::string_view json(reinterpret_cast<const char*>(sqlite3_column_text(list.get(), 0)),
                            static_cast<size_t>(sqlite3_column_bytes(list.get(), 0)));
      GRACE_ASSIGN_OR_RETURN(MemoryRecord r, ParseMemory(json, db_.path()));
      if (r.user_id != user_id) continue;  // never cross users, even on a corrupt row
      out.push_back(std::move(r));
    }
    if (rc != SQLITE_DONE) return db_.Error("reading");
    return out;
  }

  StatusOr<int64_t> Forget(const std::string& user_id) override {
    std::lock_guard lock(db_.mu());
    Statement del(db_.db(), "DELETE FROM memory WHERE user_id=?");
    if (!del.ok()) return db_.Error("preparing");
    del.Text(1, user_id);
    if (sqlite3_step(del.get()) != SQLITE_DONE) return db_.Error("deleting");
    return static_cast<int64_t>(sqlite3_changes(db_.db()));
  }

 private:
  store::SqliteDb db_;
  MemoryLimits limits_;
};

}  // namespace

StatusOr<std::unique_ptr<MemoryStore>> OpenSqliteMemory(const std::string& path, MemoryLimits limits) {
  auto m = std::make_unique<SqliteMemory>(path, limits);
  GRACE_RETURN_IF_ERROR(m->Open());
  return std::unique_ptr<MemoryStore>(std::move(m));
}

}  // namespace grace::memory
