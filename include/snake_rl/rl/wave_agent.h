// The open-loop baseline: a travelling-wave gait a_i(t) = A sin(2 pi f t - i phi) (joint i = 0..n-1, t the
// time since the episode started), whose amplitude A, frequency f and phase lag phi are found by the
// cross-entropy method, one training episode per candidate. Its best return is the bar a learned policy
// must clear on the same model: what a hand-designed serpenoid gait gets without any feedback.
#pragma once

#include <Eigen/Core>

#include <vector>

#include "snake_rl/common/random.h"
#include "snake_rl/rl/agent.h"

namespace snake_rl::rl
{
struct WaveConfig
{
  double control_period = 0.04;                       // s per env step (the swimmer's timestep 0.01 x frame_skip 4)
  int population = 24;                                // candidates per generation, one training episode each
  int elites = 6;                                     // best candidates that set the next generation's mean and spread
  double amplitude_low = 0.0, amplitude_high = 3.0;   // search box for A; above 1 the wave saturates (clipped)
  double frequency_low = 0.05, frequency_high = 2.0;  // Hz
  double phase_low = 0.0, phase_high = 6.283185307179586;  // rad between neighbouring joints
  double min_spread = 0.02;  // floor on the search spread, as a fraction of each box width

  template <class V>
  void visit(V& v)
  {
    v("control_period", control_period, "seconds per env step");
    v("population", population, "candidates per generation (one episode each)");
    v("elites", elites, "best candidates kept per generation");
    v("amplitude_low", amplitude_low, "search box: amplitude");
    v("amplitude_high", amplitude_high, "search box: amplitude");
    v("frequency_low", frequency_low, "search box: frequency (Hz)");
    v("frequency_high", frequency_high, "search box: frequency (Hz)");
    v("phase_low", phase_low, "search box: phase lag (rad)");
    v("phase_high", phase_high, "search box: phase lag (rad)");
    v("min_spread", min_spread, "smallest search spread, fraction of the box");
  }

  /// Throws ConfigError naming the key.
  void validate() const;
};

class WaveAgent : public PerEnvAgent
{
public:
  WaveAgent(const WaveConfig& config, const env::Space& action_space, uint64_t seed);

  std::string algorithm() const override { return "wave"; }
  /// One gait candidate is evaluated per training episode: a single training env.
  int maxParallelEnvs() const override { return 1; }
  void episodeStart(int env) override;
  void evaluationEpisodeStart() override { eval_step_ = 0; }
  Metrics metrics() const override;
  uint64_t stepsObserved() const override { return steps_; }
  /// One gait clock per episode: a single env, and evaluation episodes one after another.
  bool interleavedEvaluation() const override { return false; }
  void save(BinaryWriter& out, const SaveOptions& options) const override;
  void load(BinaryReader& in) override;

  /// (amplitude, frequency, phase lag) of the best gait so far.
  Eigen::Vector3d best() const { return best_; }
  double bestReturn() const { return best_return_; }
  /// The gait's action at episode step `step`.
  Eigen::VectorXd gait(const Eigen::Vector3d& params, uint64_t step) const;

protected:
  /// A training env's step: the candidate under evaluation at its episode step. An evaluation's: the best gait
  /// found so far (no random draws), or with `explore` the candidate, at the evaluation episode's step.
  void actOne(const Column& obs, bool explore, bool training, ColumnOut action) override;
  void observeOne(const Column& obs, const Column& action, double reward, const Column& next_obs, bool terminated,
                  bool truncated) override;

private:
  void sampleCandidate();
  void endGeneration();

  WaveConfig config_;
  int dim_;
  Eigen::VectorXd low_, high_;  // (dim) action bounds
  Rng rng_;
  Eigen::Vector3d box_low_, box_high_;
  Eigen::Vector3d mean_, spread_;  // the search distribution
  Eigen::Vector3d candidate_;
  std::vector<Eigen::Vector3d> generation_;
  std::vector<double> generation_returns_;
  Eigen::Vector3d best_;
  double best_return_;
  double episode_return_ = 0.0;
  bool in_episode_ = false;
  uint64_t episode_step_ = 0;
  uint64_t eval_step_ = 0;
  uint64_t steps_ = 0;
  uint64_t generations_ = 0;
};

}  // namespace snake_rl::rl
