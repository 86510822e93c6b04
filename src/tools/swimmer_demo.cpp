// swimmer_demo: drives a URDF snake with a travelling-wave gait a_i = A sin(2 pi f t - i phi) and prints how
// far and how fast it swam, its return and the simulation speed. A quick check that a model swims, no ROS.
//
// Default model: the package's urdf/swimmer3.urdf, found (in this order) under $SNAKE_RL_SOURCE_DIR, under
// the snake_rl entries of $ROS_PACKAGE_PATH, or by walking up from the executable's own directory (which
// finds the source tree from a build directory inside it, and share/snake_rl from an install prefix).
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/env/swimmer.h"

namespace
{
constexpr int kBadArgs = 2;
constexpr const char* kUsage =
    "usage: swimmer_demo [--model PATH|NAME] [--steps N] [--amplitude A] [--frequency HZ] [--phase-lag RAD]\n"
    "                    [--seed S]\n"
    "  --model      URDF file, or the name of a shipped model (swimmer3, snake5, snake6); default swimmer3\n"
    "  --steps      env steps (control period 0.04 s), default 1000\n"
    "  --amplitude  A of a_i = A sin(2 pi f t - i phi), default 1 (ctrl is clamped to [-1, 1])\n"
    "  --frequency  f in Hz, default 0.5\n"
    "  --phase-lag  phi in rad between neighbouring joints (head to tail), default 1\n"
    "  --seed       reset seed, default 0\n";

struct Options
{
  std::string model = "swimmer3";
  int steps = 1000;
  double amplitude = 1.0;
  double frequency = 0.5;
  double phase_lag = 1.0;
  uint64_t seed = 0;
};

struct BadArgs
{
  std::string message;
};

bool isFile(const std::string& path)
{
  return std::ifstream(path).good();
}

std::string dirName(const std::string& path)
{
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
}

/// Candidate package roots, most explicit first.
std::vector<std::string> packageRoots()
{
  std::vector<std::string> roots;
  if (const char* dir = std::getenv("SNAKE_RL_SOURCE_DIR"))
    roots.emplace_back(dir);
  if (const char* rpp = std::getenv("ROS_PACKAGE_PATH"))
  {
    std::stringstream entries(rpp);
    for (std::string entry; std::getline(entries, entry, ':');)
      if (!entry.empty())
      {
        roots.push_back(entry + "/snake_rl");
        roots.push_back(entry);  // the entry may be the package itself
      }
  }
  char exe[4096];
  const ssize_t n = ::readlink("/proc/self/exe", exe, sizeof(exe) - 1);
  if (n > 0)
  {
    exe[n] = '\0';
    for (std::string dir = dirName(exe); dir != "/" && dir != "."; dir = dirName(dir))
    {
      roots.push_back(dir);                      // a build directory inside the source tree
      roots.push_back(dir + "/share/snake_rl");  // an install prefix
      roots.push_back(dir + "/src/snake_rl");    // a catkin workspace's devel space
    }
  }
  return roots;
}

std::string resolveModel(const std::string& model)
{
  if (isFile(model))
    return model;
  if (model.find('/') != std::string::npos)
    throw BadArgs{"model file '" + model + "' does not exist"};
  const std::string name = model.size() > 5 && model.substr(model.size() - 5) == ".urdf" ? model : model + ".urdf";
  for (const std::string& root : packageRoots())
    if (isFile(root + "/urdf/" + name) && isFile(root + "/urdf/swimmer3.urdf"))
      return root + "/urdf/" + name;
  throw BadArgs{"cannot find model '" + model +
                "' (not a file, and no snake_rl/urdf/ found via $SNAKE_RL_SOURCE_DIR, $ROS_PACKAGE_PATH or the "
                "executable's location); pass --model PATH"};
}

double parseDouble(const std::string& flag, const std::string& text)
{
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(v))
    throw BadArgs{flag + " needs a finite number, got '" + text + "'"};
  return v;
}

