// A ROS service call with a deadline. roscpp's ServiceClient::call() blocks until the server answers or the
// connection drops, and a server that is stopped (SIGSTOP, a debugger) or stuck in a callback keeps its socket
// open and never answers. So the call runs on a helper thread over a persistent client, and when the timeout
// passes the client is shut down: that drops the connection, and roscpp ends the pending call (it returns false).
#pragma once

#include <ros/ros.h>

#include <chrono>
#include <condition_variable>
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
};

/// Calls `client` (made persistent: `nh.serviceClient<Srv>(name, true)`) with `srv`, waiting at most `timeout` s
/// (wall) for the answer. After TimedOut the client is shut down; make a new one for the next call.
template <class Srv>
CallResult callWithin(ros::ServiceClient& client, Srv& srv, double timeout)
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
  const auto wait = std::chrono::duration<double>(timeout);
  if (shared->done_cv.wait_for(lock, wait, [&shared] { return shared->done; }))
  {
    srv = shared->srv;
    return shared->ok ? CallResult::Answered : CallResult::Failed;
  }
  lock.unlock();
  client.shutdown();  // drops the connection: the helper's call() returns false
  lock.lock();
  // Normally at once; a helper still blocked after this only holds its own copies and exits when roscpp lets it.
  shared->done_cv.wait_for(lock, std::chrono::seconds(1), [&shared] { return shared->done; });
  return CallResult::TimedOut;
}

/// The same over a client of its own, shut down before returning.
template <class Srv>
CallResult callWithin(ros::NodeHandle& nh, const std::string& service, Srv& srv, double timeout)
{
  ros::ServiceClient client = nh.serviceClient<Srv>(service, true);
  const CallResult result = callWithin(client, srv, timeout);
  client.shutdown();
  return result;
}

}  // namespace snake_rl::bridge
