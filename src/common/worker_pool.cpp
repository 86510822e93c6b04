// WorkerPool: spin-then-block fork-join over a fixed set of threads.
#include "snake_rl/common/worker_pool.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

#include <chrono>

#include "snake_rl/common/error.h"

namespace snake_rl
{
namespace
{
void cpuRelax()
{
#if defined(__x86_64__) || defined(__i386__)
  _mm_pause();
#else
  std::this_thread::yield();
#endif
}

// Spin this long before blocking: longer than the agent's work between two env steps, so back-to-back steps
// never block, and short enough that an idle pool (the trainer inside a PPO update) gives its core back at once.
constexpr std::chrono::microseconds kSpin{100};

/// Spins until `ready()` or kSpin elapsed; returns ready().
template <typename Ready>
bool spinUntil(Ready ready)
{
  const auto deadline = std::chrono::steady_clock::now() + kSpin;
  for (;;)
  {
    for (int k = 0; k < 64; ++k)
    {
      if (ready())
        return true;
      cpuRelax();
    }
    if (std::chrono::steady_clock::now() > deadline)
      return ready();
  }
}

}  // namespace

WorkerPool::WorkerPool(int threads)
{
  if (threads < 0)
    throw InvalidArgument("WorkerPool: threads must be >= 0 (0: one per hardware thread), got " +
                          std::to_string(threads));
  if (threads == 0)
    threads = static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));
  workers_.reserve(static_cast<size_t>(threads - 1));
  for (int t = 1; t < threads; ++t)
    workers_.emplace_back([this, t] { workerLoop(t); });
}

WorkerPool::~WorkerPool()
{
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_.store(true);
    generation_.fetch_add(1);
  }
  wake_.notify_all();
  for (auto& w : workers_)
    w.join();
}

void WorkerPool::runShare(int thread, size_t n, const std::function<void(size_t)>& fn)
{
  for (size_t i = static_cast<size_t>(thread); i < n; i += static_cast<size_t>(threads()))
  {
    try
    {
      fn(i);
    }
    catch (...)
    {
      errors_[i] = std::current_exception();
    }
  }
}

void WorkerPool::run(size_t n, const std::function<void(size_t)>& fn)
{
  errors_.assign(n, nullptr);
  if (workers_.empty() || n <= 1)
  {
    runShare(0, n, fn);
  }
  else
  {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      job_ = &fn;
      job_size_ = n;
      pending_.store(static_cast<int>(workers_.size()));
      generation_.fetch_add(1);
    }
    wake_.notify_all();
    runShare(0, n, fn);
    if (!spinUntil([this] { return pending_.load(std::memory_order_acquire) == 0; }))
    {
      std::unique_lock<std::mutex> lock(mutex_);
      done_.wait(lock, [this] { return pending_.load() == 0; });
    }
  }
  for (auto& e : errors_)
    if (e)
      std::rethrow_exception(e);
}

void WorkerPool::workerLoop(int index)
{
  uint64_t seen = 0;
  for (;;)
  {
    if (!spinUntil([&] { return generation_.load(std::memory_order_acquire) != seen; }))
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] { return generation_.load() != seen; });
    }
    seen = generation_.load();
    if (stop_.load())
      return;
    const std::function<void(size_t)>* job = nullptr;
    size_t size = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      job = job_;
      size = job_size_;
    }
    runShare(index, size, *job);
    if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1)
    {
      std::lock_guard<std::mutex> lock(mutex_);
      done_.notify_one();
    }
  }
}

}  // namespace snake_rl
