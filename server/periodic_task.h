#ifndef RFS_SERVER_PERIODIC_TASK_H_
#define RFS_SERVER_PERIODIC_TASK_H_

#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>

namespace rfs::server {

// Runs a task every `interval` on a thread of its own, the first time one
// interval after Start, until Stop (which waits for a run in progress to
// end). Not copyable; Start at most once.
class PeriodicTask {
 public:
  PeriodicTask() = default;
  PeriodicTask(const PeriodicTask&) = delete;
  PeriodicTask& operator=(const PeriodicTask&) = delete;
  ~PeriodicTask() { Stop(); }

  void Start(std::chrono::milliseconds interval, std::function<void()> task);
  void Stop();

 private:
  std::mutex mu_;
  std::condition_variable wake_;
  bool stop_ = false;  // Guarded by mu_.
  std::thread thread_;
};

}  // namespace rfs::server

#endif  // RFS_SERVER_PERIODIC_TASK_H_
