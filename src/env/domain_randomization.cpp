// Per-episode physics and sensing variations of a compiled swimmer model.
#include "snake_rl/env/domain_randomization.h"

#include <cmath>
#include <string>

#include "snake_rl/common/error.h"

namespace snake_rl::env
{
namespace
{
constexpr const char* kStateTag = "snake_rl.env.DomainRandomizer/1";
constexpr uint64_t kStream = 0xD0;

bool isRange(double lo, double hi)
{
  return !(lo == 1.0 && hi == 1.0);
}

double logUniform(Rng& rng, double lo, double hi)
{
  if (lo == hi)
    return lo;
  return std::exp(uniform(rng, std::log(lo), std::log(hi)));
}
}  // namespace

DomainRandomizer::DomainRandomizer(const SwimmerParams& params, const mjModel& m, int observation_size)
  : params_(params), nu_(m.nu), rng_(streamSeed(params.seed, kStream))
{
  randomizes_mass_ = isRange(params.dr_mass_min, params.dr_mass_max);
  enabled_ = isRange(params.dr_viscosity_min, params.dr_viscosity_max) ||
             isRange(params.dr_density_min, params.dr_density_max) || isRange(params.dr_gear_min, params.dr_gear_max) ||
             randomizes_mass_ || params.dr_observation_noise > 0.0 || params.dr_action_delay_max > 0;
  // The model's fluid is the nominal one (none on the ground); setNominalFluid changes it.
  params_.viscosity = m.opt.viscosity;
  params_.density = m.opt.density;
  for (int i = 0; i < m.nu; ++i)
  {
    nominal_gear_.push_back(m.actuator_gear[6 * i]);
    nominal_gain_.push_back(m.actuator_gainprm[mjNGAIN * i]);
    nominal_bias_.push_back({m.actuator_biasprm[mjNBIAS * i + 1], m.actuator_biasprm[mjNBIAS * i + 2]});
    nominal_force_.push_back({m.actuator_forcerange[2 * i], m.actuator_forcerange[2 * i + 1]});
  }
  servo_ = params.actuation == "position";
  nominal_mass_.assign(m.body_mass, m.body_mass + m.nbody);
  nominal_inertia_.assign(m.body_inertia, m.body_inertia + 3 * m.nbody);
  sample_.gear_factors.assign(static_cast<size_t>(m.nu), 1.0);
  sample_.mass_factors.assign(static_cast<size_t>(m.nbody - 1), 1.0);
  if (params.dr_observation_noise > 0.0)
    noise_ = Eigen::VectorXd::Zero(observation_size);
}

void DomainRandomizer::seed(uint64_t seed)
{
  rng_.seed(streamSeed(seed, kStream));
}

void DomainRandomizer::setNominalFluid(double viscosity, double density)
{
  params_.viscosity = viscosity;
  params_.density = density;
}

void DomainRandomizer::beginEpisode(mjModel* m, mjData* d)
{
  if (!enabled_)
    return;
  const SwimmerParams& p = params_;
  // In this order; a quantity that is switched off (a range [1, 1]) draws nothing.
  sample_.viscosity_factor = logUniform(rng_, p.dr_viscosity_min, p.dr_viscosity_max);
  sample_.density_factor = logUniform(rng_, p.dr_density_min, p.dr_density_max);
  for (double& f : sample_.gear_factors)
    f = logUniform(rng_, p.dr_gear_min, p.dr_gear_max);
  for (double& f : sample_.mass_factors)
    f = logUniform(rng_, p.dr_mass_min, p.dr_mass_max);
  sample_.action_delay = p.dr_action_delay_max > 0
                             ? static_cast<int>(uniformIndex(rng_, static_cast<uint64_t>(p.dr_action_delay_max) + 1))
                             : 0;
  pending_.assign(static_cast<size_t>(sample_.action_delay), Eigen::VectorXd::Zero(nu_));
  writeModel(m, d);
}

void DomainRandomizer::writeModel(mjModel* m, mjData* d) const
{
  m->opt.viscosity = params_.viscosity * sample_.viscosity_factor;
  m->opt.density = params_.density * sample_.density_factor;
  for (int i = 0; i < nu_; ++i)
  {
    const double f = sample_.gear_factors[i];
    if (servo_)
    {
      // A servo's strength: its gains and its torque limit, so the target angles keep their meaning.
      m->actuator_gainprm[mjNGAIN * i] = nominal_gain_[i] * f;
      m->actuator_biasprm[mjNBIAS * i + 1] = nominal_bias_[i][0] * f;
      m->actuator_biasprm[mjNBIAS * i + 2] = nominal_bias_[i][1] * f;
      m->actuator_forcerange[2 * i] = nominal_force_[i][0] * f;
      m->actuator_forcerange[2 * i + 1] = nominal_force_[i][1] * f;
    }
    else
      m->actuator_gear[6 * i] = nominal_gear_[i] * f;
  }
  if (randomizes_mass_)
  {
    for (int b = 1; b < m->nbody; ++b)
    {
      const double f = sample_.mass_factors[b - 1];
      m->body_mass[b] = nominal_mass_[b] * f;
      for (int k = 0; k < 3; ++k)
        m->body_inertia[3 * b + k] = nominal_inertia_[3 * b + k] * f;
    }
    // The invweights, subtree masses and statistics the solver and tools read were computed for the old
    // masses. mj_setConst recomputes them; it runs the model at qpos0 in `d`, which the reset then discards.
    mj_setConst(m, d);
  }
}

const Eigen::VectorXd& DomainRandomizer::delayed(const Eigen::VectorXd& action)
{
  if (sample_.action_delay == 0)
    return action;  // no copy on the env step's path when there is no delay
  pending_.push_back(action);
  applied_ = std::move(pending_.front());
  pending_.pop_front();
  return applied_;
}

void DomainRandomizer::addNoise(double* obs, int n)
{
  if (noise_.size() == 0)
    return;
  for (int i = 0; i < n; ++i)
  {
    noise_[i] = params_.dr_observation_noise * normal(rng_);
    obs[i] += noise_[i];
  }
}

void DomainRandomizer::save(BinaryWriter& out) const
{
  out.writeTag(kStateTag);
  out.write<double>(sample_.viscosity_factor);
  out.write<double>(sample_.density_factor);
  out.writeVector(sample_.gear_factors);
  out.writeVector(sample_.mass_factors);
  out.write<int32_t>(sample_.action_delay);
  for (const Eigen::VectorXd& a : pending_)
    out.writeMatrix(a);
  out.writeMatrix(noise_);
  out.writeRng(rng_);
}

DomainRandomizer::State DomainRandomizer::read(BinaryReader& in) const
{
  in.expectTag(kStateTag);
  State s;
  s.sample.viscosity_factor = in.read<double>();
  s.sample.density_factor = in.read<double>();
  s.sample.gear_factors = in.readVector<double>();
  s.sample.mass_factors = in.readVector<double>();
  s.sample.action_delay = in.read<int32_t>();
  const auto positive = [](double f) { return std::isfinite(f) && f > 0.0; };
  if (!positive(s.sample.viscosity_factor) || !positive(s.sample.density_factor))
    in.fail("domain randomization: fluid factors must be finite and positive");
  if (s.sample.gear_factors.size() != sample_.gear_factors.size() ||
      s.sample.mass_factors.size() != sample_.mass_factors.size())
    in.fail("domain randomization: " + std::to_string(s.sample.gear_factors.size()) + " motor and " +
            std::to_string(s.sample.mass_factors.size()) + " link factors, this model has " +
            std::to_string(sample_.gear_factors.size()) + " and " + std::to_string(sample_.mass_factors.size()));
  for (const std::vector<double>* factors : {&s.sample.gear_factors, &s.sample.mass_factors})
    for (double f : *factors)
      if (!positive(f))
        in.fail("domain randomization: a motor or link factor is " + std::to_string(f));
  if (s.sample.action_delay < 0 || s.sample.action_delay > params_.dr_action_delay_max)
    in.fail("domain randomization: an action delay of " + std::to_string(s.sample.action_delay) +
            " periods, this env allows 0 to " + std::to_string(params_.dr_action_delay_max));
  for (int k = 0; k < s.sample.action_delay; ++k)
  {
    Eigen::VectorXd a(nu_);
    in.readMatrix(a);
    if (!a.allFinite())
      in.fail("domain randomization: a pending action is not finite");
    s.pending.push_back(std::move(a));
  }
  s.noise.resize(noise_.size());
  in.readMatrix(s.noise);
  if (!s.noise.allFinite())
    in.fail("domain randomization: the observation noise is not finite");
  in.readRng(s.rng);
  return s;
}

void DomainRandomizer::apply(const State& state, mjModel* m, mjData* d)
{
  sample_ = state.sample;
  pending_ = state.pending;
  noise_ = state.noise;
  rng_ = state.rng;
  writeModel(m, d);
}

}  // namespace snake_rl::env
