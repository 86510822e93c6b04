// The uniform random policy: the floor every learner must clear, and a cheap agent for testing the trainer,
// checkpoints and the ROS nodes without training anything.
#pragma once

#include "snake_rl/common/random.h"
#include "snake_rl/rl/agent.h"

namespace snake_rl::rl
{
class RandomAgent : public PerEnvAgent
{
public:
  /// Box spaces need finite bounds; discrete spaces draw an index uniformly.
  RandomAgent(env::Space action_space, uint64_t seed);

  std::string algorithm() const override { return "random"; }
  Metrics metrics() const override { return {}; }
  uint64_t stepsObserved() const override { return steps_; }
  void save(BinaryWriter& out, const SaveOptions& options) const override;
  void load(BinaryReader& in) override;

protected:
  /// Uniform over the action space with or without `explore` (it has no deterministic policy), but only the
  /// exploring calls advance the training stream; a deterministic evaluation draws from a separate stream.
  void actOne(const Column& obs, bool explore, bool training, ColumnOut action) override;
  void observeOne(const Column& obs, const Column& action, double reward, const Column& next_obs, bool terminated,
                  bool truncated) override;

private:
  void draw(Rng& rng, Eigen::Ref<Eigen::VectorXd> action) const;

  env::Space action_space_;
  Rng rng_;
  Rng eval_rng_;
  uint64_t steps_ = 0;
};

}  // namespace snake_rl::rl
