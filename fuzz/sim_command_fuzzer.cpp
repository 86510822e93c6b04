// libFuzzer target: the sim core's checks of commands and service arguments (include/snake_rl/sim/
// swimmer_sim_core.h), as the swimmer_sim node's topics and services reach them. The bytes are a sequence of
// operations on a SwimmerSimCore built from urdf/swimmer3.urdf (one per setup, reused: coreFor): step and
// holdCommand with an effort vector of fuzzed length and values (NaN, Inf, huge, tiny, any bit pattern), stepHeld
// at a fuzzed wall time, reset with or without a seed, set_fluid, pause, save_state, and load_state of a saved
// state, of a patched or truncated one, or of raw bytes. Refusals are snake_rl::Errors (InvalidArgument,
// SerializationError) or rejected and ignored outcomes; after every operation the published state must be finite,
// the episode step count non-negative and the clock must not have gone back.
//
// Layout: byte 0 picks the setup (task, mode, episode length: `setup`); then one operation per opcode byte, each
// followed by its arguments (see `run`). Missing bytes read as 0, so every input is a valid program.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "fuzz_util.h"
#include "snake_rl/sim/swimmer_sim_core.h"

#ifndef SNAKE_RL_SOURCE_DIR
#error "SNAKE_RL_SOURCE_DIR must name the package directory (scripts/run_fuzzers.sh sets it)"
#endif

