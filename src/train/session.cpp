// Training sessions: config resolution, construction, checkpoints.
#include "snake_rl/train/session.h"

#include <algorithm>
#include <filesystem>
#include <utility>
#include <vector>

#include "snake_rl/common/file_io.h"
#include "snake_rl/train/config.h"

namespace snake_rl::train
{
namespace fs = std::filesystem;

namespace
{
/// Merges `overlay` into `base`, map by map (scalars and lists replace).
void mergeYaml(YAML::Node base, const YAML::Node& overlay, const std::string& where)
{
  if (!overlay || overlay.IsNull())
    return;
  for (const auto& kv : overlay)
  {
    const std::string key = keyName(kv.first, where);
    if (kv.second.IsMap() && base[key] && base[key].IsMap())
      mergeYaml(base[key], kv.second, where);
    else
      base[key] = kv.second;
  }
}

RunConfig resolveConfig(const SessionOptions& o, const RunSpec* resumed)
{
  YAML::Node root;
  std::string source;
  if (resumed)
  {
    root = parseYaml(resumed->config_yaml, "checkpoint config");
    source = "checkpoint config";
  }
  else
  {
    if (o.algorithm.empty() || o.env.empty())
      throw InvalidArgument("an algorithm and an env are required");
    const std::string path = o.config_path.empty() ? defaultConfigPath(o.algorithm, o.env) : o.config_path;
    root = path.empty() ? YAML::Node(YAML::NodeType::Map) : parseYaml(readFile(path), path);
    source = path.empty() ? "built-in defaults" : path;
    if (!root.IsMap() && !root.IsNull())
      throw ConfigError(source + ": expected a map at the top level");
    if (root.IsNull())
      root = YAML::Node(YAML::NodeType::Map);
  }
  if (!o.config_text.empty())
  {
    const YAML::Node extra = parseYaml(o.config_text, "config overrides");
    if (!extra.IsNull() && !extra.IsMap())
      throw ConfigError("config overrides: expected a map");
    mergeYaml(root, extra, "config overrides");
  }
  for (const auto& s : o.overrides)
    applyOverride(root, s);
  for (const auto* key : {"algorithm", "env"})
  {
    const bool is_env = std::string(key) == "env";
    const std::string& cli = is_env ? o.env : o.algorithm;
    if (cli.empty())
      continue;
    // A swimmer config drives any snake URDF: the default config of a URDF env is the swimmer's, and an
    // explicit swimmer config may be pointed at a URDF too.
    const bool urdf_on_swimmer_config = is_env && root[key] && root[key].IsScalar() &&
                                        root[key].Scalar() == "swimmer" && cli != "swimmer" && cli.size() > 5 &&
                                        cli.compare(cli.size() - 5, 5, ".urdf") == 0;
    if (root[key] && root[key].IsScalar() && root[key].Scalar() != cli && !urdf_on_swimmer_config)
      throw ConfigError(source + ": " + key + " is '" + root[key].Scalar() + "' but '" + cli + "' was asked for");
    root[key] = cli;
  }
  RunConfig cfg = parseRunConfig(root, source);
  if (cfg.algorithm.empty() || cfg.env.empty())
    throw ConfigError(source + ": algorithm and env must be set");
  if (o.total_steps)
  {
    cfg.trainer.total_steps = *o.total_steps;
    if (!o.total_episodes)
      cfg.trainer.total_episodes = 0;
  }
  if (o.total_episodes)
  {
    cfg.trainer.total_episodes = *o.total_episodes;
    if (!o.total_steps)
      cfg.trainer.total_steps = 0;
  }
  if (o.checkpoint_every)
    cfg.trainer.checkpoint_every = *o.checkpoint_every;
  return cfg;
}
}  // namespace

Session::Session(const SessionOptions& options)
{
  std::string payload;
  RunSpec resumed;
  if (!options.resume.empty())
  {
    resumed = readCheckpointSpec(options.resume, &payload);
    if (!options.algorithm.empty() && options.algorithm != resumed.algorithm)
      throw InvalidArgument("checkpoint '" + options.resume + "' is a " + resumed.algorithm + " run, not " +
                            options.algorithm);
  }
  config_ = resolveConfig(options, options.resume.empty() ? nullptr : &resumed);
  spec_.algorithm = config_.algorithm;
  spec_.env = config_.env;
  spec_.seed = options.resume.empty() ? options.seed : resumed.seed;
  env_factory_ = options.env_factory;

  // Build once to learn the dims and the agent's effective config, then write the run directory.
  {
    env::EnvPtr probe = makeEnv(config_, spec_.seed);
    std::string agent_yaml;
    makeAgent(config_, probe->observationSpace(), probe->actionSpace(), spec_.seed, &agent_yaml);
    spec_.config_yaml = config_.toYaml(agent_yaml);
    spec_.observation_dim = probe->observationSpace().dim();
    spec_.action_dim = probe->actionSpace().isDiscrete() ? probe->actionSpace().n : probe->actionSpace().dim();
  }
  trainer_ = buildTrainer();
  if (!options.resume.empty())
  {
    if (resumed.observation_dim != spec_.observation_dim || resumed.action_dim != spec_.action_dim)
      throw SerializationError(options.resume + ": checkpoint dims do not match the env");
    loadCheckpointInto(payload, options.resume, *trainer_);
  }
  if (options.out.empty())
    throw InvalidArgument("an output directory (--out) is required");
  dir_ = std::make_unique<RunDirectory>(options.out, options.force);
  dir_->writeConfig(spec_.config_yaml);
  attachHooks();
}

TrainerEnvs makeTrainerEnvs(const RunConfig& config, const RunConfig& eval_config, uint64_t seed, uint64_t eval_seed,
                            bool interleaved_evaluation,
                            const std::function<env::EnvPtr(const RunConfig&, int)>& factory)
{
  if (config.trainer.num_envs < 1 || config.trainer.num_envs > rl::kMaxParallelEnvs)
    throw ConfigError("trainer.num_envs: must lie in [1, " + std::to_string(rl::kMaxParallelEnvs) + "], got " +
                      std::to_string(config.trainer.num_envs));
  if (config.trainer.threads < 0)
    throw ConfigError("trainer.threads: must be >= 0 (0: one per env), got " + std::to_string(config.trainer.threads));
  TrainerEnvs envs;
  for (int i = 0; i < config.trainer.num_envs; ++i)
  {
    env::EnvPtr e = factory ? factory(config, i) : makeEnv(config, seed + static_cast<uint64_t>(i));
    if (!e)
      throw InvalidArgument("the env factory returned no env for env " + std::to_string(i));
    if (factory)
      e = wrapForPolicy(config, std::move(e));
    envs.train.push_back(std::move(e));
  }
  const int eval_count = interleaved_evaluation ? resolvedThreads(config.trainer) : 1;
  for (int j = 0; j < eval_count; ++j)
    envs.eval.push_back(makeEnv(eval_config, eval_seed + static_cast<uint64_t>(j)));
  return envs;
}

std::unique_ptr<Trainer> Session::buildTrainer() const
{
  // The agent first: whether its evaluation episodes may interleave decides how many evaluation envs to build.
  const env::EnvPtr probe = makeEnv(config_, spec_.seed);
  rl::AgentPtr agent = makeAgent(config_, probe->observationSpace(), probe->actionSpace(), spec_.seed);
  TrainerEnvs envs = makeTrainerEnvs(config_, config_, spec_.seed, spec_.seed + kEvalSeedOffset,
                                     agent->interleavedEvaluation(), env_factory_);
  return std::make_unique<Trainer>(std::move(envs.train), std::move(envs.eval), std::move(agent), config_.trainer,
                                   spec_.seed, spec_.seed + kEvalSeedOffset);
}

void Session::attachHooks()
{
  trainer_->on_episode = [this](const EpisodeRecord& rec)
  {
    dir_->logEpisode(rec);
    dir_->logMetrics(rec.step, trainer_->agent().metrics());
  };
  trainer_->on_evaluation = [this](const EvalResult& r)
  {
    dir_->logEvaluation(r);
    if (r.best && trainer_->config().keep_best)
      train::saveCheckpoint(dir_->checkpointPath("best"), spec_, *trainer_, false);
  };
  trainer_->on_checkpoint_due = [this](uint64_t step)
  {
    saveCheckpoint("step_" + std::to_string(step));
    pruneCheckpoints();
  };
}

std::string Session::saveCheckpoint(const std::string& name) const
{
  std::string path = dir_->checkpointPath(name);
  train::saveCheckpoint(path, spec_, *trainer_);
  return path;
}

void Session::pruneCheckpoints() const
{
  const int keep = trainer_->config().keep_checkpoints;
  if (keep <= 0)
    return;
  // step_<N>.ckpt, newest (largest N) first; final, interrupted and named ones are never touched.
  std::vector<std::pair<uint64_t, fs::path>> periodic;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fs::path(dir_->path()) / "checkpoints", ec))
  {
    const std::string name = e.path().filename().string();
    if (name.size() <= 10 || name.compare(0, 5, "step_") != 0 || name.compare(name.size() - 5, 5, ".ckpt") != 0)
      continue;
    const std::string digits = name.substr(5, name.size() - 10);
    if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos)
      continue;
    periodic.emplace_back(std::stoull(digits), e.path());
  }
  std::sort(periodic.begin(), periodic.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  for (size_t k = static_cast<size_t>(keep); k < periodic.size(); ++k)
    fs::remove(periodic[k].second, ec);
}

