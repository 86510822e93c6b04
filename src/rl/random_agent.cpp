// The uniform random policy.
#include <utility>

#include "snake_rl/rl/random_agent.h"

#include "snake_rl/common/serialization.h"

namespace snake_rl::rl
{
namespace
{
constexpr uint32_t kRandomDomain = 0x726e64U;  // "rnd": the streams of common/random.h's streamSeed
}  // namespace

RandomAgent::RandomAgent(env::Space action_space, uint64_t seed)
  : PerEnvAgent(action_space.dim()),
    action_space_(std::move(action_space)),
    rng_(streamSeed(seed, 0, kRandomDomain)),
    eval_rng_(streamSeed(seed, 1, kRandomDomain))
{
  if (!action_space_.isDiscrete() && !(action_space_.low.allFinite() && action_space_.high.allFinite()))
    throw InvalidArgument("RandomAgent: a box action space needs finite bounds");
}

void RandomAgent::draw(Rng& rng, Eigen::Ref<Eigen::VectorXd> action) const
{
  if (action_space_.isDiscrete())
  {
    action(0) = static_cast<double>(uniformIndex(rng, action_space_.n));
    return;
  }
  for (Eigen::Index i = 0; i < action.size(); ++i)
    action[i] = uniform(rng, action_space_.low[i], action_space_.high[i]);
}

void RandomAgent::actOne(const Column& /*obs*/, bool explore, bool /*training*/, ColumnOut action)
{
  draw(explore ? rng_ : eval_rng_, action);
}

void RandomAgent::observeOne(const Column& /*obs*/, const Column& /*action*/, double /*reward*/,
                             const Column& /*next_obs*/, bool /*terminated*/, bool /*truncated*/)
{
  ++steps_;
}

void RandomAgent::save(BinaryWriter& out, const SaveOptions& /*options*/) const
{
  out.writeTag("random");
  out.write<int32_t>(action_space_.dim());
  out.write<uint64_t>(steps_);
  out.writeRng(rng_);
  out.writeRng(eval_rng_);
}

void RandomAgent::load(BinaryReader& in)
{
  in.expectTag("random");
  const auto dim = in.read<int32_t>();
  if (dim != action_space_.dim())
    in.fail("random agent for " + std::to_string(dim) + " action dims, this one has " +
            std::to_string(action_space_.dim()));
  const auto steps = in.read<uint64_t>();
  Rng rng, eval_rng;
  in.readRng(rng);
  in.readRng(eval_rng);
  steps_ = steps;
  rng_ = rng;
  eval_rng_ = eval_rng;
}

}  // namespace snake_rl::rl
