// Checkpoint files: one self-checking file per checkpoint (magic, format version, kind, size, CRC-32) that
// holds the run's spec (algorithm, env, seed, effective config) and everything to continue it exactly
// (trainer counters and in-flight episode, env state, agent state). Written atomically.
#pragma once

#include <cstdint>
#include <string>

namespace snake_rl::env
{
class Env;
}
namespace snake_rl::rl
{
class Agent;
}
namespace snake_rl::train
{
class Trainer;

constexpr uint32_t kCheckpointVersion = 3;        // 3: each env's state length-prefixed (skippable)
constexpr uint32_t kOldestCheckpointVersion = 2;  // 2: parallel envs (per-env trainer state), still read

/// What a run is: enough to rebuild its env, agent and trainer from nothing.
struct RunSpec
{
  std::string algorithm;
  std::string env;
  uint64_t seed = 0;
  std::string config_yaml;  // the effective config (every key, defaults filled in)
  int observation_dim = 0;
  int action_dim = 0;
};

/// Writes spec + trainer state to `path` (temp file, fsync, rename). Without `include_replay` the agent's replay
/// buffer is left out whatever trainer.save_replay says (a policy to evaluate or deploy, resumable with an
/// empty buffer).
void saveCheckpoint(const std::string& path, const RunSpec& spec, const Trainer& trainer, bool include_replay = true);

/// Reads and verifies a checkpoint file and returns its spec; the payload stays in `payload_out` (if given)
/// for loadCheckpointInto(). Throws SerializationError / IoError naming the path.
RunSpec readCheckpointSpec(const std::string& path, std::string* payload_out = nullptr);

/// Loads the state of a verified payload into `trainer`, which must have been built from the same spec.
/// Throws on mismatch; a trainer that threw may be half-loaded, so load into a fresh one and swap.
/// `skip_env_states`: leave the training envs as they are (for evaluation and deploy, which need the agent only,
/// and may run on other envs than the run trained on, e.g. in-process instead of a sim over ROS); needs format 3.
void loadCheckpointInto(const std::string& payload, const std::string& path, Trainer& trainer,
                        bool skip_env_states = false);

/// Loads the agent of a verified payload into `agent`, built from the same spec, without a trainer (deploy):
/// the trainer's counters and the training envs' states are read and dropped (`scratch_env`, an env of the run's
/// kind, reads format 2's inline states). Throws on mismatch, like loadCheckpointInto().
void loadCheckpointAgent(const std::string& payload, const std::string& path, rl::Agent& agent, env::Env& scratch_env);

}  // namespace snake_rl::train
