// RosSwimmerEnv: the lockstep client of swimmer_sim, with its own callback queue, loss detection and recovery.
#include <ros/callback_queue.h>
#include <ros/ros.h>

#include "snake_rl/GetInfo.h"
#include "snake_rl/LoadState.h"
#include "snake_rl/Reset.h"
#include "snake_rl/SaveState.h"
#include "snake_rl/StepCommand.h"
#include "snake_rl/StepInfo.h"

#include "snake_rl/ros/ros_swimmer_env.h"
#include "snake_rl/ros/service_call.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <utility>

#include "snake_rl/common/serialization.h"
#include "snake_rl/env/swimmer_params.h"
#include "snake_rl/env/task.h"

namespace snake_rl::bridge
{
namespace
{
constexpr const char* kStateTag = "snake_rl.ros.RosSwimmerEnv/1";
constexpr uint8_t kLiveState = 1;  // the sim's state follows
constexpr uint8_t kLostState = 2;  // the sim was gone: the first step after loading is interrupted

constexpr double kSlice = 0.05;         // s: the longest a wait goes without checking the connection and deadline
constexpr double kProbePeriod = 0.1;    // s between ~get_info probes (and offers to a paused sim) while waiting
constexpr double kReprobePeriod = 1.0;  // s: while connecting the topics, how often to check the sim is still there

double now()
{
  return ros::SteadyTime::now().toSec();
}

std::string seconds(double s)
{
  std::ostringstream out;
  out << s << " s";
  return out.str();
}

void requireTimeout(double value, bool zero_ok, const std::string& what)
{
  if (!std::isfinite(value) || value < 0 || (!zero_ok && value == 0))
    throw InvalidArgument("RosSwimmerEnvOptions::" + what + " must be finite and " + (zero_ok ? ">= 0" : "> 0") +
                          ", got " + std::to_string(value));
}

/// A view, so that assigning it to a vector of the right size allocates nothing.
Eigen::Map<const Eigen::VectorXd> view(const std::vector<double>& v)
{
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

ros::NodeHandle makeNodeHandle(const std::string& sim_ns)
{
  // Before any NodeHandle: roscpp aborts the process for one made without ros::init.
  if (!ros::isInitialized())
    throw SimUnavailable("RosSwimmerEnv(" + sim_ns + "): ros::init has not been called");
  try
  {
    return ros::NodeHandle(sim_ns);
  }
  catch (const ros::InvalidNameException& e)
  {
    throw InvalidArgument("RosSwimmerEnv: bad sim namespace '" + sim_ns + "': " + e.what());
  }
}
}  // namespace

struct RosSwimmerEnv::Impl
{
  /// How a command was answered.
  enum class Answer
  {
    Stepped,   // the next state: `result` holds it
    Rejected,  // a bad command: nothing happened
    Ignored,   // paused: nothing happened, offer it again
    Lost       // no answer: the sim is gone
  };

  Impl(const std::string& sim_ns, RosSwimmerEnvOptions opts);
  ~Impl() { teardown(); }

  Eigen::VectorXd reset(std::optional<uint64_t> seed);
  env::StepResult step(const Eigen::VectorXd& action);
  void beginStep(const Eigen::VectorXd& action);
  env::StepResult endStep();
  void saveState(BinaryWriter& out);
  void loadState(BinaryReader& in);

