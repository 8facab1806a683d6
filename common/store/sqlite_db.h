// One SQLite file opened the way every grace store uses it: parent folder
// created, WAL journal (readers do not block the writer), a busy timeout,
// and a grace_meta table whose schema_version must match the build's.
#pragma once

#include <sqlite3.h>

#include <mutex>
#include <string>

#include "common/core/status.h"

namespace grace::store {

class SqliteDb {
 public:
  // what names the user in errors ("L2 cache"), hint says what to do about a
  // bad file ("move it away or pick another --cache-l2").
  SqliteDb(std::string path, std::string what, std::string hint);
  ~SqliteDb();
  SqliteDb(const SqliteDb&) = delete;
  SqliteDb& operator=(const SqliteDb&) = delete;

  // Opens the file and runs schema_sql (CREATE TABLE IF NOT EXISTS ...);
  // FAILED_PRECONDITION naming the file when it is not a usable database or
  // has another schema version.
  Status Open(const std::string& schema_sql, int schema_version);
  Status Exec(const std::string& sql);
  // How long a statement waits for another connection's lock (Open waits up
  // to 5 s; a serving tier may want far less, so a locked file fails fast).
  void SetBusyTimeout(int ms) { sqlite3_busy_timeout(db_, ms); }
  // UNAVAILABLE "<what> <path>: <doing>: <sqlite message>".
  Status Error(std::string_view doing) const;

  sqlite3* db() const { return db_; }
  const std::string& path() const { return path_; }
  // Guards the connection's prepared statements; timed, so a caller can
  // give up instead of queueing behind a statement stuck on a lock.
  std::timed_mutex& mu() { return mu_; }

 private:
  Status Problem(std::string_view what) const;

  std::string path_, what_, hint_;
  sqlite3* db_ = nullptr;
  std::timed_mutex mu_;
};

}  // namespace grace::store
