#include "common/store/sqlite_db.h"

#include <filesystem>

namespace grace::store {

SqliteDb::SqliteDb(std::string path, std::string what, std::string hint)
    : path_(std::move(path)), what_(std::move(what)), hint_(std::move(hint)) {}

SqliteDb::~SqliteDb() {
  if (db_) sqlite3_close_v2(db_);
}

Status SqliteDb::Open(const std::string& schema_sql, int schema_version) {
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
  GRACE_RETURN_IF_ERROR(Exec("CREATE TABLE IF NOT EXISTS grace_meta(name TEXT PRIMARY KEY, value TEXT NOT NULL);" +
                             schema_sql + "INSERT OR IGNORE INTO grace_meta VALUES('schema_version','" +
                             std::to_string(schema_version) + "');"));
  sqlite3_stmt* v = nullptr;
  if (sqlite3_prepare_v2(db_, "SELECT value FROM grace_meta WHERE name='schema_version'", -1, &v, nullptr) !=
      SQLITE_OK) {
    return Problem("cannot read the schema version of");
  }
  std::string version;
  if (sqlite3_step(v) == SQLITE_ROW) version = reinterpret_cast<const char*>(sqlite3_column_text(v, 0));
  sqlite3_finalize(v);
  if (version != std::to_string(schema_version)) {
    return FailedPrecondition(what_ + " " + path_ + " has schema version '" + version + "', this build uses " +
                              std::to_string(schema_version) + "; export it with an older build or delete it");
  }
  return Status::Ok();
}

Status SqliteDb::Exec(const std::string& sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    std::string m = err ? err : sqlite3_errmsg(db_);
    sqlite3_free(err);
    return FailedPrecondition(what_ + " " + path_ + " is not usable: " + m + " (" + hint_ + ")");
  }
  return Status::Ok();
}

Status SqliteDb::Error(std::string_view doing) const {
  return Unavailable(what_ + " " + path_ + ": " + std::string(doing) + ": " + sqlite3_errmsg(db_));
}

Status SqliteDb::Problem(std::string_view what) const {
  return FailedPrecondition(what_ + ": " + std::string(what) + " " + path_ + ": " +
                            (db_ ? sqlite3_errmsg(db_) : "out of memory") + " (" + hint_ + ")");
}

}  // namespace grace::store
