// A read-only sqlite3 database and its prepared statements (internal to the ROS 2 bag reader).
// Every failure is an InputError naming the database file.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

struct sqlite3;
struct sqlite3_stmt;

namespace fusemap::rosbag2_detail {

class SqliteDb {
 public:
  /// Opens `path` read-only; throws InputError when it is missing or not an sqlite3 database.
  explicit SqliteDb(std::string path);
  ~SqliteDb();
  SqliteDb(const SqliteDb&) = delete;
  SqliteDb& operator=(const SqliteDb&) = delete;

  const std::string& path() const { return path_; }
  sqlite3* handle() const { return db_; }
  [[noreturn]] void Fail(const std::string& what) const;

 private:
  std::string path_;
  sqlite3* db_ = nullptr;
};

class SqliteStatement {
 public:
  /// `what` names the query in errors ("reading the topics table").
  SqliteStatement(const SqliteDb& db, const std::string& sql, std::string what);
  ~SqliteStatement();
  SqliteStatement(const SqliteStatement&) = delete;
  SqliteStatement& operator=(const SqliteStatement&) = delete;

  void BindInt64(int index, int64_t value);  ///< 1-based, as in sqlite
  /// Advances to the next row; false when there is none.
  bool Step();
  int64_t Int64(int column) const;
  std::string Text(int column) const;
  /// The blob of `column` in the current row, valid until the next Step().
  const uint8_t* Blob(int column, size_t* size) const;
  bool IsNull(int column) const;

 private:
  const SqliteDb& db_;
  std::string what_;
  sqlite3_stmt* stmt_ = nullptr;
};

}  // namespace fusemap::rosbag2_detail