  // ---- waiting and connecting ----
  /// Throws SimUnavailable if ROS shuts down, the owner aborts or the deadline has passed.
  void checkStop(const std::optional<double>& deadline, const std::string& waiting_for, double since) const;
  /// What ends a service call to the sim early: ROS shutting down or the owner's should_abort.
  std::function<bool()> abortFn() const
  {
    return [this] { return !ros::ok() || (options.should_abort && options.should_abort()); };
  }
  /// Why a call to ~`service` did not answer, for lose().
  std::string callProblem(CallResult called, const std::string& service) const
  {
    if (called == CallResult::Failed)
      return "~" + service + " failed";
    if (called == CallResult::Aborted)
      return "~" + service + " cancelled by the owner";
    return "no answer to ~" + service + " within " + seconds(options.step_timeout);
  }
  /// now + reconnect_timeout, or none for 0.
  std::optional<double> reconnectDeadline() const;
  void notifyWaiting(bool waiting);
  /// One ~get_info call (a fresh, non-persistent client).
  std::optional<snake_rl::GetInfo::Response> probe();
  /// Reads the description and builds the spaces (constructor) or checks a respawned sim against them.
  void describe(const snake_rl::GetInfo::Response& info);
  void checkSameSim(const snake_rl::GetInfo::Response& info) const;
  /// Waits until a sim answers ~get_info and the topics are connected (with `need_latched`, also until the
  /// latched step_info has come, which then gives the current state). `announce`: call on_wait_for_sim(true)
  /// at once, else only if the first probe fails.
  void attach(const std::optional<double>& deadline, bool announce, bool need_latched);
  void reattach(const std::optional<double>& deadline) { attach(deadline, true, false); }
  /// Creates the publisher, subscriber and reset client and waits for the connection; false if the sim vanished.
  bool connect(const std::optional<double>& deadline, bool need_latched);
  /// Drops every connection to the sim and everything it sent that was not consumed.
  void teardown();
  /// The sim is gone: logs why, forgets the connection and any pending episode.
  void lose(const std::string& why);

  // ---- the protocol ----
  void onStepInfo(const snake_rl::StepInfo::ConstPtr& msg) { inbox.push_back(msg); }
  /// Waits for the step_info answering the command just published.
  Answer awaitAnswer(env::StepResult* result, std::string* message);
  /// ~reset on the sim, reconnecting first (and again) as needed: the new episode's first observation.
  Eigen::VectorXd resetSim(std::optional<uint64_t> seed);
  /// The lost episode's replacement: a reset sim and a step result saying so.
  env::StepResult interruptedStep();
  void setState(uint64_t stamp, uint64_t ep, uint32_t ep_step)
  {
    stamp_ns = stamp;
    episode = ep;
    episode_step = ep_step;
  }

  // ---- what the env is ----
  RosSwimmerEnvOptions options;
  std::string ns;    // resolved
  std::string name;  // RosSwimmer(<ns>)
  std::string node;  // <ns>/<sim_node>, for messages
  std::string srv_prefix;
  SimDescription description;
  env::TaskPtr task;  // the sim's task: spaces and the control cost check
  env::Space observation_space;
  env::Space action_space;
  int obs_dim = 0;
  uint64_t interruptions = 0;

  // ---- ROS: everything on `queue`, which only this env serves ----
  ros::CallbackQueue queue;  // before nh: outlives the subscriptions
  ros::NodeHandle nh;
  ros::Publisher command_pub;
  ros::Subscriber info_sub;
  ros::ServiceClient reset_client;                  // persistent; re-created with every connection
  std::vector<snake_rl::StepInfo::ConstPtr> inbox;  // step_infos received, not yet looked at
  snake_rl::StepCommand command;                    // reused: no allocation per step
  // The seq of the next command. It starts at a random value, so a reply that a sim still has latched from an
  // earlier client (which counted from its own start) is not taken for the answer to ours.
  uint64_t next_seq = (static_cast<uint64_t>(std::random_device{}()) << 32U) | std::random_device{}();
  /// The next seq; never 0, which StepInfo uses for "no step_command".
  uint64_t takeSeq()
  {
    if (next_seq == 0)
      ++next_seq;
    return next_seq++;
  }

  // ---- the protocol state ----
  bool connected = false;     // topics and clients up, to the sim that holds the state below
  bool episode_lost = false;  // the episode in flight is gone: the next step() is interrupted
  bool waiting = false;       // on_wait_for_sim(true) was called, (false) not yet
  uint64_t stamp_ns = 0;      // the newest state the env knows (its step_info stamp)
  uint64_t episode = 0;       // that state's episode and step, as the sim counts them
  uint32_t episode_step = 0;
  bool has_pending = false;  // the sim started a new episode by itself: its first observation is pending_obs
  Eigen::VectorXd pending_obs;
  bool warned_no_save = false;

