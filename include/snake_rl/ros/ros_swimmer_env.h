// RosSwimmerEnv: an env::Env that drives a swimmer_sim node (lockstep mode) over its topics, so the trainer,
// the agents and their checkpoints work unchanged against a simulator in another process. The client side of
// the lockstep protocol is documented in docs/ROS_API.md, section "ROS env (`~env: ros`)".
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/env/env.h"

namespace snake_rl::bridge
{
struct RosSwimmerEnvOptions
{
  std::string sim_node = "swimmer_sim";  // the sim node's name inside the namespace: <ns>/<sim_node>/get_info, ...
  double connect_timeout = 30.0;         // wall s the constructor waits for the sim; then SimUnavailable
  double step_timeout = 5.0;             // wall s without the step_info that answers a command: the sim is lost
  double reconnect_timeout = 0.0;        // wall s to wait for a lost sim to come back; 0: until should_abort
  /// Called with true when the env starts waiting for a missing sim (at construction only if the first probe
  /// fails; always when a sim is lost) and with false when that wait ends, also when it ends by should_abort,
  /// a timeout or an error. Runs on the thread that called the env.
  std::function<void(bool waiting)> on_wait_for_sim;
  /// Checked about every 0.1 s while the env waits for a missing (or paused) sim, and once before the first probe
  /// of each wait; true makes the blocked call throw SimUnavailable. Runs on the thread that called the env.
  std::function<bool()> should_abort;
};

/// What the sim's ~get_info said at connection time; a respawned sim must say the same (dims, names).
struct SimDescription
{
  std::vector<std::string> joint_names;  // (nu) URDF order = command order
  Eigen::VectorXd lower_limits;          // (nu) rad
  Eigen::VectorXd upper_limits;          // (nu) rad
  std::string model;                     // the sim's URDF path
  double control_period = 0.0;           // s, timestep * frame_skip
  double timestep = 0.0;                 // s
  int frame_skip = 0;
  int max_episode_steps = 0;  // the sim's ~max_episode_steps: the env's time limit; 0: none
  double viscosity = 0.0;
  double density = 0.0;
  std::string task;  // the sim's task (env/task.h): forward, velocity or goal
};

/// Episodes and spaces. Observation: the sim's task's (env/task.h; the forward task's 2 nu + 4), box of +-inf; action:
/// nu normalized efforts, box
/// [-1, 1]^nu: exactly env::Swimmer's spaces, so agents and checkpoints move between the in-process env and this
/// one. step() sends the action as it is (no clipping; the sim's motors clamp it, the reward charges it as sent,
/// as in-process). Same seed and actions give bit-identical observations and rewards to env::Swimmer built
/// with the sim's params: the sim runs the same core code, and the doubles travel unrounded.
///
/// Time limit: the sim's own ~max_episode_steps truncation is the env's time limit (do not wrap this env in a
/// TimeLimit). At the end of an episode the sim starts the next one by itself (`reset: true` in step_info):
/// step() then returns the episode's final observation, and the next reset() without a seed returns the new
/// episode's first observation with no round trip; the sim drew it from the same RNG stream the in-process
/// env's reset() would. reset(seed) always calls ~reset, so a seeded run is reproducible. Stepping on without a
/// reset() continues in the sim's new episode (gym leaves this undefined).
///
/// A sim that is lost (no step_info within step_timeout, or its command subscriber disconnects: a crash) does
/// not hang the caller: step() calls on_wait_for_sim(true), waits (checking should_abort) until a sim of that
/// namespace answers ~get_info again (roslaunch respawns it), re-creates the publisher, subscriber and service
/// clients, calls on_wait_for_sim(false), resets it (RNG stream continued) and returns a StepResult with
/// `interrupted = true`, the new episode's initial observation, reward 0 and neither terminated nor truncated;
/// a reset() without a seed right after it returns that same state with no round trip.
/// reset() and loadState() wait the same way and then do their job. The old connections are torn down first,
/// so nothing the lost sim sent can be taken for a reply. A sim that is merely slower than step_timeout counts
/// as lost too (its late reply is ignored): choose step_timeout well above the worst step latency. Known limit:
/// roscpp's service calls have no timeout, so a sim that is frozen rather than dead (SIGSTOP, a deadlock) holds
/// the ~get_info probe (or a ~reset call) until it moves again or dies, and should_abort is not checked meanwhile.
///
/// A paused sim (~set_paused) refuses commands; step() then waits like for a missing sim (on_wait_for_sim,
/// should_abort), offering the command again every 0.1 s, and returns normally once the sim is resumed.
///
/// Errors: InvalidArgument for a bad action (wrong size, NaN, Inf, or so large that its control cost overflows;
/// nothing is sent) and for a command the sim rejects (its reason); SimUnavailable (an EnvUnavailable) when no
/// sim answers within connect_timeout or reconnect_timeout, when should_abort stops a wait, or when ROS shuts
/// down; ConfigError for a sim in realtime mode; ModelError for a sim whose dims do not fit SwimmerTask's layout
/// or change across a respawn. After any of them the env stays usable: the next call reconnects if needed (and,
/// if the episode was lost, step() reports it interrupted).
///
/// Checkpoints: saveState() stores the sim's physics state, step counter and RNG (via ~save_state) plus
/// whether a new episode is pending; loadState() puts them back (via ~load_state, on this env's sim, which may
/// be another process of the same model), so a resumed run continues bit-exactly. If the sim is gone (or has
/// no ~save_state) when saving, the state says so; after loading it the first step() is interrupted and starts
/// a fresh episode, exactly as the live env's next step would have been.
///
/// Threads: needs ros::init (the node may or may not spin; this env never uses the global callback queue or a
/// spinner). Each instance owns a NodeHandle with its own ros::CallbackQueue, which it serves itself inside its
/// calls, and roscpp's service calls block only the calling thread. So an instance may be used from any thread,
/// one thread at a time, and instances on different sims may step concurrently from different threads. One env
/// per sim: two envs on the same sim (or another node commanding it) break the lockstep pairing.
///
/// Throughput: a step is one publish and one step_info received (TCP_NODELAY both ways, no service call, no sleep,
/// no allocation); with beginStep/endStep the round trips of several sims overlap.
class RosSwimmerEnv : public env::Env
{
public:
  /// `sim_ns`: the sim's robot namespace ("swimmer", "swimmer_3", "/swimmer"), resolved in this node's namespace.
  /// Waits up to options.connect_timeout for `<ns>/<sim_node>/get_info`, reads the description, builds the
  /// spaces and connects the topics (the latched step_info gives the current state). Throws SimUnavailable,
  /// ConfigError, ModelError (see above) or InvalidArgument for bad options.
  explicit RosSwimmerEnv(const std::string& sim_ns, RosSwimmerEnvOptions options = RosSwimmerEnvOptions());
  ~RosSwimmerEnv() override;

