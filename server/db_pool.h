#ifndef RFS_SERVER_DB_POOL_H_
#define RFS_SERVER_DB_POOL_H_

#include <cstddef>
#include <filesystem>
#include <memory>
#include <mutex>
#include <vector>

#include "core/status.h"
#include "storage/data_dir.h"
#include "storage/database.h"
#include "storage/store_location.h"

namespace rfs::server {

// Connections to one installation's stores (a data directory, or PostgreSQL
// and an object store) for the server's threads to borrow: a Database is not
// thread-safe, so each request or job takes one for as long as it needs it
// and gives it back. Thread-safe.
class DbPool {
 public:
  // The location's database must exist already (the server creates it at
  // startup). At most `max_idle` returned connections are kept open.
  DbPool(storage::StoreLocation location,
         storage::OpenOptions options,
         size_t max_idle = 64);

  // A borrowed connection; returned to the pool on destruction. Move-only.
  class Lease {
   public:
    Lease(Lease&&) noexcept = default;
    Lease& operator=(Lease&&) noexcept = default;
    ~Lease();
    storage::DataDir& dir() { return *dir_; }
    storage::Database& db() { return dir_->db(); }

   private:
    friend class DbPool;
    Lease(DbPool* pool, std::unique_ptr<storage::DataDir> dir)
        : pool_(pool), dir_(std::move(dir)) {}
    DbPool* pool_ = nullptr;
    std::unique_ptr<storage::DataDir> dir_;
  };

  // An idle connection, or a new one. Errors of DataDir::Open.
  StatusOr<Lease> Acquire();

  struct Counts {
    size_t idle = 0;
    size_t in_use = 0;
  };
  // Connections kept idle and lent out now, for /metrics.
  Counts counts() const;

  // The local working directory (spool, uploads in progress).
  const std::filesystem::path& root() const { return location_.data; }
  const storage::StoreLocation& location() const { return location_; }

 private:
  void Return(std::unique_ptr<storage::DataDir> dir);

  const storage::StoreLocation location_;
  const storage::OpenOptions options_;
  const size_t max_idle_;
  mutable std::mutex mu_;
  std::vector<std::unique_ptr<storage::DataDir>> idle_;  // Guarded by mu_.
  size_t in_use_ = 0;                                    // Guarded by mu_.
};

}  // namespace rfs::server

#endif  // RFS_SERVER_DB_POOL_H_
