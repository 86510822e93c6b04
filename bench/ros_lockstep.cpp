// ros_lockstep: what training through swimmer_sim over ROS topics costs, all measured in one run so the
// machine's load falls on every figure alike (docs/BENCHMARKS.md, "ROS lockstep"):
//   1. the transport limit: the p50 round trip of a Float64MultiArray of the command's size between this
//      process and an echo node (loopback TCPROS, TCP_NODELAY both ways, the echo spins like swimmer_sim), the
//      p50 of an in-process env::Swimmer step, and limit = 1 / (round trip + env step);
//   2. lockstep: a RosSwimmerEnv stepping a swimmer_sim process (steps/s, p50/p99 step latency, ratio to the
//      limit, target >= 0.8), and two envs on two threads stepping two sims;
//   3. in-process pairing: a SwimmerSim object (its callbacks on their own queue and AsyncSpinner thread) and a
//      RosSwimmerEnv in this process, where roscpp hands the messages over without TCP;
//   4. training: a PPO Session (swimmer, eval_every 0) whose training envs are RosSwimmerEnvs, against the same
//      Session with in-process envs; with one sim (num_envs 1, threads 1) and two (num_envs 2, threads 2).
// The load of a shared machine swings within seconds, so the run is R rounds, each measuring everything once
// with N / R steps in the order above: rates and ratios are the medians of the rounds' own (a ratio compares
// two measurements of the same round), latency percentiles are over all rounds' steps. CPU time per step is
// printed too (this process, and the echo node's or sims' processes from /proc/<pid>/stat): it is much less
// sensitive to the load than wall time. Warm-ups, session set-up and connecting are not timed.
//
// By default it starts its own master (`rosmaster --core` on a free loopback port, no rosout node: no roscore
// needed, nothing else on it) and, from the directory of this executable, the echo node (itself, --echo) and
// two swimmer_sim processes (`__ns:=/bench_0`, `/bench_1`; lockstep, the sim's default params). Every child
// gets SIGTERM when the run ends (or when this process dies: PR_SET_PDEATHSIG). --existing-master uses
// $ROS_MASTER_URI instead (nothing else may command /bench_0, /bench_1 or /bench_ip there).
//
// usage: ros_lockstep [--steps N] [--rounds R] [--quick] [--seed S] [--master-port P | --existing-master]
//                     [--sim PATH] [--model URDF] [--keep-logs] [--scaling N1,N2,...]
//   N env steps (and round trips) per measurement, over all rounds; default 40960 in 5 rounds (4 PPO rollouts
//   of 2048 a round), about 10 s per lockstep or ROS-training measurement on the project's loaded 2-core
//   machine, 2-3 min in all; --quick: 4096 in 2 rounds (about 20 s).
//   --scaling N1,N2,...: instead, PPO training through N1, N2, ... sims (that many swimmer_sim processes are
//   started), against in-process training with 1 and 2 envs: the "Training through N sims" table.
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <std_msgs/Float64MultiArray.h>

#include "snake_rl/ros/swimmer_sim.h"

#include "snake_rl/ros/ros_swimmer_env.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>
#include <csignal>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <memory>
#include <mutex>
#include <numeric>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/common/random.h"
#include "snake_rl/env/swimmer.h"
#include "snake_rl/env/wrapper.h"
#include "snake_rl/train/run_config.h"
#include "snake_rl/train/session.h"

namespace fs = std::filesystem;
namespace train = snake_rl::train;
using snake_rl::bridge::RosSwimmerEnv;
using snake_rl::bridge::RosSwimmerEnvOptions;
using Array = std_msgs::Float64MultiArray;
using Clock = std::chrono::steady_clock;

