// What the rostests that start nodes themselves share: the node as a child process (SIGINT, then SIGKILL
// after 10 s, when the test ends; PR_SET_PDEATHSIG so that a test killed by rostest's time limit does not
// leave it behind), a wait with a deadline, and the tail of a log file.
#pragma once

#include <ros/ros.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>
#include <csignal>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

namespace snake_rl::test
{
/// Spins (an async spinner does the callbacks) until `done` or the wall-clock timeout; true if done.
inline bool waitFor(const std::function<bool()>& done, double timeout)
{
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(timeout);
  while (!done())
  {
    if (ros::WallTime::now() > end || !ros::ok())
      return false;
    ros::WallDuration(0.01).sleep();
  }
  return true;
}

/// The last `max_chars` characters of a file (a log, for a failure message).
inline std::string tail(const std::filesystem::path& file, size_t max_chars = 2000)
{
  std::ifstream in(file);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string s = ss.str();
  return s.size() > max_chars ? s.substr(s.size() - max_chars) : s;
}

class ChildProcess
{
public:
  /// execv(args[0], args); false if fork failed.
  bool start(const std::vector<std::string>& args)
  {
    // argv before fork: the child of a threaded process may only make async-signal-safe calls (no malloc).
    std::vector<char*> argv;
    argv.reserve(args.size());
    for (const auto& a : args)
      argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    pid_ = fork();
    if (pid_ < 0)
      return false;
    if (pid_ == 0)
    {
      prctl(PR_SET_PDEATHSIG, SIGTERM);
      execv(argv[0], argv.data());
      _exit(127);
    }
    return true;
  }

  /// True (and the exit status in *status, if given) if the child has ended or never started.
  bool exited(int* status = nullptr)
  {
    if (pid_ <= 0)
      return true;
    int s = 0;
    if (waitpid(pid_, &s, WNOHANG) == pid_)
    {
      pid_ = -1;
      if (status)
        *status = s;
      return true;
    }
    return false;
  }

  /// Sends `signal` and waits up to `timeout` s for the child to end; true (and its wait status) if it did.
  bool signalAndWait(int signal, double timeout, int* status = nullptr)
  {
    if (pid_ <= 0)
      return true;
    kill(pid_, signal);
    const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(timeout);
    while (ros::WallTime::now() < end)
    {
      if (exited(status))
        return true;
      ros::WallDuration(0.02).sleep();
    }
    return false;
  }

  void stop()
  {
    if (pid_ <= 0)
      return;
    kill(pid_, SIGINT);
    int status = 0;
    for (int i = 0; i < 100; ++i)  // 10 s for a clean shutdown
    {
      if (waitpid(pid_, &status, WNOHANG) == pid_)
      {
        pid_ = -1;
        return;
      }
      ros::WallDuration(0.1).sleep();
    }
    kill(pid_, SIGKILL);
    waitpid(pid_, &status, 0);
    pid_ = -1;
  }

  ~ChildProcess() { stop(); }

private:
  pid_t pid_ = -1;
};

}  // namespace snake_rl::test
