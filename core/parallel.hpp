#pragma once
// Minimal data parallelism for the two cores of a cell PC: split [0, n) into contiguous
// blocks, one per thread. Results never depend on the thread count (each index is processed
// by exactly one thread, with no shared accumulation). An exception thrown by fn on any thread
// is rethrown on the calling thread once every thread has joined (the first one, if several):
// thrown on a worker thread it would end the process, where the caller can turn it into a
// status.

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace stevedore {

namespace parallel_internal {

/// The first exception thrown by any of the calls run through it.
class FirstError {
 public:
  template <typename F>
  void Run(F&& f) noexcept {
    try {
      f();
    } catch (...) {
      std::lock_guard lock(mutex_);
      if (!error_) error_ = std::current_exception();
    }
  }
  void RethrowIfAny() const {
    if (error_) std::rethrow_exception(error_);
  }

 private:
  std::mutex mutex_;
  std::exception_ptr error_;
};

}  // namespace parallel_internal

inline int ResolveThreads(int requested) {
  if (requested > 0) return requested;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

/// Calls fn(begin, end) on `threads` threads over contiguous blocks of [0, n).
template <typename Fn>
void ParallelBlocks(size_t n, int threads, Fn&& fn) {
  threads = static_cast<int>(
      std::min<size_t>(static_cast<size_t>(ResolveThreads(threads)), std::max<size_t>(1, n)));
  if (threads <= 1) {
    fn(size_t{0}, n);
    return;
  }
  parallel_internal::FirstError error;
  std::vector<std::thread> pool;
  const size_t block = (n + static_cast<size_t>(threads) - 1) / static_cast<size_t>(threads);
  for (int t = 1; t < threads; ++t) {
    const size_t b = std::min(n, block * static_cast<size_t>(t)), e = std::min(n, b + block);
    pool.emplace_back([&fn, &error, b, e] { error.Run([&] { fn(b, e); }); });
  }
  error.Run([&] { fn(size_t{0}, std::min(n, block)); });
  for (auto& th : pool) th.join();
  error.RethrowIfAny();
}

/// Calls fn(i) for every i in [0, n) on `threads` threads, handing out indices one at a time:
/// for a few dozen tasks of very different sizes (one per carton face), where contiguous
/// blocks would leave one thread idle. fn must write only to slot i of its outputs.
template <typename Fn>
void ParallelTasks(size_t n, int threads, Fn&& fn) {
  threads = static_cast<int>(
      std::min<size_t>(static_cast<size_t>(ResolveThreads(threads)), std::max<size_t>(1, n)));
  std::atomic<size_t> next{0};
  parallel_internal::FirstError error;
  auto worker = [&] {
    error.Run([&] {
      for (size_t i = next++; i < n; i = next++) fn(i);
    });
    next = n;  // after an exception, no thread starts another task
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
  error.RethrowIfAny();
}

}  // namespace stevedore
