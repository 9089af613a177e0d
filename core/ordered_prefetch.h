#ifndef RFS_CORE_ORDERED_PREFETCH_H_
#define RFS_CORE_ORDERED_PREFETCH_H_

#include <condition_variable>
#include <cstddef>
#include <functional>
#include <map>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

namespace rfs {

// Computes items 0 .. count-1 on `workers` threads, at most `lookahead`
// ahead of the one taken last, and hands them out in order: a parallel map
// whose consumer is sequential (frames rendered while the writer writes,
// frames decoded while the tracker tracks) with bounded memory. Without
// workers, Take computes the item on the calling thread. `make(index,
// worker)` runs on worker `worker` (0 on the caller); for the output not to
// depend on the thread count it must depend on `index` alone.
template <typename T>
class OrderedPrefetch {
 public:
  using Make = std::function<T(size_t index, int worker)>;

  OrderedPrefetch(size_t count, int workers, size_t lookahead, Make make)
      : count_(count), lookahead_(lookahead), make_(std::move(make)) {
    for (int w = 0; w < workers; ++w)
      threads_.emplace_back([this, w] { Work(w); });
  }
  OrderedPrefetch(const OrderedPrefetch&) = delete;
  OrderedPrefetch& operator=(const OrderedPrefetch&) = delete;

  ~OrderedPrefetch() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    changed_.notify_all();
    for (std::thread& t : threads_) t.join();
  }

  // Blocks until item `index` is ready; items are taken in order 0, 1, ...
  T Take(size_t index) {
    if (threads_.empty()) return make_(index, 0);
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return ready_.count(index) > 0; });
    T item = std::move(ready_[index]);
    ready_.erase(index);
    taken_ = index + 1;
    lock.unlock();
    changed_.notify_all();
    return item;
  }

 private:
  void Work(int worker) {
    while (true) {
      size_t index = 0;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        changed_.wait(lock, [&] {
          return stop_ || next_ >= count_ || next_ < taken_ + lookahead_;
        });
        if (stop_ || next_ >= count_) return;
        index = next_++;
      }
      T item = make_(index, worker);
      {
        std::lock_guard<std::mutex> lock(mutex_);
        ready_[index] = std::move(item);
      }
      changed_.notify_all();
    }
  }

  const size_t count_;
  const size_t lookahead_;
  const Make make_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::map<size_t, T> ready_;
  size_t next_ = 0;
  size_t taken_ = 0;
  bool stop_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace rfs

#endif  // RFS_CORE_ORDERED_PREFETCH_H_
