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
      ++in_use_;
      return Lease(this, std::move(dir));
    }
  }
  RFS_ASSIGN_OR_RETURN(
      storage::DataDir dir,
      storage::DataDir::Open(location_, /*create=*/false, options_));
  std::lock_guard lock(mu_);
  ++in_use_;
  return Lease(this, std::make_unique<storage::DataDir>(std::move(dir)));
}

DbPool::Counts DbPool::counts() const {
  std::lock_guard lock(mu_);
  return {.idle = idle_.size(), .in_use = in_use_};
}

void DbPool::Return(std::unique_ptr<storage::DataDir> dir) {
  std::lock_guard lock(mu_);
  --in_use_;
  if (dir->db().InTransaction()) return;  // A leaked transaction: drop it.
  if (idle_.size() < max_idle_) idle_.push_back(std::move(dir));
}

}  // namespace rfs::server
