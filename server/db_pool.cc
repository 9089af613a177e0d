#include "server/db_pool.h"

namespace rfs::server {

DbPool::DbPool(storage::StoreLocation location,
               storage::OpenOptions options,
               size_t max_idle)
    : location_(std::move(location)), options_(options), max_idle_(max_idle) {}

DbPool::Lease::~Lease() {
  if (pool_ != nullptr && dir_ != nullptr) pool_->Return(std::move(dir_));
}

StatusOr<DbPool::Lease> DbPool::Acquire() {
  {
    std::lock_guard lock(mu_);
    if (!idle_.empty()) {
      std::unique_ptr<storage::DataDir> dir = std::move(idle_.back());
      idle_.pop_back();
      return Lease(this, std::move(dir));
    }
  }
  RFS_ASSIGN_OR_RETURN(
      storage::DataDir dir,
      storage::DataDir::Open(location_, /*create=*/false, options_));
  return Lease(this, std::make_unique<storage::DataDir>(std::move(dir)));
}

void DbPool::Return(std::unique_ptr<storage::DataDir> dir) {
  if (dir->db().InTransaction()) return;  // A leaked transaction: drop it.
  std::lock_guard lock(mu_);
  if (idle_.size() < max_idle_) idle_.push_back(std::move(dir));
}

}  // namespace rfs::server