  // ---- a step begun (beginStep) and not yet ended ----
  bool begun = false;
  bool begun_interrupted = false;  // the sim was already lost: endStep reports the interruption
  bool begun_sent = false;         // the command went out (else the sim's command subscriber was gone)
};

RosSwimmerEnv::Impl::Impl(const std::string& sim_ns, RosSwimmerEnvOptions opts)
  : options(std::move(opts)), nh(makeNodeHandle(sim_ns))
{
  requireTimeout(options.connect_timeout, false, "connect_timeout");
  requireTimeout(options.step_timeout, false, "step_timeout");
  requireTimeout(options.reconnect_timeout, true, "reconnect_timeout");
  if (options.sim_node.empty())
    throw InvalidArgument("RosSwimmerEnvOptions::sim_node is empty");
  nh.setCallbackQueue(&queue);
  ns = nh.getNamespace();
  name = "RosSwimmer(" + ns + ")";
  srv_prefix = options.sim_node + "/";
  node = nh.resolveName(options.sim_node);
  inbox.reserve(16);

  attach(now() + options.connect_timeout, false, true);
  // A sim that sits at the start of an episode (a fresh one, or one just reset) has drawn that episode from its
  // RNG stream already, exactly as the first reset() without a seed would: that reset() takes it as it is.
  const snake_rl::StepInfo& latest = *inbox.back();
  if (latest.episode_step == 0 && latest.observation.size() == static_cast<size_t>(obs_dim))
  {
    pending_obs = view(latest.observation);
    has_pending = true;
  }
  inbox.clear();
}

void RosSwimmerEnv::Impl::checkStop(const std::optional<double>& deadline, const std::string& waiting_for,
                                    double since) const
{
  if (!ros::ok())
    throw SimUnavailable(name + ": ROS is shutting down (while waiting for " + waiting_for + ")");
  if (options.should_abort && options.should_abort())
    throw SimUnavailable(name + ": aborted by the owner while waiting for " + waiting_for);
  if (deadline && now() > *deadline)
    throw SimUnavailable(name + ": gave up waiting for " + waiting_for + " after " + seconds(now() - since));
}

std::optional<double> RosSwimmerEnv::Impl::reconnectDeadline() const
{
  if (options.reconnect_timeout > 0)
    return now() + options.reconnect_timeout;
  return std::nullopt;
}

void RosSwimmerEnv::Impl::notifyWaiting(bool w)
{
  if (waiting == w)
    return;
  waiting = w;
  if (options.on_wait_for_sim)
    options.on_wait_for_sim(w);
}

std::optional<snake_rl::GetInfo::Response> RosSwimmerEnv::Impl::probe()
{
  snake_rl::GetInfo srv;
  if (callWithin(nh, srv_prefix + "get_info", srv, options.step_timeout, abortFn()) != CallResult::Answered)
    return std::nullopt;
  return srv.response;
}

void RosSwimmerEnv::Impl::describe(const snake_rl::GetInfo::Response& info)
{
  if (info.mode != "lockstep")
    throw ConfigError(name + ": " + node + " runs with ~mode " + info.mode + "; the ROS env needs ~mode lockstep");
  const size_t n = info.joint_names.size();
  const std::string task_name = info.task.empty() ? "forward" : info.task;
  // The forward task's heading layout is a sim param, not part of get_info (unset: gym's raw angle).
  std::string heading = "raw";
  nh.param(node + "/heading_observation", heading, heading);
  // So is the goal task's clock (unset: off).
  double goal_phase_hz = 0.0;
  nh.param(node + "/goal_phase_hz", goal_phase_hz, goal_phase_hz);
  // And whether its observations end in the fluid's privileged features (unset: no).
  bool privileged_fluid = false;
  nh.param(node + "/privileged_fluid", privileged_fluid, privileged_fluid);
  const int tail = privileged_fluid ? env::kPrivilegedFluidSize : 0;
  int task_obs = -1;
  try
  {
    task_obs = env::taskObservationSize(task_name, static_cast<int>(n), heading, goal_phase_hz > 0);
  }
  catch (const InvalidArgument& e)
  {
    throw ModelError(name + ": " + node + " runs a task this env does not know: " + e.what());
  }
  if (n < 1 || info.action_dim != n || static_cast<int>(info.observation_dim) != task_obs + tail ||
      info.lower_limits.size() != n || info.upper_limits.size() != n)
    throw ModelError(
        name + ": " + node + " reports " + std::to_string(n) + " joint names, action dim " +
        std::to_string(info.action_dim) + ", observation dim " + std::to_string(info.observation_dim) + ", " +
        std::to_string(info.lower_limits.size()) + " and " + std::to_string(info.upper_limits.size()) +
        " joint limits; expected n >= 1 joints, action dim n, observation dim " + std::to_string(task_obs + tail) +
        " (the " + task_name + " task's" + (tail > 0 ? ", and the privileged fluid's 2" : "") + "), n limits");
  SimDescription& d = description;
  d.joint_names = info.joint_names;
  d.lower_limits = view(info.lower_limits);
  d.upper_limits = view(info.upper_limits);
  d.model = info.model;
  d.control_period = info.control_period;
  d.timestep = info.timestep;
  d.frame_skip = static_cast<int>(info.frame_skip);
  d.max_episode_steps = static_cast<int>(info.max_episode_steps);
  d.viscosity = info.viscosity;
  d.density = info.density;

  // The sim's own task, from the same code as env::Swimmer's: the spaces come out identical (the action box is
  // ctrl_limit = 1, which the sim does not make a param), and so does the control cost check.
  env::SwimmerParams p;
  p.timestep = info.timestep;
  p.frame_skip = static_cast<int>(info.frame_skip);
  p.max_episode_steps = static_cast<int>(info.max_episode_steps);
  p.viscosity = info.viscosity;
  p.density = info.density;
  p.task = task_name;
  p.heading_observation = heading;
  p.goal_phase_hz = goal_phase_hz;
  d.task = task_name;
  try
  {
    task = env::makeTask(static_cast<int>(n), p);
  }
  catch (const InvalidArgument& e)
  {
    throw ModelError(name + ": " + node + " describes a task this env cannot rebuild: " + e.what());
  }
  observation_space = task->observationSpace();
  if (tail > 0)
    observation_space = env::withPrivilegedFluid(observation_space);  // as env::Swimmer lays it out
  action_space = task->actionSpace();
  obs_dim = observation_space.dim();
  command.effort.assign(n, 0.0);
  pending_obs.resize(obs_dim);
}

void RosSwimmerEnv::Impl::checkSameSim(const snake_rl::GetInfo::Response& info) const
{
  if (info.mode != "lockstep")
    throw ConfigError(name + ": " + node + " came back with ~mode " + info.mode + "; the ROS env needs lockstep");
  if (info.joint_names != description.joint_names || info.observation_dim != static_cast<uint32_t>(obs_dim) ||
      info.action_dim != description.joint_names.size())
    throw ModelError(name + ": " + node + " came back with another robot (" + std::to_string(info.action_dim) +
                     " joints, observation dim " + std::to_string(info.observation_dim) + "); this env has " +
                     std::to_string(description.joint_names.size()) + " and " + std::to_string(obs_dim));
}

void RosSwimmerEnv::Impl::attach(const std::optional<double>& deadline, bool announce, bool need_latched)
{
  if (announce)
    notifyWaiting(true);
  const double since = now();
  try
  {
    for (;;)
    {
      checkStop(deadline, node, since);
      const std::optional<snake_rl::GetInfo::Response> info = probe();
      if (!info)
      {
        notifyWaiting(true);
        ros::WallDuration(kProbePeriod).sleep();
        continue;
      }
      if (task)
        checkSameSim(*info);
      else
        describe(*info);
      if (connect(deadline, need_latched))
        break;
    }
  }
  catch (...)
  {
    notifyWaiting(false);
    throw;
  }
  notifyWaiting(false);
}

bool RosSwimmerEnv::Impl::connect(const std::optional<double>& deadline, bool need_latched)
{
  teardown();
  const auto hints = ros::TransportHints().tcpNoDelay();
  info_sub = nh.subscribe("step_info", 100, &Impl::onStepInfo, this, hints);
  // The sim subscribes with TCP_NODELAY, which sets it on this publisher's side of the connection too.
  command_pub = nh.advertise<snake_rl::StepCommand>("step_command", 10);
  reset_client = nh.serviceClient<snake_rl::Reset>(srv_prefix + "reset", true);
  // Our subscriber counts the sim before the handshake ends, the publisher only after: a command published now
  // arrives. The answer needs no such proof: step_info is latched, so a late connection still delivers it.
  const double since = now();
  double last_probe = since;
  for (;;)
  {
    queue.callAvailable(ros::WallDuration(kSlice));
    if (command_pub.getNumSubscribers() > 0 && (!need_latched || !inbox.empty()))
      break;
    checkStop(deadline, node + "'s topics", since);
    if (now() - last_probe > kReprobePeriod)
    {
      if (!probe())
      {
        teardown();
        return false;
      }
      last_probe = now();
    }
  }
  if (need_latched)
  {
    // The newest state there is (normally the latched message alone).
    size_t newest = 0;
    for (size_t i = 1; i < inbox.size(); ++i)
      if (inbox[i]->header.stamp > inbox[newest]->header.stamp)
        newest = i;
    std::swap(inbox[newest], inbox.back());
    const snake_rl::StepInfo& m = *inbox.back();
    setState(m.header.stamp.toNSec(), m.episode, m.episode_step);
  }
  connected = true;
  return true;
}

void RosSwimmerEnv::Impl::teardown()
{
  // Shutting the subscriber down removes its callbacks from the queue; clearing it is for certainty. Nothing
  // the old connections carried can be taken for an answer after this.
  info_sub.shutdown();
  command_pub.shutdown();
  reset_client.shutdown();
  queue.clear();
  inbox.clear();
  connected = false;
}

void RosSwimmerEnv::Impl::lose(const std::string& why)
{
  ROS_WARN_STREAM(name << ": lost " << node << " (" << why << "); waiting for it to come back");
  teardown();
  has_pending = false;
  episode_lost = true;
}

RosSwimmerEnv::Impl::Answer RosSwimmerEnv::Impl::awaitAnswer(env::StepResult* result, std::string* message)
{
  const double deadline = now() + options.step_timeout;
  for (;;)
  {
    for (const snake_rl::StepInfo::ConstPtr& ptr : inbox)
    {
      const snake_rl::StepInfo& m = *ptr;
      // The answer echoes the command's seq; everything else (a reset's own step_info, the latched one, the
      // answer to an earlier offer of a paused command) is not it.
      if (m.seq != command.seq)
        continue;
      if (m.status != snake_rl::StepInfo::STEPPED)
      {
        *message = m.message;
        const Answer answer = m.status == snake_rl::StepInfo::IGNORED ? Answer::Ignored : Answer::Rejected;
        inbox.clear();  // m is gone now
        return answer;
      }
      // The next state of this episode, or the first of the next one after the episode ended. An answer that
      // is neither means someone else stepped the sim in between: the episode is not ours any more.
      const uint64_t t = m.header.stamp.toNSec();
      const bool same_episode = !m.reset && m.episode == episode && m.episode_step == episode_step + 1;
      const bool next_episode = m.reset && (m.terminated || m.truncated) && m.episode == episode + 1 &&
                                m.episode_step == 0 && m.final_observation.size() == static_cast<size_t>(obs_dim);
      if (t <= stamp_ns || (!same_episode && !next_episode) || m.observation.size() != static_cast<size_t>(obs_dim))
      {
        *message = "the answer to command " + std::to_string(m.seq) + " is episode " + std::to_string(m.episode) +
                   " step " + std::to_string(m.episode_step) + ", not the state after episode " +
                   std::to_string(episode) + " step " + std::to_string(episode_step) +
                   " (did another client step this sim?)";
        inbox.clear();
        return Answer::Lost;
      }
      setState(t, m.episode, m.episode_step);
      result->reward = m.reward;
      result->terminated = m.terminated;
      result->truncated = m.truncated;
      result->interrupted = false;
      if (m.reset)
      {
        result->observation = view(m.final_observation);
        pending_obs = view(m.observation);  // same size: no allocation
        has_pending = true;
      }
      else
      {
        result->observation = view(m.observation);
      }
      inbox.clear();
      return Answer::Stepped;
    }
    inbox.clear();
    const double left = deadline - now();
    if (left <= 0)
    {
      *message = "no step_info within " + seconds(options.step_timeout);
      return Answer::Lost;
    }
    queue.callAvailable(ros::WallDuration(std::min(left, kSlice)));
    if (inbox.empty() && command_pub.getNumSubscribers() == 0)
    {
      *message = "its command subscriber disconnected";
      return Answer::Lost;
    }
  }
}

Eigen::VectorXd RosSwimmerEnv::Impl::resetSim(std::optional<uint64_t> seed)
{
  const std::optional<double> deadline = reconnectDeadline();
  for (;;)
  {
    if (!connected)
      reattach(deadline);
    snake_rl::Reset srv;
    srv.request.seed = seed ? static_cast<int64_t>(*seed) : -1;
    const CallResult called = callWithin(reset_client, srv, options.step_timeout, abortFn());
    if (called == CallResult::Answered)
    {
      const snake_rl::Reset::Response& r = srv.response;
      if (!r.success || r.observation.size() != static_cast<size_t>(obs_dim))
        throw SimUnavailable(name + ": " + node + "/reset failed: " + r.message);
      setState(r.joint_state.header.stamp.toNSec(), r.episode, 0);
      has_pending = false;
      episode_lost = false;
      return view(r.observation);
    }
    lose(callProblem(called, "reset"));
  }
}

env::StepResult RosSwimmerEnv::Impl::interruptedStep()
{
  env::StepResult result;
  result.observation = resetSim(std::nullopt);
  result.interrupted = true;
  // A trainer that answers the interruption with reset() gets this very state, as after an automatic reset.
  pending_obs = result.observation;
  has_pending = true;
  ++interruptions;
  ROS_INFO_STREAM(name << ": " << node << " is back; the lost episode ends as interrupted (" << interruptions
                       << " so far)");
  return result;
}

Eigen::VectorXd RosSwimmerEnv::Impl::reset(std::optional<uint64_t> seed)
{
  if (seed && *seed > static_cast<uint64_t>(std::numeric_limits<int64_t>::max()))
    throw InvalidArgument(name + ": seed " + std::to_string(*seed) + " does not fit ~reset's int64 (max 2^63 - 1)");
  if (!seed && has_pending && connected && !episode_lost)
  {
    has_pending = false;
    return pending_obs;
  }
  return resetSim(seed);
}

env::StepResult RosSwimmerEnv::Impl::step(const Eigen::VectorXd& action)
{
  beginStep(action);
  return endStep();
}

void RosSwimmerEnv::Impl::beginStep(const Eigen::VectorXd& action)
{
  if (begun)
    throw InvalidArgument(name + ": a step was begun and not ended (call endStep first)");
  env::checkAction(action_space, action, name);
  // The sim refuses a command whose control cost overflows (the reward would be -inf): say so before sending.
  if (!std::isfinite(task->ctrlCost(action)))
    throw InvalidArgument(name + ": action is too large: its control cost is not finite");
  begun = true;
  begun_interrupted = !connected || episode_lost;
  begun_sent = false;
  if (begun_interrupted)
    return;
  for (Eigen::Index i = 0; i < action.size(); ++i)
    command.effort[static_cast<size_t>(i)] = action[i];
  has_pending = false;  // the sim moves on from wherever it is
  if (command_pub.getNumSubscribers() != 0)
  {
    command.seq = takeSeq();
    command_pub.publish(command);
    begun_sent = true;
  }
}

env::StepResult RosSwimmerEnv::Impl::endStep()
{
  if (!begun)
    throw InvalidArgument(name + ": endStep() without beginStep()");
  begun = false;
  if (begun_interrupted)
    return interruptedStep();

  std::optional<double> pause_deadline;  // set while the sim is paused
  double paused_since = 0.0;
  env::StepResult result;
  std::string message;
  for (bool first = true;; first = false)
  {
    Answer answer = Answer::Lost;
    // The first offer went out in beginStep; a paused sim gets the command again every kProbePeriod.
    bool sent = first && begun_sent;
    if (!first && command_pub.getNumSubscribers() != 0)
    {
      command.seq = takeSeq();
      command_pub.publish(command);
      sent = true;
    }
    if (sent)
      answer = awaitAnswer(&result, &message);
    else
      message = "its command subscriber is gone";
    if (answer == Answer::Ignored)
    {
      if (!waiting)
      {
        ROS_INFO_STREAM(name << ": " << node << " refuses commands (" << message << "); waiting");
        pause_deadline = reconnectDeadline();
        paused_since = now();
        notifyWaiting(true);
      }
      try
      {
        checkStop(pause_deadline, node + " to be resumed", paused_since);
      }
      catch (...)
      {
        notifyWaiting(false);
        throw;
      }
      ros::WallDuration(kProbePeriod).sleep();
      continue;
    }
    notifyWaiting(false);
    switch (answer)
    {
      case Answer::Stepped:
        return result;
      case Answer::Rejected:
        throw InvalidArgument(name + ": " + node + " rejected the command: " + message);
      case Answer::Ignored:
      case Answer::Lost:
        break;
    }
    lose(message);
    return interruptedStep();
  }
}

void RosSwimmerEnv::Impl::saveState(BinaryWriter& out)
{
  out.writeTag(kStateTag);
  out.writeString(ns);
  if (connected && !episode_lost)
  {
    snake_rl::SaveState srv;
    const CallResult called = callWithin(nh, srv_prefix + "save_state", srv, options.step_timeout, abortFn());
    if (called == CallResult::Answered && srv.response.success)
    {
      out.write<uint8_t>(kLiveState);
      out.write<uint8_t>(has_pending ? 1 : 0);
      out.writeVector(srv.response.state);
      return;
    }
    if (called == CallResult::Failed && probe())
    {
      // A sim without ~save_state (an older build): the live env goes on; a resumed one starts afresh.
      if (!warned_no_save)
        ROS_WARN_STREAM(name << ": " << node << "/save_state failed; checkpoints resume with a fresh episode");
      warned_no_save = true;
    }
    else
    {
      lose(callProblem(called, "save_state"));
    }
  }
  out.write<uint8_t>(kLostState);
}

void RosSwimmerEnv::Impl::loadState(BinaryReader& in)
{
  in.expectTag(kStateTag);
  in.readString();  // the namespace it was saved from: a state moves freely between sims of the same model
  const auto kind = in.read<uint8_t>();
  if (kind == kLostState)
  {
    has_pending = false;
    episode_lost = true;
    return;
  }
  if (kind != kLiveState)
    in.fail("unknown RosSwimmerEnv state kind " + std::to_string(kind));
  const bool pending = in.read<uint8_t>() != 0;
  snake_rl::LoadState srv;
  srv.request.state = in.readVector<uint8_t>();

  const std::optional<double> deadline = reconnectDeadline();
  for (;;)
  {
    if (!connected)
      reattach(deadline);
    const CallResult called = callWithin(nh, srv_prefix + "load_state", srv, options.step_timeout, abortFn());
    if (called == CallResult::Answered)
    {
      const snake_rl::LoadState::Response& r = srv.response;
      if (!r.success)
        in.fail(name + ": " + node + " refused the saved state: " + r.message);
      if (r.observation.size() != static_cast<size_t>(obs_dim))
        in.fail(name + ": " + node + "/load_state answered an observation of " + std::to_string(r.observation.size()) +
                " entries, expected " + std::to_string(obs_dim));
      setState(r.stamp.toNSec(), r.episode, r.episode_step);
      has_pending = pending;
      if (pending)
        pending_obs = view(r.observation);
      episode_lost = false;
      return;
    }
    if (called == CallResult::Failed && probe())
      throw SimUnavailable(name + ": " + node + "/load_state failed (a swimmer_sim without ~load_state?)");
    lose(callProblem(called, "load_state"));
  }
}

// ---- RosSwimmerEnv ----

RosSwimmerEnv::RosSwimmerEnv(const std::string& sim_ns, RosSwimmerEnvOptions options)
  : impl_(std::make_unique<Impl>(sim_ns, std::move(options)))
{
}

RosSwimmerEnv::~RosSwimmerEnv() = default;

std::string RosSwimmerEnv::name() const
{
  return impl_->name;
}

const env::Space& RosSwimmerEnv::observationSpace() const
{
  return impl_->observation_space;
}

const env::Space& RosSwimmerEnv::actionSpace() const
{
  return impl_->action_space;
}

Eigen::VectorXd RosSwimmerEnv::reset(std::optional<uint64_t> seed)
{
  return impl_->reset(seed);
}

env::StepResult RosSwimmerEnv::step(const Eigen::VectorXd& action)
{
  return impl_->step(action);
}

bool RosSwimmerEnv::beginStep(const Eigen::VectorXd& action)
{
  impl_->beginStep(action);
  return true;
}

env::StepResult RosSwimmerEnv::endStep()
{
  return impl_->endStep();
}

void RosSwimmerEnv::saveState(BinaryWriter& out) const
{
  impl_->saveState(out);
}

void RosSwimmerEnv::loadState(BinaryReader& in)
{
  impl_->loadState(in);
}

const std::string& RosSwimmerEnv::simNamespace() const
{
  return impl_->ns;
}

const SimDescription& RosSwimmerEnv::description() const
{
  return impl_->description;
}

uint64_t RosSwimmerEnv::interruptions() const
{
  return impl_->interruptions;
}

}  // namespace snake_rl::bridge
