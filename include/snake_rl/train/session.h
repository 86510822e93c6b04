// A training session: everything a run needs, built from options the CLI or the ROS policy node collects.
// It resolves the config (default file, --config, --set overrides, CLI flags), builds the envs, agent and
// trainer, owns the run directory and its CSV logs, and saves and loads checkpoints. Loading builds a fresh
// trainer and swaps it in only when the whole file loaded, so a bad file leaves the running one untouched.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "snake_rl/train/checkpoint.h"
#include "snake_rl/train/run_config.h"
#include "snake_rl/train/run_directory.h"
#include "snake_rl/train/trainer.h"

namespace snake_rl::train
{
/// A run's evaluation episodes use seeds from seed + kEvalSeedOffset on, far from the training seed's stream.
constexpr uint64_t kEvalSeedOffset = 1000003;

struct SessionOptions
{
  std::string algorithm;                   // required unless resuming
  std::string env;                         // required unless resuming
  std::string config_path;                 // empty: config/<algorithm>_<env>.yaml if it exists
  std::string config_text;                 // YAML overrides as text (the ROS start service), applied after the file
  std::vector<std::string> overrides;      // "section.key=value", applied last
  std::optional<uint64_t> total_steps;     // --steps
  std::optional<uint64_t> total_episodes;  // --episodes
  std::optional<uint64_t> checkpoint_every;
  uint64_t seed = 0;
  std::string out;     // run directory
  bool force = false;  // allow a non-empty run directory
  std::string resume;  // checkpoint to continue from
  /// Builds training env `index` (0 .. trainer.num_envs - 1) instead of makeEnv, e.g. a ROS env driving a
  /// simulator node. Its spaces must equal the in-process env's (the evaluation envs stay in-process).
  std::function<env::EnvPtr(const RunConfig& config, int index)> env_factory;
};

class Session
{
public:
  explicit Session(const SessionOptions& options);

  Trainer& trainer() { return *trainer_; }
  const Trainer& trainer() const { return *trainer_; }
  RunDirectory& directory() { return *dir_; }
  const RunSpec& spec() const { return spec_; }
  const RunConfig& config() const { return config_; }

  /// Saves OUT/checkpoints/<name>.ckpt and returns its path; `name` must be a plain file name.
  std::string saveCheckpoint(const std::string& name) const;
  /// Deletes the periodic checkpoints (step_N.ckpt) beyond the newest trainer.keep_checkpoints (0: keeps all).
  void pruneCheckpoints() const;

  /// Replaces the trainer's state by a checkpoint of the same algorithm and dimensions; on any error the
  /// current trainer is untouched and the error is thrown.
  void loadCheckpoint(const std::string& path);

  /// Runs the final evaluation (logged to evaluations.csv) and writes checkpoints/final.ckpt; an evaluation
  /// the trainer's should_stop interrupted is returned as it is, with nothing logged or written.
  EvalResult finish();

  /// Effective config text as written to OUT/config.yaml.
  const std::string& effectiveConfig() const { return spec_.config_yaml; }

private:
  std::unique_ptr<Trainer> buildTrainer() const;
  void attachHooks();

  RunConfig config_;
  RunSpec spec_;
  std::function<env::EnvPtr(const RunConfig&, int)> env_factory_;
  std::unique_ptr<RunDirectory> dir_;
  std::unique_ptr<Trainer> trainer_;
};

/// Builds a trainer for a checkpoint's spec (optionally on another env of the same dimensions) and loads
/// it; for evaluation without a run directory. `eval_seed` seeds the evaluation episodes; `threads` > 0
/// overrides the checkpoint's trainer.threads (how many evaluation episodes run at once; no effect on results).
/// `env_overrides` ("env_options.key=value", as --set) change the evaluation envs only: another fluid, another
/// command range. Other sections are refused (InvalidArgument), and so is a change of the observation size.
std::unique_ptr<Trainer> loadTrainerForEvaluation(const std::string& checkpoint, const std::string& env_override,
                                                  uint64_t eval_seed, RunSpec* spec_out = nullptr, int threads = 0,
                                                  const std::vector<std::string>& env_overrides = {});

/// The envs of a trainer: config.trainer.num_envs training envs (env i from `factory` if given, else makeEnv
/// with seed + i) and the evaluation envs (as many as the trainer's threads when the agent's evaluation
/// episodes may interleave, else one), from `eval_config`.
struct TrainerEnvs
{
  std::vector<env::EnvPtr> train;
  std::vector<env::EnvPtr> eval;
};
TrainerEnvs makeTrainerEnvs(const RunConfig& config, const RunConfig& eval_config, uint64_t seed, uint64_t eval_seed,
                            bool interleaved_evaluation,
                            const std::function<env::EnvPtr(const RunConfig&, int)>& factory = {});

}  // namespace snake_rl::train