  RosSwimmerEnv(const RosSwimmerEnv&) = delete;
  RosSwimmerEnv& operator=(const RosSwimmerEnv&) = delete;

  // ---- Env ----
  std::string name() const override;  // "RosSwimmer(/swimmer)"
  const env::Space& observationSpace() const override;
  const env::Space& actionSpace() const override;
  Eigen::VectorXd reset(std::optional<uint64_t> seed = std::nullopt) override;  // seed < 2^63
  env::StepResult step(const Eigen::VectorXd& action) override;
  /// Publishes the command and returns (always true); endStep() waits for its step_info. step() is the two in
  /// a row. The trainer begins every sim's step before it ends any, so N sims step concurrently from one thread.
  bool beginStep(const Eigen::VectorXd& action) override;
  env::StepResult endStep() override;
  void saveState(BinaryWriter& out) const override;
  /// SerializationError for foreign or corrupt data, or a state the sim refuses (another model).
  void loadState(BinaryReader& in) override;

  // ---- for owners and tests ----
  const std::string& simNamespace() const;  // resolved, "/swimmer"
  const SimDescription& description() const;
  /// Sims lost and recovered from so far (steps that returned interrupted).
  uint64_t interruptions() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;  // const methods (saveState) talk to the sim: the connection state lives here
};

}  // namespace snake_rl::bridge
