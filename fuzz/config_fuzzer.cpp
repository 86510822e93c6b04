// libFuzzer target: the bytes as a run config's YAML text (include/snake_rl/train/config.h, run_config.h), as
// `train --config FILE` reads it. Bad input must raise a snake_rl::Error (ConfigError, InvalidArgument, ...).
//
// Lines "#set KEY=VALUE" (YAML comments) are also applied as --set overrides (applyOverride), in order, to a top
// level that is a map (as Session makes sure) before the config is read. A config that reads is built as Session
// builds it: the env (built-in envs only: the fuzzer reads no URDF path) and the agent (makeAgent, within the
// fuzzers' budget: fuzz_util.h), then one reset and one step. Its effective config (RunConfig::toYaml, what
// OUT/config.yaml and every checkpoint hold) must read back and build the same agent: a config that does not
// round-trip is a finding.
#include <cstdint>
#include <sstream>
#include <string>

#include "fuzz_util.h"

namespace
{
using namespace snake_rl;

const char* const kSource = "fuzz.yaml";

/// Builds env and agent of `config`; returns the agent's effective section, or nothing (false) when the config
/// is out of the fuzzer's scope.
bool build(const train::RunConfig& config, std::string* agent_yaml)
{
  if (!fuzz::isBuiltinEnv(config.env) || !fuzz::agentFitsBudget(config, 64, 16))
    return false;
  const env::EnvPtr e = train::makeEnv(config, 1);
  const rl::AgentPtr agent = train::makeAgent(config, e->observationSpace(), e->actionSpace(), 1, agent_yaml);
  const Eigen::VectorXd obs = e->reset(1);
  agent->episodeStart(0);
  const Eigen::VectorXd action = agent->act(obs);
  const env::StepResult r = e->step(action);
  agent->observe(rl::singleEnvStep(obs, action, r.reward, r.observation, r.terminated, r.truncated));
  return true;
}
}  // namespace

// libFuzzer's entry point, named by libFuzzer.
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)  // NOLINT(readability-identifier-naming)
{
  const std::string text = fuzz::bytesOf(data, size);
  train::RunConfig config;
  std::string agent_yaml;
  try
  {
    YAML::Node root = train::parseYaml(text, kSource);
    // As Session reads a config file: a map, or nothing (all defaults), before the overrides apply.
    if (!root.IsMap() && !root.IsNull())
      return 0;
    if (root.IsNull())
      root = YAML::Node(YAML::NodeType::Map);
    std::istringstream lines(text);
    for (std::string line; std::getline(lines, line);)
      if (line.rfind("#set ", 0) == 0)
        train::applyOverride(root, line.substr(5));
    config = train::parseRunConfig(root, kSource);
    if (config.algorithm.empty() || !build(config, &agent_yaml))
      return 0;
  }
  catch (const Error&)
  {
    return 0;
  }
  // The effective config must read back.
  const std::string effective = config.toYaml(agent_yaml);
  try
  {
    const train::RunConfig again = train::parseRunConfig(train::parseYaml(effective, "effective config"), "effective");
    std::string agent_yaml_again;
    build(again, &agent_yaml_again);
    if (agent_yaml_again != agent_yaml)
      fuzz::violated("the effective agent section changed on reading it back:\n" + agent_yaml + "\n---\n" +
                     agent_yaml_again);
  }
  catch (const Error& e)
  {
    fuzz::violated(std::string("the effective config does not read back: ") + e.what() + "\n" + effective);
  }
  return 0;
}
