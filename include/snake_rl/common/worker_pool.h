// A fixed pool of worker threads for fine-grained fork-join work: the trainer steps its parallel envs on it
// once per control step (tens of microseconds of work per env), so a hand-off must cost far less than a
// condition-variable wake-up. Workers spin briefly on an atomic generation counter before they block, and
// the caller takes a share of the work itself.
//
// Determinism: run(n, fn) calls fn(i) exactly once for every i in [0, n), item i always on the same thread
// (thread i % threads(), the caller being thread 0), and returns when all calls returned. Which thread runs
// an item never changes what it computes when the items are independent (one env each), so results do not
// depend on timing or on the number of threads.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace snake_rl
{
class WorkerPool
{
public:
  /// `threads` >= 1 counts the caller: threads - 1 workers are started. 0 means one per hardware thread.
  explicit WorkerPool(int threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }

  /// Calls fn(i) for i in [0, n) spread over the threads and waits for all. If any call throws, the exception
  /// of the lowest such i is rethrown here after every call finished. Not reentrant.
  void run(size_t n, const std::function<void(size_t)>& fn);

private:
  void workerLoop(int index);
  void runShare(int thread, size_t n, const std::function<void(size_t)>& fn);

  std::vector<std::thread> workers_;
  std::vector<std::exception_ptr> errors_;  // one per item of the current run

  // The current job, published by bumping generation_.
  const std::function<void(size_t)>* job_ = nullptr;
  size_t job_size_ = 0;
  std::atomic<uint64_t> generation_{0};
  std::atomic<int> pending_{0};  // workers still busy with the current generation
  std::atomic<bool> stop_{false};

  std::mutex mutex_;
  std::condition_variable wake_;  // workers that stopped spinning wait here
  std::condition_variable done_;  // the caller, once it stopped spinning
};

}  // namespace snake_rl
