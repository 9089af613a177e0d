#include "server/periodic_task.h"

#include <utility>

namespace rfs::server {

void PeriodicTask::Start(std::chrono::milliseconds interval,
                         std::function<void()> task) {
  thread_ = std::thread([this, interval, task = std::move(task)] {
    std::unique_lock lock(mu_);
    while (!stop_) {
      wake_.wait_for(lock, interval, [&] { return stop_; });
      if (stop_) break;
      lock.unlock();
      task();
      lock.lock();
    }
  });
}

void PeriodicTask::Stop() {
  {
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

}  // namespace rfs::server
