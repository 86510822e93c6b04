// DDPG's networks as a DdpgConfig describes them: a tanh actor, a critic whose action joins at its second layer, and
// the paper's small uniform init of both final layers.
#pragma once

#include "snake_rl/common/random.h"
#include "snake_rl/nn/dense.h"
#include "snake_rl/nn/mlp.h"
#include "snake_rl/rl/ddpg_config.h"

namespace snake_rl::rl
{
/// obs -> agent.actor_hidden... -> act, `hidden` activations, a tanh output (scaled to the action box by the agent).
nn::MlpConfig ddpgActorNetwork(const DdpgConfig& c, int obs_dim, int act_dim, nn::Activation hidden);

/// obs -> agent.critic_hidden... -> 1, the action entering at the second layer ("actions were not included until
/// the 2nd hidden layer of Q"), an identity output.
nn::MlpConfig ddpgCriticNetwork(const DdpgConfig& c, int obs_dim, int act_dim, nn::Activation hidden);

/// The paper's final-layer init: weights and biases in U(-x, x), so the initial policy and Q are near zero.
void initDdpgFinalLayer(nn::Dense<float>& layer, double x, Rng& rng);

}  // namespace snake_rl::rl