long long parseInt(const std::string& flag, const std::string& text, long long min)
{
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || v < min)
    throw BadArgs{flag + " needs an integer >= " + std::to_string(min) + ", got '" + text + "'"};
  return v;
}

Options parseArgs(int argc, char** argv)
{
  Options o;
  for (int i = 1; i < argc; ++i)
  {
    const std::string flag = argv[i];
    if (flag == "-h" || flag == "--help")
    {
      std::cout << kUsage;
      std::exit(0);
    }
    if (i + 1 >= argc)
      throw BadArgs{flag.rfind("--", 0) == 0 ? flag + " needs a value" : "unexpected argument '" + flag + "'"};
    const std::string value = argv[++i];
    if (flag == "--model")
      o.model = value;
    else if (flag == "--steps")
      o.steps = static_cast<int>(parseInt(flag, value, 1));
    else if (flag == "--amplitude")
      o.amplitude = parseDouble(flag, value);
    else if (flag == "--frequency")
      o.frequency = parseDouble(flag, value);
    else if (flag == "--phase-lag")
      o.phase_lag = parseDouble(flag, value);
    else if (flag == "--seed")
      o.seed = static_cast<uint64_t>(parseInt(flag, value, 0));
    else
      throw BadArgs{"unknown option '" + flag + "'"};
  }
  if (o.steps > 100000000)
    throw BadArgs{"--steps must be at most 100000000"};
  return o;
}
}  // namespace

int main(int argc, char** argv)
{
  Options opt;
  std::string urdf;
  try
  {
    opt = parseArgs(argc, argv);
    urdf = resolveModel(opt.model);
  }
  catch (const BadArgs& e)
  {
    std::cerr << "swimmer_demo: " << e.message << "\n" << kUsage;
    return kBadArgs;
  }

  try
  {
    snake_rl::env::Swimmer env(urdf);
    const int nu = env.numJoints();
    env.reset(opt.seed);
    const Eigen::Vector3d start = env.basePose();
    Eigen::Vector3d last = start;
    double path = 0.0;
    double ret = 0.0;
    Eigen::VectorXd action(nu);
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < opt.steps; ++k)
    {
      const double t = k * env.controlPeriod();
      for (int i = 0; i < nu; ++i)
        action[i] = opt.amplitude * std::sin(2.0 * M_PI * opt.frequency * t - i * opt.phase_lag);
      const snake_rl::env::StepResult r = env.step(action);
      ret += r.reward;
      const Eigen::Vector3d pose = env.basePose();
      path += (pose.head<2>() - last.head<2>()).norm();
      last = pose;
      // The demo runs one long episode: it ignores the 1000-step truncation on purpose.
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double sim_time = opt.steps * env.controlPeriod();

    std::printf("model:        %s (%s: %d links, %d actuated joints)\n", urdf.c_str(), env.robot().name.c_str(),
                env.robot().numLinks(), nu);
    std::printf("gait:         a_i = %g sin(2 pi %g t - i %g), %d steps, %.2f s simulated\n", opt.amplitude,
                opt.frequency, opt.phase_lag, opt.steps, sim_time);
    std::printf("head x:       %+.3f m (start %+.3f, end %+.3f; y end %+.3f)\n", last.x() - start.x(), start.x(),
                last.x(), last.y());
    std::printf("path length:  %.3f m (head frame origin in the plane)\n", path);
    std::printf("mean speed:   %+.4f m/s along x\n", (last.x() - start.x()) / sim_time);
    std::printf("return:       %.3f (gym's reward summed over all steps)\n", ret);
    std::printf("divergences:  %d\n", env.divergences());
    std::printf("steps/s:      %.0f (%.0f physics steps/s)\n", opt.steps / wall,
                opt.steps * env.params().frame_skip / wall);
  }
  catch (const snake_rl::Error& e)
  {
    std::cerr << "swimmer_demo: " << e.what() << "\n";
    return 1;
  }
  catch (const std::exception& e)
  {
    std::cerr << "swimmer_demo: unexpected error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
