#include "rosbag2_sqlite.h"

#include <sqlite3.h>

#include <filesystem>
#include <fstream>

#include "fusemap/core/error.h"

namespace fusemap::rosbag2_detail {
namespace {

// Every sqlite3 database starts with these 16 bytes.
constexpr char kSqliteMagic[] = "SQLite format 3";

bool HasSqliteMagic(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char head[sizeof kSqliteMagic] = {};
  in.read(head, sizeof head);
  return in.gcount() == static_cast<std::streamsize>(sizeof head) &&
         std::char_traits<char>::compare(head, kSqliteMagic, sizeof head) == 0;
}

}  // namespace

SqliteDb::SqliteDb(std::string path) : path_(std::move(path)) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path_, ec)) {
    throw InputError(path_, 0, "no such bag file (metadata.yaml lists it)");
  }
  // sqlite opens any file lazily and only fails at the first query; the header says at once.
  if (!HasSqliteMagic(path_)) {
    throw InputError(path_, 0,
                     "not an sqlite3 database (a ROS 2 bag's .db3 files start with "
                     "\"SQLite format 3\")");
  }
  const int rc = sqlite3_open_v2(path_.c_str(), &db_, SQLITE_OPEN_READONLY, nullptr);
  if (rc != SQLITE_OK) {
    const std::string why = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close(db_);
    db_ = nullptr;
    throw InputError(path_, 0, "cannot open the sqlite3 database: " + why);
  }
}

SqliteDb::~SqliteDb() { sqlite3_close(db_); }

void SqliteDb::Fail(const std::string& what) const {
  throw InputError(path_, 0, what + ": " + sqlite3_errmsg(db_));
}

SqliteStatement::SqliteStatement(const SqliteDb& db, const std::string& sql, std::string what)
    : db_(db), what_(std::move(what)) {
  if (sqlite3_prepare_v2(db_.handle(), sql.c_str(), -1, &stmt_, nullptr) != SQLITE_OK) {
    sqlite3_finalize(stmt_);
    stmt_ = nullptr;
    db_.Fail(what_);
  }
}

SqliteStatement::~SqliteStatement() { sqlite3_finalize(stmt_); }

void SqliteStatement::BindInt64(int index, int64_t value) {
  if (sqlite3_bind_int64(stmt_, index, value) != SQLITE_OK) db_.Fail(what_);
}

bool SqliteStatement::Step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  db_.Fail(what_);
}

int64_t SqliteStatement::Int64(int column) const { return sqlite3_column_int64(stmt_, column); }

std::string SqliteStatement::Text(int column) const {
  const unsigned char* p = sqlite3_column_text(stmt_, column);
  const int n = sqlite3_column_bytes(stmt_, column);
  return p ? std::string(reinterpret_cast<const char*>(p), static_cast<size_t>(n)) : std::string();
}

const uint8_t* SqliteStatement::Blob(int column, size_t* size) const {
  const void* p = sqlite3_column_blob(stmt_, column);
  *size = static_cast<size_t>(sqlite3_column_bytes(stmt_, column));
  return static_cast<const uint8_t*>(p);
}

bool SqliteStatement::IsNull(int column) const {
  return sqlite3_column_type(stmt_, column) == SQLITE_NULL;
}

}  // namespace fusemap::rosbag2_detail