void Session::loadCheckpoint(const std::string& path)
{
  std::string payload;
  const RunSpec other = readCheckpointSpec(path, &payload);
  if (other.algorithm != spec_.algorithm)
    throw SerializationError(path + ": holds a " + other.algorithm + " agent, this run is " + spec_.algorithm);
  if (other.observation_dim != spec_.observation_dim || other.action_dim != spec_.action_dim)
    throw SerializationError(path + ": dimensions (obs " + std::to_string(other.observation_dim) + ", act " +
                             std::to_string(other.action_dim) + ") do not match this run's (obs " +
                             std::to_string(spec_.observation_dim) + ", act " + std::to_string(spec_.action_dim) + ")");
  std::unique_ptr<Trainer> fresh = buildTrainer();
  loadCheckpointInto(payload, path, *fresh);
  fresh->mutableConfig() = trainer_->config();
  trainer_ = std::move(fresh);
  attachHooks();
}

EvalResult Session::finish()
{
  EvalResult result = trainer_->evaluate(std::max(1, trainer_->config().eval_episodes), true);
  if (result.interrupted)
    return result;  // the owner saves what it needs (the CLI: interrupted.ckpt)
  dir_->logEvaluation(result);
  saveCheckpoint("final");
  return result;
}

std::unique_ptr<Trainer> loadTrainerForEvaluation(const std::string& checkpoint, const std::string& env_override,
                                                  uint64_t eval_seed, RunSpec* spec_out, int threads,
                                                  const std::vector<std::string>& env_overrides)
{
  std::string payload;
  const RunSpec spec = readCheckpointSpec(checkpoint, &payload);
  const YAML::Node root = parseYaml(spec.config_yaml, checkpoint + " (config)");
  RunConfig config = parseRunConfig(root, checkpoint);
  if (threads > 0)
    config.trainer.threads = threads;
  const env::EnvPtr probe = makeEnv(config, spec.seed);
  RunConfig eval_config = config;
  if (!env_overrides.empty())
  {
    YAML::Node eval_root = YAML::Clone(root);
    for (const std::string& s : env_overrides)
    {
      if (s.rfind("env_options.", 0) != 0)
        throw InvalidArgument("--set '" + s +
                              "': an evaluation changes env_options.* only (the agent is the "
                              "checkpoint's)");
      applyOverride(eval_root, s);
    }
    eval_config = parseRunConfig(eval_root, checkpoint + " with --set");
    eval_config.trainer = config.trainer;
  }
  if (!env_override.empty())
    eval_config.env = env_override;
  rl::AgentPtr agent = makeAgent(config, probe->observationSpace(), probe->actionSpace(), spec.seed);
  TrainerEnvs envs = makeTrainerEnvs(config, eval_config, spec.seed, eval_seed, agent->interleavedEvaluation());
  const env::Env& eval_env = *envs.eval.front();
  if (eval_env.observationSpace().dim() != probe->observationSpace().dim() ||
      eval_env.actionSpace().dim() != probe->actionSpace().dim())
    throw InvalidArgument((env_override.empty() ? std::string("the env under --set") : "env '" + env_override + "'") +
                          " has other dimensions than the checkpoint's env '" + spec.env + "'");
  auto trainer = std::make_unique<Trainer>(std::move(envs.train), std::move(envs.eval), std::move(agent),
                                           config.trainer, spec.seed, eval_seed);
  // The agent is what an evaluation needs; the training envs' states are skipped, so a run trained through a
  // sim over ROS evaluates (and deploys) on the in-process env.
  loadCheckpointInto(payload, checkpoint, *trainer, true);
  trainer->setEvalSeed(eval_seed);
  if (spec_out)
    *spec_out = spec;
  return trainer;
}

}  // namespace snake_rl::train
