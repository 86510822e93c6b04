// The non-learned baseline of the command tasks: a travelling wave whose amplitude follows the commanded speed
// and whose bias steers,
//
//   a_i(t) = clamp(b + A sin(2 pi f t - i phi)),   A = A0 + A1 v_cmd,   b = clamp(k s, -1, 1)
//
// with s the commanded yaw rate (velocity task) or the target's bearing in the head frame (goal task, rad),
// both read from the task's observation (env/velocity_task.h, env/goal_task.h). The five gains (A0, A1, f, phi,
// k) are found by the cross-entropy method, one training episode per candidate, as `wave` finds its three:
// what a hand-designed, feedback-steered serpenoid gait gets on the same task.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "snake_rl/common/random.h"
#include "snake_rl/rl/agent.h"

namespace snake_rl::rl
{
struct SteerWaveConfig
{
  double control_period = 0.04;  // s per env step
  int population = 24;           // candidates per generation, one training episode each
  int elites = 6;
  // search boxes of the five gains
  double amplitude_low = 0.0, amplitude_high = 2.0;             // A0
  double amplitude_gain_low = 0.0, amplitude_gain_high = 10.0;  // A1, per m/s of commanded speed
  double frequency_low = 0.05, frequency_high = 2.0;            // Hz
  double phase_low = 0.0, phase_high = 6.283185307179586;       // rad between neighbouring joints
  double steer_gain_low = -10.0, steer_gain_high = 10.0;        // k, per rad/s (velocity) or per rad (goal)
  double min_spread = 0.02;

  template <class V>
  void visit(V& v)
  {
    v("control_period", control_period, "seconds per env step");
    v("population", population, "candidates per generation (one episode each)");
    v("elites", elites, "best candidates kept per generation");
    v("amplitude_low", amplitude_low, "search box: base amplitude A0");
    v("amplitude_high", amplitude_high, "search box: base amplitude A0");
    v("amplitude_gain_low", amplitude_gain_low, "search box: amplitude per m/s of commanded speed A1");
    v("amplitude_gain_high", amplitude_gain_high, "search box: amplitude per m/s of commanded speed A1");
    v("frequency_low", frequency_low, "search box: frequency (Hz)");
    v("frequency_high", frequency_high, "search box: frequency (Hz)");
    v("phase_low", phase_low, "search box: phase lag (rad)");
    v("phase_high", phase_high, "search box: phase lag (rad)");
    v("steer_gain_low", steer_gain_low, "search box: steering gain k");
    v("steer_gain_high", steer_gain_high, "search box: steering gain k");
    v("min_spread", min_spread, "smallest search spread, fraction of the box");
  }

  /// Throws ConfigError naming the key.
  void validate() const;
};

class SteerWaveAgent : public PerEnvAgent
{
public:
  static constexpr int kParams = 5;  // A0, A1, f, phi, k
  using Params = Eigen::Matrix<double, kParams, 1>;

  /// `task`: velocity or goal (the observation layout it reads); InvalidArgument otherwise or for an
  /// observation of another size than that task's.
  SteerWaveAgent(const SteerWaveConfig& config, const std::string& task, const env::Space& observation_space,
                 const env::Space& action_space, uint64_t seed);

  std::string algorithm() const override { return "steer_wave"; }
  /// One gait candidate is evaluated per training episode: a single training env.
  int maxParallelEnvs() const override { return 1; }
  void episodeStart(int env) override;
  void evaluationEpisodeStart() override { eval_step_ = 0; }
  Metrics metrics() const override;
  uint64_t stepsObserved() const override { return steps_; }
  bool interleavedEvaluation() const override { return false; }
  void save(BinaryWriter& out, const SaveOptions& options) const override;
  void load(BinaryReader& in) override;

  const Params& best() const { return best_; }
  /// The gait's action for observation `obs` at episode step `step`.
  Eigen::VectorXd gait(const Params& params, const Eigen::Ref<const Eigen::VectorXd>& obs, uint64_t step) const;

protected:
  /// A training env's step: the candidate under evaluation at its episode step. An evaluation's: the best gait
  /// found so far (no random draws), or with `explore` the candidate, at the evaluation episode's step.
  void actOne(const Column& obs, bool explore, bool training, ColumnOut action) override;
  void observeOne(const Column& obs, const Column& action, double reward, const Column& next_obs, bool terminated,
                  bool truncated) override;

private:
  void sampleCandidate();
  void endGeneration();

  SteerWaveConfig config_;
  bool goal_ = false;
  int dim_;
  int obs_dim_;        // the observation space's size (the goal task's may carry its clock)
  int command_index_;  // where the task's command (velocity) or bearing (goal) starts in the observation
  Eigen::VectorXd low_, high_;
  Rng rng_;
  Params box_low_, box_high_, mean_, spread_, candidate_, best_;
  std::vector<Params> generation_;
  std::vector<double> generation_returns_;
  double best_return_;
  double episode_return_ = 0.0;
  bool in_episode_ = false;
  uint64_t episode_step_ = 0;
  uint64_t eval_step_ = 0;
  uint64_t steps_ = 0;
  uint64_t generations_ = 0;
};

}  // namespace snake_rl::rl
