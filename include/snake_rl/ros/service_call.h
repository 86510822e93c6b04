// A ROS service call with a deadline. roscpp's ServiceClient::call() blocks until the server answers or the
// connection drops, and a server that is stopped (SIGSTOP, a debugger) or stuck in a callback keeps its socket
// open and never answers. So the call runs on a helper thread over a persistent client, and when the timeout
// passes the client is shut down: that drops the connection, and roscpp ends the pending call (it returns false).
#pragma once

#include <ros/ros.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace snake_rl::bridge
{
enum class CallResult
{
  Answered,  // the server answered (srv holds its response)
  Failed,    // call() returned false at once: no such service, the connection dropped, the handler failed
  TimedOut,  // no answer within the timeout: the call was cancelled
  Aborted,   // `abort` said so before the answer came: the call was cancelled
};

/// Calls `client` (made persistent: `nh.serviceClient<Srv>(name, true)`) with `srv`, waiting at most `timeout` s
/// (wall) for the answer, and looking at `abort` (if given) every 20 ms. After TimedOut or Aborted the client
/// is shut down; make a new one for the next call.
template <class Srv>
CallResult callWithin(ros::ServiceClient& client, Srv& srv, double timeout,
                      const std::function<bool()>& abort = nullptr)
{
  struct Shared
  {
    std::mutex mutex;
    std::condition_variable done_cv;
    bool done = false;
    bool ok = false;
    Srv srv;
  };
  auto shared = std::make_shared<Shared>();
  // The thread owns a copy of the request; `shared` outlives whichever of the two finishes last. (A master that
  // takes longer than the timeout to look the service up could leave the helper blocked on a fresh connection;
  // the caller returns all the same.)
  std::thread(
      [shared, client, request = srv]() mutable
      {
        Srv s = request;
        const bool ok = client.call(s);
        const std::lock_guard<std::mutex> lock(shared->mutex);
        shared->srv = std::move(s);
        shared->ok = ok;
        shared->done = true;
        shared->done_cv.notify_all();
      })
      .detach();
  std::unique_lock<std::mutex> lock(shared->mutex);
  const std::chrono::steady_clock::time_point deadline =
      std::chrono::steady_clock::now() +
      std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(timeout));
  CallResult result = CallResult::TimedOut;
  for (;;)
  {
    const std::chrono::steady_clock::time_point slice =
        std::min(deadline, std::chrono::steady_clock::now() + std::chrono::milliseconds(20));
    if (shared->done_cv.wait_until(lock, slice, [&shared] { return shared->done; }))
    {
      srv = shared->srv;
      return shared->ok ? CallResult::Answered : CallResult::Failed;
    }
    if (std::chrono::steady_clock::now() >= deadline)
      break;
    if (abort && abort())
    {
      result = CallResult::Aborted;
      break;
    }
  }
  lock.unlock();
  client.shutdown();  // drops the connection: the helper's call() returns false
  lock.lock();
  // Normally at once; a helper still blocked after this only holds its own copies and exits when roscpp lets it.
  shared->done_cv.wait_for(lock, std::chrono::seconds(1), [&shared] { return shared->done; });
  return result;
}

/// The same over a client of its own, shut down before returning.
template <class Srv>
CallResult callWithin(ros::NodeHandle& nh, const std::string& service, Srv& srv, double timeout,
                      const std::function<bool()>& abort = nullptr)
{
  ros::ServiceClient client = nh.serviceClient<Srv>(service, true);
  const CallResult result = callWithin(client, srv, timeout, abort);
  client.shutdown();
  return result;
}

}  // namespace snake_rl::bridge