namespace
{
using namespace snake_rl;

constexpr int kMaxOps = 48;  // bounds the time of one input: a step op takes at most 7 control periods

class Input
{
public:
  Input(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  bool done() const { return pos_ >= size_; }
  uint8_t u8() { return pos_ < size_ ? data_[pos_++] : 0; }
  uint16_t u16()
  {
    const uint8_t lo = u8();
    return static_cast<uint16_t>(lo | (u8() << 8));
  }
  uint64_t u64()
  {
    uint64_t v = 0;
    for (int i = 0; i < 8; ++i)
      v |= static_cast<uint64_t>(u8()) << (8 * i);
    return v;
  }
  /// A raw bit pattern one time in four, else a value from the edges of the domain.
  double value()
  {
    static const double kSpecial[] = {0.0,
                                      -0.0,
                                      1.0,
                                      -1.0,
                                      0.5,
                                      -0.75,
                                      1.0000000000000002,
                                      -2.0,
                                      100.0,
                                      1e10,
                                      1e154,
                                      1e155,
                                      1e300,
                                      std::numeric_limits<double>::max(),
                                      -std::numeric_limits<double>::max(),
                                      std::numeric_limits<double>::min(),
                                      std::numeric_limits<double>::denorm_min(),
                                      std::numeric_limits<double>::infinity(),
                                      -std::numeric_limits<double>::infinity(),
                                      std::numeric_limits<double>::quiet_NaN(),
                                      -std::numeric_limits<double>::quiet_NaN(),
                                      std::numeric_limits<double>::signaling_NaN()};
    const uint8_t sel = u8();
    if (sel % 4 == 0)
    {
      const uint64_t bits = u64();
      double x;
      std::memcpy(&x, &bits, sizeof(x));
      return x;
    }
    return kSpecial[(sel / 4) % (sizeof(kSpecial) / sizeof(kSpecial[0]))];
  }
  std::vector<double> command()
  {
    std::vector<double> c(u8() % 8);  // swimmer3 has 2 motors
    for (double& x : c)
      x = value();
    return c;
  }
  std::string bytes(size_t n)
  {
    n = std::min(n, size_ - std::min(pos_, size_));
    std::string s(reinterpret_cast<const char*>(data_ + pos_), n);
    pos_ += n;
    return s;
  }

private:
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
};

sim::SimConfig setup(uint8_t b)
{
  sim::SimConfig c;
  c.model = std::string(SNAKE_RL_SOURCE_DIR) + "/urdf/swimmer3.urdf";
  static const char* const kTasks[] = {"forward", "velocity", "goal", "forward"};
  c.swimmer.task = kTasks[b & 3];
  if ((b & 3) == 3)
    c.swimmer.heading_observation = "sincos";
  c.mode = (b & 4) ? sim::SimMode::Realtime : sim::SimMode::Lockstep;
  static const int kEpisodeSteps[] = {1000, 0, 3, 20};
  c.swimmer.max_episode_steps = kEpisodeSteps[(b >> 3) & 3];
  if (b & 32)
    c.swimmer.goal_count = 1;
  return c;
}

/// The core of setup `b`, as it was built. Building one takes ~50 ms here (MuJoCo's compiler), so each setup's core
/// is built once and put back into its initial state for every input: the physics, step count, RNG and task by
/// loading the state saved after construction, then the fluid, pause and held command. What stays behind (the
/// counters, the episode number, the clock) changes no behaviour, only numbers in messages and stamps.
sim::SwimmerSimCore& coreFor(uint8_t b)
{
  struct Fixture
  {
    std::unique_ptr<sim::SwimmerSimCore> core;
    std::string initial_state;
  };
  static std::map<uint8_t, Fixture> fixtures;
  const uint8_t key = b & 63;
  Fixture& f = fixtures[key];
  if (!f.core)
  {
    f.core = std::make_unique<sim::SwimmerSimCore>(setup(key));
    f.initial_state = f.core->saveState();
    return *f.core;
  }
  sim::SwimmerSimCore& core = *f.core;
  core.loadState(f.initial_state);
  const env::SwimmerParams defaults = setup(key).swimmer;
  core.setFluid(defaults.viscosity, defaults.density);
  core.setPaused(false);
  // A command held since -inf is never fresh: stepHeld applies zero effort at any wall time, as before any command.
  core.holdCommand(std::vector<double>(core.actionDim(), 0.0), -std::numeric_limits<double>::infinity());
  return core;
}

bool finite(const Eigen::VectorXd& v)
{
  return v.allFinite();
}

void checkState(const sim::SwimmerSimCore& core, uint64_t& last_stamp, int op)
{
  const sim::SimState s = core.state();
  const std::string where = "after operation " + std::to_string(op) + ": ";
  if (!finite(s.observation) || !finite(s.joint_position) || !finite(s.joint_velocity) || !finite(s.joint_effort) ||
      !s.base_pose.allFinite() || !s.base_velocity.allFinite())
    fuzz::violated(where + "the published state is not finite");
  if (s.episode_step < 0)
    fuzz::violated(where + "episode step " + std::to_string(s.episode_step));
  if (s.stamp_ns < last_stamp)
    fuzz::violated(where + "the clock went back from " + std::to_string(last_stamp) + " to " +
                   std::to_string(s.stamp_ns) + " ns");
  last_stamp = s.stamp_ns;
}

void run(Input& in)
{
  sim::SwimmerSimCore& core = coreFor(in.u8());
  std::string saved = core.saveState();
  uint64_t last_stamp = core.stampNs();
  for (int op = 0; op < kMaxOps && !in.done(); ++op)
  {
    try
    {
      switch (in.u8() % 12)
      {
        case 0:  // ~step service and the command topic (lockstep)
        {
          const std::vector<double> command = in.command();
          const uint8_t b = in.u8();
          // Small step counts, or just beyond the per-call cap (10000 real steps would take seconds here).
          const unsigned steps = b < 0xF8 ? (b & 7) : sim::SwimmerSimCore::kMaxStepsPerCall + (b - 0xF7);
          core.step(command, steps, (b & 8) != 0);
          break;
        }
        case 1:  // the command topic (realtime)
        {
          const std::vector<double> command = in.command();
          core.holdCommand(command, in.value());
          break;
        }
        case 2:  // the realtime timer
        {
          bool timed_out = false;
          core.stepHeld(in.value(), &timed_out);
          break;
        }
        case 3:  // ~reset
        {
          const bool seeded = in.u8() & 1;
          core.reset(seeded ? std::optional<uint64_t>(in.u64()) : std::nullopt);
          break;
        }
        case 4:  // ~set_fluid
        {
          const double viscosity = in.value();
          core.setFluid(viscosity, in.value());
          break;
        }
        case 5:  // ~save_state
          saved = core.saveState();
          break;
        case 6:  // ~load_state of what was saved
          core.loadState(saved);
          break;
        case 7:  // ~load_state of a saved state with some bytes overwritten (or appended)
        {
          std::string patched = saved;
          const size_t at = in.u16() % (patched.size() + 1);
          const std::string bytes = in.bytes(in.u8() % 17);
          patched.replace(at, std::min(bytes.size(), patched.size() - at), bytes);
          core.loadState(patched);
          break;
        }
        case 8:  // ~load_state of a truncated saved state
          core.loadState(saved.substr(0, in.u16() % (saved.size() + 1)));
          break;
        case 9:  // ~load_state of raw bytes
          core.loadState(in.bytes(in.u16() % 1024));
          break;
        case 10:  // ~pause
          core.setPaused(in.u8() & 1);
          break;
        default:  // a command check alone, and what the node publishes
        {
          core.checkCommand(in.command());
          (void)core.headFrame();
          break;
        }
      }
    }
    catch (const Error&)
    {
    }
    checkState(core, last_stamp, op);
  }
}
}  // namespace

// libFuzzer's entry point, named by libFuzzer.
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)  // NOLINT(readability-identifier-naming)
{
  Input in(data, size);
  run(in);
  return 0;
}
