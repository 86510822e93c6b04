// Domain randomization of the swimmer: per-episode physics (fluid, motor strength, link masses) and sensing
// (observation noise, action delay), each switched on by its SwimmerParams dr_* fields and all off by default.
// The physics factors are written into the compiled mjModel at reset; nothing is recompiled.
#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <deque>
#include <vector>

#include "snake_rl/common/random.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/env/swimmer_params.h"

namespace snake_rl::env
{
/// What one episode drew: a factor on each nominal value and the action delay.
struct DomainSample
{
  double viscosity_factor = 1.0;
  double density_factor = 1.0;
  std::vector<double> gear_factors;  // (nu), one per motor: its gear, or a servo's gains and torque limit
  std::vector<double> mass_factors;  // (nbody - 1), one per link; its inertia is scaled with it
  int action_delay = 0;              // control periods
};

/// Owned by Swimmer. Factors are log-uniform in [min, max] (so 0.25 to 4 is as likely below 1 as above), the
/// delay uniform in {0, ..., dr_action_delay_max}; all draws come from its own stream (streamSeed(seed, 0xD0)),
/// so switching randomization on changes nothing else an episode draws (its reset noise, the task's commands).
///
/// Mass: a link's mass and its inertia are scaled by the same factor, which leaves MuJoCo's inertia-box fluid
/// model (its box comes from mass and inertia) unchanged: a heavier link, not a larger one. mj_setConst then
/// recomputes the constants that depend on the masses.
class DomainRandomizer
{
public:
  /// Takes the nominal gear (servos: gains and torque range), masses, inertias and fluid from `m` (see setFluid).
  DomainRandomizer(const SwimmerParams& params, const mjModel& m, int observation_size);

  /// Any dr_* field switched on.
  bool enabled() const { return enabled_; }
  void seed(uint64_t seed);
  /// The nominal fluid (Swimmer::setFluid): the factors of the next episodes apply to it; the current episode
  /// keeps the fluid it was given.
  void setNominalFluid(double viscosity, double density);

  /// At reset, before mj_resetData: draws the episode and writes it into `m` (d: scratch for mj_setConst).
  void beginEpisode(mjModel* m, mjData* d);
  /// The ctrl the motors get this step: `action` itself, or with a delay of k the action of k steps ago (zeros
  /// for the first k steps of an episode). Valid until the next call.
  const Eigen::VectorXd& delayed(const Eigen::VectorXd& action);
  /// Draws this step's observation noise (dr_observation_noise std, per entry) and adds it to `obs`.
  void addNoise(double* obs, int n);
  /// The noise last added (empty without observation noise): an observation rebuilt later (the sim node's
  /// state) adds it again, so it matches the one the step returned.
  const Eigen::VectorXd& lastNoise() const { return noise_; }
  const DomainSample& sample() const { return sample_; }

  /// The episode's draws, the delay line, the last noise and the stream: a loaded state continues exactly.
  void save(BinaryWriter& out) const;
  /// Reads a state saved by save() (SerializationError if it does not fit this model); apply() commits it.
  struct State;
  State read(BinaryReader& in) const;
  void apply(const State& state, mjModel* m, mjData* d);

private:
  void writeModel(mjModel* m, mjData* d) const;

  SwimmerParams params_;
  bool enabled_ = false;
  bool randomizes_mass_ = false;
  int nu_ = 0;
  bool servo_ = false;                // actuation position: the strength factor scales gains and torque limits
  std::vector<double> nominal_gear_;  // (nu)
  std::vector<double> nominal_gain_;  // (nu) servos' kp
  std::vector<std::array<double, 2>> nominal_bias_;   // (nu) servos' -kp, -kd
  std::vector<std::array<double, 2>> nominal_force_;  // (nu) servos' torque range
  std::vector<double> nominal_mass_;                  // (nbody)
  std::vector<double> nominal_inertia_;               // (3 nbody)
  Rng rng_;
  DomainSample sample_;
  std::deque<Eigen::VectorXd> pending_;  // the actions not yet applied, oldest first (action_delay of them)
  Eigen::VectorXd applied_;              // delayed()'s result with a delay
  Eigen::VectorXd noise_;
};

struct DomainRandomizer::State
{
  DomainSample sample;
  std::deque<Eigen::VectorXd> pending;
  Eigen::VectorXd noise;
  Rng rng;
};

}  // namespace snake_rl::env