namespace
{
constexpr const char* kPing = "/ros_lockstep/ping";
constexpr const char* kPong = "/ros_lockstep/pong";
constexpr int kActionTable = 1000;  // random actions drawn once and cycled: no draws in the timed loops
constexpr long kWarmup = 200;       // untimed steps before each measurement (connections, caches, page-in)
constexpr double kStartTimeout = 30.0;

double secondsSince(Clock::time_point t0)
{
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double cpuSeconds()
{
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::string loadAverage()
{
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

// ---- child processes ----

/// A process started by fork/exec, stopped (SIGTERM, then SIGKILL) when this object goes. Its stdout and stderr
/// go to `log`. It also gets SIGTERM if this process dies first, so no sim outlives a crashed benchmark.
class Child
{
public:
  Child(std::string name, const std::vector<std::string>& argv, const std::string& log) : name_(std::move(name))
  {
    // Everything the child needs is prepared here: between fork and exec it only calls async-signal-safe
    // functions (this process has threads by now).
    std::vector<char*> args;
    args.reserve(argv.size());
    for (const std::string& a : argv)
      args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0)
      throw snake_rl::IoError("cannot write " + log);
    const pid_t parent = ::getpid();
    pid_ = ::fork();
    if (pid_ < 0)
    {
      ::close(fd);
      throw snake_rl::Error("fork failed for " + name_);
    }
    if (pid_ == 0)
    {
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (::getppid() != parent)
        ::_exit(127);
      ::dup2(fd, STDOUT_FILENO);
      ::dup2(fd, STDERR_FILENO);
      ::execv(args[0], args.data());
      ::_exit(127);
    }
    ::close(fd);
  }
  ~Child() { stop(); }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  /// True once the process has ended (reaps it).
  bool exited()
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (!done_ && pid_ > 0)
    {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_)
      {
        done_ = true;
        status_ = status;
      }
    }
    return done_;
  }
  std::string describeExit()
  {
    exited();
    if (!done_)
      return name_ + " is running";
    if (WIFEXITED(status_))
      return name_ + " exited with code " + std::to_string(WEXITSTATUS(status_));
    return name_ + " died of signal " + std::to_string(WTERMSIG(status_));
  }
  void stop()
  {
    if (pid_ <= 0 || exited())
      return;
    ::kill(pid_, SIGTERM);
    for (int i = 0; i < 50 && !exited(); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (!exited())
    {
      ::kill(pid_, SIGKILL);
      const std::lock_guard<std::mutex> lock(mutex_);
      ::waitpid(pid_, &status_, 0);
      done_ = true;
    }
  }
  const std::string& name() const { return name_; }
  /// The process's user + system CPU seconds so far, from /proc/<pid>/stat (clock ticks: 10 ms resolution,
  /// fine over a measurement of seconds); 0 once it has gone.
  double cpuSeconds() const
  {
    std::ifstream in("/proc/" + std::to_string(pid_) + "/stat");
    std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t paren = stat.rfind(')');
    if (paren == std::string::npos)
      return 0.0;
    std::istringstream fields(stat.substr(paren + 2));  // field 3 (state) on
    std::string field;
    double ticks = 0.0;
    for (int k = 3; k <= 15 && fields >> field; ++k)
      if (k >= 14)  // utime, stime
        ticks += std::stod(field);
    return ticks / static_cast<double>(::sysconf(_SC_CLK_TCK));
  }

private:
  std::string name_;
  pid_t pid_ = -1;
  std::mutex mutex_;  // should_abort may ask from two env threads
  bool done_ = false;
  int status_ = 0;
};

std::string findOnPath(const std::string& program)
{
  const char* path = std::getenv("PATH");
  std::stringstream dirs(std::string("/usr/bin:") + (path ? path : ""));
  std::string dir;
  while (std::getline(dirs, dir, ':'))
    if (!dir.empty() && ::access((dir + "/" + program).c_str(), X_OK) == 0)
      return dir + "/" + program;
  throw snake_rl::ConfigError("" + program + " is not on PATH (apt-get install ros-core-dev)");
}

std::string selfExecutable()
{
  return fs::read_symlink("/proc/self/exe").string();
}

/// A loopback port nobody listens on now (the kernel's choice).
int freePort()
{
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof(addr);
  if (s < 0 || ::bind(s, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 ||
      ::getsockname(s, reinterpret_cast<sockaddr*>(&addr), &len) != 0)
    throw snake_rl::Error("cannot find a free port");
  const int port = ntohs(addr.sin_port);
  ::close(s);
  return port;
}

/// urdf/swimmer3.urdf under $SNAKE_RL_SOURCE_DIR or a parent of this executable (as env_throughput finds it).
std::string defaultModel()
{
  std::vector<fs::path> roots;
  if (const char* dir = std::getenv("SNAKE_RL_SOURCE_DIR"))
    roots.emplace_back(dir);
  for (fs::path dir = fs::path(selfExecutable()).parent_path(); !dir.empty() && dir != dir.root_path();
       dir = dir.parent_path())
  {
    roots.push_back(dir);
    roots.push_back(dir / "share" / "snake_rl");
  }
  for (const fs::path& root : roots)
    if (fs::exists(root / "urdf" / "swimmer3.urdf"))
      return fs::absolute(root / "urdf" / "swimmer3.urdf").string();
  return "urdf/swimmer3.urdf";
}

// ---- statistics ----

double percentile(std::vector<double> v, double q)
{
  if (v.empty())
    return 0.0;
  const auto k = static_cast<size_t>(std::lround(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

double median(std::vector<double> v)
{
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  if (n == 0)
    return 0.0;
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// CPU seconds of this process and of the peer processes a measurement involves, sampled at its start.
class CpuMeter
{
public:
  explicit CpuMeter(std::vector<Child*> peers = {})
    : peers_(std::move(peers)), self0_(cpuSeconds()), peers0_(peerSeconds())
  {
  }
  double self() const { return cpuSeconds() - self0_; }
  double peers() const { return peers_.empty() ? -1.0 : peerSeconds() - peers0_; }

private:
  double peerSeconds() const
  {
    double s = 0.0;
    for (const Child* c : peers_)
      s += c->cpuSeconds();
    return s;
  }
  std::vector<Child*> peers_;
  double self0_;
  double peers0_;
};

/// One timed loop: its steps, wall and CPU time, and the latency of every step (empty for training).
struct Sample
{
  long steps = 0;
  double wall_s = 0.0;
  double cpu_s = 0.0;        // this process, all threads
  double peer_cpu_s = -1.0;  // the echo node's or the sims' processes; -1: none
  std::vector<double> us;
  bool training = false;  // us: the env.step() calls inside a training run
  uint64_t episodes = 0;
  double rate() const { return static_cast<double>(steps) / wall_s; }
  double p50() const { return percentile(us, 0.5); }
};

Sample makeSample(std::vector<double> us, long steps, double wall_s, const CpuMeter& cpu)
{
  Sample s;
  s.steps = steps;
  s.wall_s = wall_s;
  s.cpu_s = cpu.self();
  s.peer_cpu_s = cpu.peers();
  s.us = std::move(us);
  return s;
}

/// One measurement over the rounds: rates as the median of the rounds' rates, latencies pooled.
struct Series
{
  std::vector<Sample> rounds;

  double rate() const
  {
    std::vector<double> r;
    for (const Sample& s : rounds)
      r.push_back(s.rate());
    return median(r);
  }
  std::vector<double> pooled() const
  {
    std::vector<double> all;
    for (const Sample& s : rounds)
      all.insert(all.end(), s.us.begin(), s.us.end());
    return all;
  }
  double p(double q) const { return percentile(pooled(), q); }
  double meanUs() const
  {
    const std::vector<double> all = pooled();
    return std::accumulate(all.begin(), all.end(), 0.0) / static_cast<double>(all.size());
  }
  long steps() const
  {
    long n = 0;
    for (const Sample& s : rounds)
      n += s.steps;
    return n;
  }
  double cpuPerStepUs() const
  {
    double c = 0.0;
    for (const Sample& s : rounds)
      c += s.cpu_s;
    return 1e6 * c / static_cast<double>(steps());
  }
  /// This process's and the peers' CPU time per step.
  double totalCpuPerStepUs() const { return cpuPerStepUs() + std::max(0.0, peerCpuPerStepUs()); }
  double peerCpuPerStepUs() const
  {
    double c = 0.0;
    for (const Sample& s : rounds)
    {
      if (s.peer_cpu_s < 0)
        return -1.0;
      c += s.peer_cpu_s;
    }
    return 1e6 * c / static_cast<double>(steps());
  }
};

void printSeries(const std::string& key, const Series& f)
{
  const char* k = key.c_str();
  std::printf("%s_steps_per_s: %.0f (median of %zu rounds)\n", k, f.rate(), f.rounds.size());
  // Training: the latencies are those of the env.step() calls inside it.
  const bool training = f.rounds.front().training;
  const char* lat = training ? "_env_step" : "";
  if (!f.rounds.front().us.empty())
    std::printf("%s%s_mean_us: %.1f\n%s%s_p50_us: %.1f\n%s%s_p90_us: %.1f\n%s%s_p99_us: %.1f\n", k, lat, f.meanUs(), k,
                lat, f.p(0.5), k, lat, f.p(0.9), k, lat, f.p(0.99));
  if (training)
  {
    double in_step = 0.0;
    double wall = 0.0;
    for (const Sample& s : f.rounds)
    {
      in_step += 1e-6 * std::accumulate(s.us.begin(), s.us.end(), 0.0);
      wall += s.wall_s;
    }
    std::printf("%s_env_step_share: %.3f (time in env.step() / wall time, summed over the envs)\n", k, in_step / wall);
  }
  std::printf("%s_cpu_per_step_us: %.1f (this process)\n", k, f.cpuPerStepUs());
  if (f.peerCpuPerStepUs() >= 0)
    std::printf("%s_peer_cpu_per_step_us: %.1f (the echo node's or the sims' processes)\n", k, f.peerCpuPerStepUs());
}

void checkRos()
{
  if (!ros::ok())
    throw snake_rl::SimUnavailable("ROS shut down (interrupted?)");
}

// ---- 1. the transport limit ----

/// The echo node (this executable with --echo): every ping back as a pong, from ros::spin() on the global
/// queue, the way swimmer_sim answers a command.
int runEcho(int argc, char** argv)
{
  ros::init(argc, argv, "ros_lockstep_echo", ros::init_options::NoRosout);
  ros::NodeHandle nh;
  ros::Publisher pong = nh.advertise<Array>(kPong, 100);
  ros::Subscriber ping = nh.subscribe<Array>(
      kPing, 100, boost::function<void(const Array::ConstPtr&)>([&pong](const Array::ConstPtr& m) { pong.publish(m); }),
      ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());
  ros::spin();
  return 0;
}

/// Ping-pong with the echo node, waited for the way RosSwimmerEnv waits for step_info (its own queue,
/// callAvailable with a timeout): the per-step transport cost of lockstep without the physics.
class PingPong
{
public:
  PingPong(int size, Child& echo) : echo_(echo)
  {
    nh_.setCallbackQueue(&queue_);
    sub_ = nh_.subscribe<Array>(
        kPong, 100,
        boost::function<void(const Array::ConstPtr&)>([this](const Array::ConstPtr& m) { last_ = m->data[0]; }),
        ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());
    pub_ = nh_.advertise<Array>(kPing, 100);
    msg_.data.assign(static_cast<size_t>(size), 0.0);
    // The echo's pong publisher may not have us as a subscriber yet: ping until a pong comes back.
    const auto t0 = Clock::now();
    while (pub_.getNumSubscribers() == 0 || !once(0.2))
    {
      checkRos();
      if (echo_.exited())
        throw snake_rl::Error(echo_.describeExit());
      if (secondsSince(t0) > kStartTimeout)
        throw snake_rl::Error("no pong from the echo node within " + std::to_string(kStartTimeout) + " s");
      queue_.callAvailable(ros::WallDuration(0.05));
    }
  }

  Sample measure(long n)
  {
    for (long k = 0; k < kWarmup; ++k)
      if (!once(5.0))
        throw snake_rl::Error("a ping got no pong within 5 s (warm-up)");
    std::vector<double> us(static_cast<size_t>(n));
    const CpuMeter cpu({&echo_});
    const auto start = Clock::now();
    for (long k = 0; k < n; ++k)
    {
      const auto t = Clock::now();
      if (!once(5.0))
        throw snake_rl::Error("ping " + std::to_string(k) + " got no pong within 5 s");
      us[static_cast<size_t>(k)] = 1e6 * secondsSince(t);
      if (k % 1000 == 0)
        checkRos();
    }
    const double wall = secondsSince(start);
    return makeSample(std::move(us), n, wall, cpu);
  }

private:
  bool once(double timeout)
  {
    msg_.data[0] = ++seq_;
    pub_.publish(msg_);
    const auto t0 = Clock::now();
    while (last_ != seq_)
    {
      const double left = timeout - secondsSince(t0);
      if (left <= 0)
        return false;
      queue_.callAvailable(ros::WallDuration(std::min(left, 0.05)));
    }
    return true;
  }

  Child& echo_;
  ros::CallbackQueue queue_;  // before nh_: outlives the subscription
  ros::NodeHandle nh_;
  ros::Subscriber sub_;
  ros::Publisher pub_;
  Array msg_;
  double seq_ = 0.0;
  double last_ = -1.0;
};

/// In-process env::Swimmer steps (the physics the sim runs per command), resetting when an episode ends.
Sample measureEnvStep(long n, const std::string& model, const std::vector<Eigen::VectorXd>& actions, uint64_t seed)
{
  snake_rl::env::Swimmer env(model);
  env.reset(seed);
  for (long k = 0; k < kWarmup; ++k)
    env.step(actions[static_cast<size_t>(k % kActionTable)]);
  env.reset(seed);
  std::vector<double> us(static_cast<size_t>(n));
  double sink = 0.0;
  const CpuMeter cpu;
  const auto start = Clock::now();
  for (long k = 0; k < n; ++k)
  {
    const auto t = Clock::now();
    const snake_rl::env::StepResult r = env.step(actions[static_cast<size_t>(k % kActionTable)]);
    us[static_cast<size_t>(k)] = 1e6 * secondsSince(t);
    sink += r.reward;
    if (r.terminated || r.truncated)
      env.reset();
  }
  const double wall = secondsSince(start);
  if (!std::isfinite(sink))
    throw snake_rl::Error("the in-process swimmer's rewards are not finite");
  return makeSample(std::move(us), n, wall, cpu);
}

// ---- 2, 3. lockstep ----

/// A seeded reset and a few hundred steps: the connections and caches warm, outside the clock.
void warmUp(snake_rl::env::Env& env, const std::vector<Eigen::VectorXd>& actions, uint64_t seed)
{
  env.reset(seed);
  for (long k = 0; k < kWarmup; ++k)
    if (const auto r = env.step(actions[static_cast<size_t>(k % kActionTable)]); r.terminated || r.truncated)
      env.reset();
}

/// Steps `env` n times, timing each step() into `us`; the resets at episode ends (no round trip: the sim
/// started the new episode by itself) are inside the caller's wall time but not the latencies.
void timedSteps(snake_rl::env::Env& env, long n, const std::vector<Eigen::VectorXd>& actions, std::vector<double>& us)
{
  us.reserve(static_cast<size_t>(n));
  for (long k = 0; k < n; ++k)
  {
    const auto t = Clock::now();
    const snake_rl::env::StepResult r = env.step(actions[static_cast<size_t>(k % kActionTable)]);
    us.push_back(1e6 * secondsSince(t));
    if (r.terminated || r.truncated)
      env.reset();
    if (k % 1000 == 0)
      checkRos();
  }
}

/// One env per sim, each on its own thread (one env alone: on this thread), n steps each. Warm-ups are not
/// timed. `sims`: the processes whose CPU time counts as the peers'.
Sample measureLockstep(const std::vector<RosSwimmerEnv*>& envs, const std::vector<Child*>& sims, long n,
                       const std::vector<Eigen::VectorXd>& actions, uint64_t seed)
{
  std::vector<std::vector<double>> us(envs.size());
  for (size_t i = 0; i < envs.size(); ++i)
    warmUp(*envs[i], actions, seed + i);
  if (envs.size() == 1)
  {
    const CpuMeter cpu(sims);
    const auto start = Clock::now();
    timedSteps(*envs[0], n, actions, us[0]);
    const double wall = secondsSince(start);
    return makeSample(std::move(us[0]), n, wall, cpu);
  }
  std::vector<std::exception_ptr> errors(envs.size());
  const CpuMeter cpu(sims);
  const auto start = Clock::now();
  std::vector<std::thread> threads;
  for (size_t i = 0; i < envs.size(); ++i)
    threads.emplace_back(
        [&, i]
        {
          try
          {
            timedSteps(*envs[i], n, actions, us[i]);
          }
          catch (...)
          {
            errors[i] = std::current_exception();
          }
        });
  for (std::thread& t : threads)
    t.join();
  const double wall = secondsSince(start);
  for (const std::exception_ptr& e : errors)
    if (e)
      std::rethrow_exception(e);
  std::vector<double> all;
  for (const std::vector<double>& v : us)
    all.insert(all.end(), v.begin(), v.end());
  return makeSample(std::move(all), n * static_cast<long>(envs.size()), wall, cpu);
}

// ---- 4. training ----

/// Times every step() of the env it wraps into `us` (one vector per env: envs step on their own threads).
class StepTimer : public snake_rl::env::Wrapper
{
public:
  StepTimer(snake_rl::env::EnvPtr inner, std::vector<double>* us) : Wrapper(std::move(inner)), us_(us) {}
  snake_rl::env::StepResult step(const Eigen::VectorXd& action) override
  {
    const auto t = Clock::now();
    snake_rl::env::StepResult r = inner_->step(action);
    us_->push_back(1e6 * secondsSince(t));
    return r;
  }
  // Split-phase as the env it wraps (the trainer overlaps RosSwimmerEnvs): timed from begin to end.
  bool beginStep(const Eigen::VectorXd& action) override
  {
    begin_ = Clock::now();
    return inner_->beginStep(action);
  }
  snake_rl::env::StepResult endStep() override
  {
    snake_rl::env::StepResult r = inner_->endStep();
    us_->push_back(1e6 * secondsSince(begin_));
    return r;
  }

private:
  std::vector<double>* us_;
  Clock::time_point begin_;
};

/// PPO on the swimmer for `steps` training steps, eval_every 0 (the final evaluation is Session::finish()'s,
/// never called), num_envs = threads = `num_envs`, training env i from `factory` if given. Building the session
/// (and connecting its ROS envs) is not timed.
Sample measureTraining(const std::string& out, uint64_t steps, uint64_t seed, int num_envs,
                       const std::function<snake_rl::env::EnvPtr(const train::RunConfig&, int)>& factory,
                       const std::vector<Child*>& sims)
{
  train::SessionOptions o;
  o.algorithm = "ppo";
  o.env = "swimmer";
  o.total_steps = steps;
  o.seed = seed;
  o.force = true;
  o.out = out;
  // In-process envs step on one thread each; ROS envs overlap their round trips on the trainer's thread.
  const int threads = factory ? 1 : num_envs;
  o.overrides = {"trainer.eval_every=0", "trainer.num_envs=" + std::to_string(num_envs),
                 "trainer.threads=" + std::to_string(threads)};
  // Every training env (the session's own makeEnv(config, seed + i) when there is no factory) in a StepTimer.
  std::vector<std::vector<double>> us(static_cast<size_t>(num_envs));
  for (std::vector<double>& v : us)
    v.reserve(steps / static_cast<size_t>(num_envs) + 16);
  o.env_factory = [&](const train::RunConfig& config, int i) -> snake_rl::env::EnvPtr
  {
    snake_rl::env::EnvPtr env = factory ? factory(config, i) : train::makeEnv(config, seed + static_cast<uint64_t>(i));
    return std::make_unique<StepTimer>(std::move(env), &us[static_cast<size_t>(i)]);
  };
  train::Session session(o);
  for (std::vector<double>& v : us)
    v.clear();  // whatever the session did before the clock
  train::Trainer& trainer = session.trainer();
  const CpuMeter cpu(sims);
  const auto start = Clock::now();
  trainer.run([] { return !ros::ok(); });
  const double wall = secondsSince(start);
  checkRos();
  const train::TrainerState& state = trainer.state();
  if (state.step < steps)
    throw snake_rl::Error("training stopped after " + std::to_string(state.step) + " of " + std::to_string(steps) +
                          " steps");
  if (state.interrupted_episodes > 0)
    throw snake_rl::Error(std::to_string(state.interrupted_episodes) +
                          " training episodes were interrupted (a sim was lost)");
  std::vector<double> all;
  for (const std::vector<double>& v : us)
    all.insert(all.end(), v.begin(), v.end());
  Sample s = makeSample(std::move(all), static_cast<long>(state.step), wall, cpu);
  s.training = true;
  s.episodes = state.episode;
  return s;
}

// ---- the run ----

struct Options
{
  long steps = 40960;
  bool steps_given = false;
  int rounds = 5;
  bool rounds_given = false;
  uint64_t seed = 1;
  int master_port = 0;  // 0: a free one
  bool existing_master = false;
  std::string sim_bin;  // default: swimmer_sim next to this executable
  std::string model;    // default: urdf/swimmer3.urdf of the source tree
  bool keep_logs = false;
  std::vector<int> scaling;  // --scaling: PPO training through these numbers of sims instead of the rest
};

int usage(const char* why)
{
  std::fprintf(stderr,
               "ros_lockstep: %s\nusage: ros_lockstep [--steps N] [--rounds R] [--quick] [--seed S] [--master-port P "
               "| --existing-master] [--sim PATH] [--model URDF] [--keep-logs] [--scaling 1,2,4,8,16]\n",
               why);
  return 2;
}

void row(const char* what, const std::string& rate, const std::string& p50, const std::string& p99,
         const std::string& ratio)
{
  std::printf("| %-44s | %9s | %8s | %8s | %-32s |\n", what, rate.c_str(), p50.c_str(), p99.c_str(), ratio.c_str());
}

std::string fmt(const char* format, double v)
{
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, v);
  return buf;
}

/// --scaling: PPO training through N sims for every N asked for, against in-process training with 1 and 2 envs,
/// round by round like the rest. Prints the table of docs/BENCHMARKS.md "Training through N sims".
int runScaling(const Options& opt, const fs::path& tmp, std::vector<std::unique_ptr<Child>>& sims,
               const std::function<snake_rl::env::EnvPtr(const train::RunConfig&, int)>& factory)
{
  const auto steps = static_cast<uint64_t>(opt.steps / opt.rounds);
  std::vector<Series> ros(opt.scaling.size());
  Series local1, local2;
  for (int r = 0; r < opt.rounds; ++r)
  {
    const std::string tag = std::to_string(r);
    local1.rounds.push_back(measureTraining((tmp / ("s_local1_" + tag)).string(), steps, opt.seed, 1, {}, {}));
    local2.rounds.push_back(measureTraining((tmp / ("s_local2_" + tag)).string(), steps, opt.seed, 2, {}, {}));
    std::printf("round %d/%d: in-process 1 env %.0f/s, 2 envs %.0f/s", r + 1, opt.rounds, local1.rounds.back().rate(),
                local2.rounds.back().rate());
    for (size_t k = 0; k < opt.scaling.size(); ++k)
    {
      const int n = opt.scaling[k];
      std::vector<Child*> used;
      used.reserve(n);
      for (int i = 0; i < n; ++i)
        used.push_back(sims[static_cast<size_t>(i)].get());
      // At least two PPO rollouts per sim count (2048 steps each), so every N trains and updates alike.
      const uint64_t n_steps = std::max<uint64_t>(steps, 2 * 2048);
      ros[k].rounds.push_back(measureTraining((tmp / ("s_ros" + std::to_string(n) + "_" + tag)).string(), n_steps,
                                              opt.seed, n, factory, used));
      std::printf(" | %d sims %.0f/s", n, ros[k].rounds.back().rate());
    }
    std::printf(" | load %s\n", loadAverage().c_str());
    std::fflush(stdout);
  }
  const double one = ros.front().rate();
  std::printf(
      "\n== PPO training through N lockstep sims (one learner thread, every command out before any reply is "
      "awaited); medians of %d rounds, load average now %s\n",
      opt.rounds, loadAverage().c_str());
  std::printf("in-process training: 1 env %.0f steps/s, 2 envs on 2 threads %.0f steps/s\n", local1.rate(),
              local2.rate());
  std::printf(
      "| sims | steps/s | vs %d sim(s) | per sim vs %d sim(s) (target >= 0.8 until the in-process rate) | vs "
      "in-process 1 env | learner CPU us/step | sims CPU us/step |\n",
      opt.scaling.front(), opt.scaling.front());
  std::printf("|---|---|---|---|---|---|---|\n");
  for (size_t k = 0; k < opt.scaling.size(); ++k)
  {
    const int n = opt.scaling[k];
    const Series& s = ros[k];
    double cpu = 0.0, peer = 0.0;
    long total = 0;
    for (const Sample& x : s.rounds)
    {
      cpu += x.cpu_s;
      peer += x.peer_cpu_s;
      total += x.steps;
    }
    const double per = static_cast<double>(opt.scaling.front()) * s.rate() / (static_cast<double>(n) * one);
    std::printf("| %d | %.0f | %.2fx | %.2f | %.3f | %.1f | %.1f |\n", n, s.rate(), s.rate() / one, per,
                s.rate() / local1.rate(), 1e6 * cpu / static_cast<double>(total),
                1e6 * peer / static_cast<double>(total));
  }
  std::fflush(stdout);
  return 0;
}

int run(const Options& opt, const fs::path& tmp)
{
  const long per_round = opt.steps / opt.rounds;
  std::printf("ros_lockstep: %ld steps per measurement in %d rounds of %ld, seed %llu, %u cores, load average %s\n",
              per_round * opt.rounds, opt.rounds, per_round, static_cast<unsigned long long>(opt.seed),
              std::thread::hardware_concurrency(), loadAverage().c_str());
  std::printf("model: %s\nsim: %s\n", opt.model.c_str(), opt.sim_bin.c_str());
  if (per_round % 2048 != 0)
    std::printf(
        "note: %ld steps per round is not a multiple of PPO's 2048-step rollout: the tail of each training "
        "round runs without an update\n",
        per_round);

  // The master first (children and ros::init read ROS_MASTER_URI from the environment).
  std::unique_ptr<Child> master;
  if (!opt.existing_master)
  {
    const int port = opt.master_port > 0 ? opt.master_port : freePort();
    const std::string uri = "http://127.0.0.1:" + std::to_string(port);
    ::setenv("ROS_MASTER_URI", uri.c_str(), 1);
    ::setenv("ROS_IP", "127.0.0.1", 1);  // every TCPROS connection on loopback
    ::unsetenv("ROS_HOSTNAME");          // which would win over ROS_IP
    ::setenv("ROS_LOG_DIR", tmp.c_str(), 1);
    master = std::make_unique<Child>(
        "rosmaster", std::vector<std::string>{findOnPath("rosmaster"), "--core", "-p", std::to_string(port), "-w", "3"},
        (tmp / "rosmaster.log").string());
    std::printf("master: private, %s (rosmaster --core)\n", uri.c_str());
  }
  else
  {
    const char* uri = std::getenv("ROS_MASTER_URI");
    std::printf("master: existing, %s\n", uri ? uri : "(ROS_MASTER_URI unset: http://localhost:11311)");
  }
  std::fflush(stdout);

  int argc = 1;
  char name[] = "ros_lockstep";
  char* argv[] = {name, nullptr};
  ros::init(argc, argv, "ros_lockstep", ros::init_options::NoRosout);
  const auto t0 = Clock::now();
  while (!ros::master::check())
  {
    if (master && master->exited())
      throw snake_rl::Error(master->describeExit() + " (see " + (tmp / "rosmaster.log").string() + ")");
    if (secondsSince(t0) > kStartTimeout)
      throw snake_rl::Error("no master at " + ros::master::getURI());
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ros::NodeHandle keep_alive;  // the node stays up between the measurements

  // The echo node and two sims, started together so their start-up overlaps; idle, they cost nothing.
  const std::string self = selfExecutable();
  Child echo("echo node", {self, "--echo", "__name:=ros_lockstep_echo"}, (tmp / "echo.log").string());
  std::vector<std::unique_ptr<Child>> sims;
  const int num_sims = opt.scaling.empty() ? 2 : *std::max_element(opt.scaling.begin(), opt.scaling.end());
  for (int i = 0; i < num_sims; ++i)
  {
    const std::string ns = "/bench_" + std::to_string(i);
    sims.push_back(std::make_unique<Child>("swimmer_sim " + ns,
                                           std::vector<std::string>{opt.sim_bin, "__ns:=" + ns, "__name:=swimmer_sim",
                                                                    "_model:=" + opt.model, "_mode:=lockstep"},
                                           (tmp / ("sim_bench_" + std::to_string(i) + ".log")).string()));
  }
  // From here on, an error also says which child process has ended (a sim that died explains a lost env).
  try
  {
    std::vector<Child*> sim0 = {sims[0].get()};
    std::vector<Child*> sim01 = {sims[0].get(), sims[1].get()};
    auto env_options = [&](Child* sim)
    {
      RosSwimmerEnvOptions o;
      o.connect_timeout = kStartTimeout;
      o.reconnect_timeout = 5.0;  // a benchmark does not wait for a respawn that never comes
      o.should_abort = [sim, &master] { return (sim && sim->exited()) || (master && master->exited()); };
      return o;
    };
    auto ros_env = [&](int i)
    { return std::make_unique<RosSwimmerEnv>("/bench_" + std::to_string(i), env_options(sims[i].get())); };
    auto ros_factory = [&](const train::RunConfig&, int i) -> snake_rl::env::EnvPtr { return ros_env(i); };
    if (!opt.scaling.empty())
      return runScaling(opt, tmp, sims, ros_factory);

    // The actions: uniform in the swimmer's box, drawn once.
    int nu = 0;
    std::vector<Eigen::VectorXd> actions;
    {
      snake_rl::env::Swimmer probe(opt.model);
      const snake_rl::env::Space& space = probe.actionSpace();
      nu = static_cast<int>(space.dim());
      snake_rl::Rng rng(opt.seed);
      actions.assign(kActionTable, Eigen::VectorXd(nu));
      for (Eigen::VectorXd& a : actions)
        for (Eigen::Index i = 0; i < a.size(); ++i)
          a[i] = snake_rl::uniform(rng, space.low[i], space.high[i]);
    }

    // The in-process pair, up for the whole run (idle, its spinner thread wakes 10 times a second). The sim's
    // subscriber, publishers and services live on sim_queue, which only the spinner's thread serves; the env
    // serves its own queue on the thread that steps it. Destroyed in reverse order: env, spinner, sim, queue.
    const std::string ip_ns = "/bench_ip";
    ros::param::set(ip_ns + "/swimmer_sim/model", opt.model);
    ros::param::set(ip_ns + "/swimmer_sim/mode", std::string("lockstep"));
    ros::CallbackQueue sim_queue;
    ros::NodeHandle sim_nh(ip_ns);
    sim_nh.setCallbackQueue(&sim_queue);
    ros::NodeHandle sim_pnh(ip_ns + "/swimmer_sim");
    sim_pnh.setCallbackQueue(&sim_queue);
    snake_rl::bridge::SwimmerSim ip_sim(sim_nh, sim_pnh);
    ros::AsyncSpinner ip_spinner(1, &sim_queue);
    ip_spinner.start();
    RosSwimmerEnv ip_env(ip_ns, env_options(nullptr));

    PingPong ping(nu, echo);
    std::printf("started: echo node, swimmer_sim /bench_0 and /bench_1, the in-process pair %s\n", ip_ns.c_str());
    std::fflush(stdout);

    Series rtt, step, lock1, lock2, inproc, train_local1, train_ros1, train_ros2, train_local2;
    std::vector<double> r_lock, r_lock_p50, r_two, r_inproc, r_train1, r_train2, r_train2_local;
    const auto steps = static_cast<uint64_t>(per_round);
    for (int r = 0; r < opt.rounds; ++r)
    {
      const std::string tag = std::to_string(r);
      rtt.rounds.push_back(ping.measure(per_round));
      step.rounds.push_back(measureEnvStep(per_round, opt.model, actions, opt.seed));
      {
        const std::unique_ptr<RosSwimmerEnv> a = ros_env(0);
        const std::unique_ptr<RosSwimmerEnv> b = ros_env(1);
        lock1.rounds.push_back(measureLockstep({a.get()}, sim0, per_round, actions, opt.seed));
        lock2.rounds.push_back(measureLockstep({a.get(), b.get()}, sim01, per_round, actions, opt.seed));
      }
      inproc.rounds.push_back(measureLockstep({&ip_env}, {}, per_round, actions, opt.seed));
      train_local1.rounds.push_back(measureTraining((tmp / ("local1_" + tag)).string(), steps, opt.seed, 1, {}, {}));
      train_ros1.rounds.push_back(
          measureTraining((tmp / ("ros1_" + tag)).string(), steps, opt.seed, 1, ros_factory, sim0));
      train_ros2.rounds.push_back(
          measureTraining((tmp / ("ros2_" + tag)).string(), steps, opt.seed, 2, ros_factory, sim01));
      train_local2.rounds.push_back(measureTraining((tmp / ("local2_" + tag)).string(), steps, opt.seed, 2, {}, {}));

      const double rtt50 = rtt.rounds.back().p50();
      const double step50 = step.rounds.back().p50();
      const double limit = 1e6 / (rtt50 + step50);
      const Sample& l1 = lock1.rounds.back();
      r_lock.push_back(l1.rate() / limit);
      r_lock_p50.push_back((rtt50 + step50) / l1.p50());
      r_two.push_back(lock2.rounds.back().rate() / l1.rate());
      r_inproc.push_back(inproc.rounds.back().rate() / l1.rate());
      r_train1.push_back(train_ros1.rounds.back().rate() / train_local1.rounds.back().rate());
      r_train2.push_back(train_ros2.rounds.back().rate() / train_ros1.rounds.back().rate());
      r_train2_local.push_back(train_ros2.rounds.back().rate() / train_local2.rounds.back().rate());
      std::printf(
          "round %d/%d: round trip p50 %.1f us, env step p50 %.1f us, limit %.0f/s | lockstep %.0f/s (p50 %.1f us, "
          "%.3f of limit) | 2 sims %.0f/s | in-process pair %.0f/s (p50 %.1f us) | training: in-process %.0f/s, "
          "1 sim %.0f/s, 2 sims %.0f/s, in-process 2 envs %.0f/s | load %s\n",
          r + 1, opt.rounds, rtt50, step50, limit, l1.rate(), l1.p50(), r_lock.back(), lock2.rounds.back().rate(),
          inproc.rounds.back().rate(), inproc.rounds.back().p50(), train_local1.rounds.back().rate(),
          train_ros1.rounds.back().rate(), train_ros2.rounds.back().rate(), train_local2.rounds.back().rate(),
          loadAverage().c_str());
      std::fflush(stdout);
    }

    // ---- the figures: rates and ratios are medians over the rounds, latencies pooled over them ----
    std::printf("\n== 1. transport limit\n");
    printSeries("round_trip", rtt);
    printSeries("env_step", step);
    const double rtt_us = rtt.p(0.5);
    const double step_us = step.p(0.5);
    const double limit = 1e6 / (rtt_us + step_us);
    std::printf("limit_steps_per_s: %.0f (1 / (round trip p50 + env step p50), pooled)\n", limit);
    std::printf("\n== 2. lockstep: RosSwimmerEnv -> swimmer_sim process /bench_0\n");
    printSeries("lockstep", lock1);
    std::printf("lockstep_ratio_to_limit: %.3f (median of the rounds' ratios; target >= 0.8)\n", median(r_lock));
    std::printf("lockstep_p50_ratio: %.3f ((round trip p50 + env step p50) / lockstep p50, median of the rounds)\n",
                median(r_lock_p50));
    // CPU time hardly depends on the load: what a lockstep step costs both processes against what the limit's
    // parts cost (ping-pong on both sides plus the physics).
    const double limit_cpu = rtt.totalCpuPerStepUs() + step.totalCpuPerStepUs();
    std::printf(
        "lockstep_cpu_ratio: %.3f ((round trip %.1f + env step %.1f us CPU) / lockstep %.1f us CPU, both "
        "processes)\n",
        limit_cpu / lock1.totalCpuPerStepUs(), rtt.totalCpuPerStepUs(), step.totalCpuPerStepUs(),
        lock1.totalCpuPerStepUs());
    std::printf("\n== 2b. lockstep: two RosSwimmerEnvs on two threads -> /bench_0, /bench_1\n");
    printSeries("lockstep_2sims", lock2);
    std::printf("lockstep_2sims_ratio_to_1sim: %.3f\n", median(r_two));
    std::printf("\n== 3. in-process pairing: SwimmerSim object (own queue, AsyncSpinner) + RosSwimmerEnv, no TCP\n");
    printSeries("inprocess", inproc);
    std::printf("inprocess_ratio_to_tcp_lockstep: %.3f\n", median(r_inproc));
    std::printf(
        "\n== 4. PPO training (swimmer, eval_every 0, default config but num_envs/threads), %ld steps a round\n",
        per_round);
    printSeries("train_inprocess_1env", train_local1);
    printSeries("train_ros_1sim", train_ros1);
    printSeries("train_ros_2sims", train_ros2);
    printSeries("train_inprocess_2envs", train_local2);
    std::printf("train_ros_1sim_ratio_to_inprocess: %.3f\n", median(r_train1));
    std::printf("train_ros_2sims_ratio_to_1sim: %.3f\n", median(r_train2));
    std::printf("train_ros_2sims_ratio_to_inprocess_2envs: %.3f\n", median(r_train2_local));

    std::printf("\n== summary (rates and ratios: medians of %d rounds; latencies pooled; load average now %s)\n",
                opt.rounds, loadAverage().c_str());
    row("measurement", "steps/s", "p50 us", "p99 us", "ratio");
    std::printf("|%s|%s|%s|%s|%s|\n", std::string(46, '-').c_str(), std::string(11, '-').c_str(),
                std::string(10, '-').c_str(), std::string(10, '-').c_str(), std::string(34, '-').c_str());
    row("round trip, Float64MultiArray of nu doubles", fmt("%.0f", rtt.rate()), fmt("%.1f", rtt_us),
        fmt("%.1f", rtt.p(0.99)), "");
    row("env::Swimmer step, in-process", fmt("%.0f", step.rate()), fmt("%.1f", step_us), fmt("%.1f", step.p(0.99)), "");
    row("limit 1 / (round trip p50 + env step p50)", fmt("%.0f", limit), fmt("%.1f", rtt_us + step_us), "", "");
    row("lockstep, 1 sim process", fmt("%.0f", lock1.rate()), fmt("%.1f", lock1.p(0.5)), fmt("%.1f", lock1.p(0.99)),
        fmt("%.3f of limit (target >= 0.8)", median(r_lock)));
    row("lockstep, 2 sims, 2 threads (total)", fmt("%.0f", lock2.rate()), fmt("%.1f", lock2.p(0.5)),
        fmt("%.1f", lock2.p(0.99)), fmt("%.2fx 1 sim", median(r_two)));
    row("in-process pairing (SwimmerSim object)", fmt("%.0f", inproc.rate()), fmt("%.1f", inproc.p(0.5)),
        fmt("%.1f", inproc.p(0.99)), fmt("%.2fx TCP lockstep", median(r_inproc)));
    row("PPO training, in-process, 1 env", fmt("%.0f", train_local1.rate()), "", "", "");
    row("PPO training, 1 sim", fmt("%.0f", train_ros1.rate()), "", "", fmt("%.3f of in-process", median(r_train1)));
    row("PPO training, 2 sims, 2 threads", fmt("%.0f", train_ros2.rate()), "", "",
        fmt("%.2fx 1 sim", median(r_train2)));
    row("PPO training, in-process, 2 envs, 2 threads", fmt("%.0f", train_local2.rate()), "", "",
        fmt("2 sims: %.3f of it", median(r_train2_local)));
    std::fflush(stdout);

    ip_spinner.stop();
    return 0;
  }
  catch (const std::exception& e)
  {
    std::string why = e.what();
    std::vector<Child*> children = {master.get(), &echo};
    for (const auto& sim : sims)
      children.push_back(sim.get());
    for (Child* c : children)
      if (c && c->exited())
        why += "; " + c->describeExit();
    throw snake_rl::Error(why);
  }
}
}  // namespace

int main(int argc, char** argv)
{
  if (argc > 1 && std::string(argv[1]) == "--echo")
    return runEcho(argc, argv);

  Options opt;
  bool quick = false;
  for (int i = 1; i < argc; ++i)
  {
    const std::string flag = argv[i];
    if (flag == "--quick")
    {
      quick = true;
      continue;
    }
    if (flag == "--existing-master")
    {
      opt.existing_master = true;
      continue;
    }
    if (flag == "--keep-logs")
    {
      opt.keep_logs = true;
      continue;
    }
    if (i + 1 >= argc)
      return usage(("missing value after " + flag).c_str());
    const std::string value = argv[++i];
    if (flag == "--steps")
    {
      opt.steps = std::atol(value.c_str());
      opt.steps_given = true;
    }
    else if (flag == "--rounds")
    {
      opt.rounds = std::atoi(value.c_str());
      opt.rounds_given = true;
    }
    else if (flag == "--seed")
      opt.seed = std::strtoull(value.c_str(), nullptr, 10);
    else if (flag == "--master-port")
      opt.master_port = std::atoi(value.c_str());
    else if (flag == "--sim")
      opt.sim_bin = value;
    else if (flag == "--model")
      opt.model = value;
    else if (flag == "--scaling")
    {
      std::stringstream list(value);
      std::string item;
      while (std::getline(list, item, ','))
      {
        const int n = std::atoi(item.c_str());
        if (n < 1 || n > 64)
          return usage("--scaling takes sim counts in [1, 64], e.g. 1,2,4,8,16");
        opt.scaling.push_back(n);
      }
      if (opt.scaling.empty())
        return usage("--scaling needs at least one sim count");
    }
    else
      return usage(("unknown option " + flag).c_str());
  }
  if (quick && !opt.steps_given)
    opt.steps = 4096;
  if (quick && !opt.rounds_given)
    opt.rounds = 2;
  if (opt.rounds <= 0 || opt.steps < opt.rounds)
    return usage("--rounds must be positive and --steps at least --rounds");
  if (opt.master_port < 0 || opt.master_port > 65535 || (opt.existing_master && opt.master_port > 0))
    return usage("--master-port must be a port, and not with --existing-master");

  const fs::path tmp = fs::temp_directory_path() / ("snake_rl_ros_lockstep." + std::to_string(::getpid()));
  int status = 0;
  try
  {
    if (opt.sim_bin.empty())
      opt.sim_bin = (fs::path(selfExecutable()).parent_path() / "swimmer_sim").string();
    if (::access(opt.sim_bin.c_str(), X_OK) != 0)
      throw snake_rl::ConfigError("no swimmer_sim executable at " + opt.sim_bin +
                                  " (build the target swimmer_sim, or pass --sim PATH)");
    if (opt.model.empty())
      opt.model = defaultModel();
    opt.model = fs::absolute(opt.model).string();
    if (!fs::exists(opt.model))
      throw snake_rl::ConfigError("no model at " + opt.model + " (pass --model URDF)");
    fs::remove_all(tmp);
    fs::create_directories(tmp);
    status = run(opt, tmp);
  }
  catch (const std::exception& e)
  {
    std::fprintf(stderr, "ros_lockstep: %s\n", e.what());
    if (fs::exists(tmp))
      std::fprintf(stderr, "(logs of the master, echo node and sims: %s)\n", tmp.c_str());
    status = 1;
  }
  if (ros::isStarted())
    ros::shutdown();
  if (status == 0 && !opt.keep_logs)
  {
    std::error_code ignored;
    fs::remove_all(tmp, ignored);
  }
  else if (status == 0)
  {
    std::printf("logs: %s\n", tmp.c_str());
  }
  return status;
}
