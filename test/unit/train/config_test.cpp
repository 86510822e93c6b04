// The YAML binding: strict keys and types, overrides, the run config's sections.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "snake_rl/env/swimmer_params.h"
#include "snake_rl/train/config.h"
#include "snake_rl/train/run_config.h"
#include "snake_rl/train/session.h"

using namespace snake_rl;
using namespace snake_rl::train;

namespace
{
struct ToyConfig
{
  double gamma = 0.99;
  int batch_size = 32;
  uint64_t steps = 10;
  bool dueling = false;
  std::string mode = "learned";
  std::vector<int> hidden{64, 64};

  template <class V>
  void visit(V& v)
  {
    v("gamma", gamma, "discount");
    v("batch_size", batch_size, "batch");
    v("steps", steps, "steps");
    v("dueling", dueling, "dueling head");
    v("mode", mode, "std mode");
    v("hidden", hidden, "hidden sizes");
  }
};

std::string errorOf(const std::string& yaml)
{
  ToyConfig cfg;
  try
  {
    readFields(YAML::Load(yaml), cfg, "agent");
  }
  catch (const ConfigError& e)
  {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Config, ReadsEveryTypeAndKeepsDefaultsForAbsentKeys)
{
  ToyConfig cfg;
  readFields(YAML::Load("{gamma: 0.5, dueling: true, mode: normal, hidden: [20, 20, 10]}"), cfg, "agent");
  EXPECT_EQ(cfg.gamma, 0.5);
  EXPECT_TRUE(cfg.dueling);
  EXPECT_EQ(cfg.mode, "normal");
  EXPECT_EQ(cfg.hidden, (std::vector<int>{20, 20, 10}));
  EXPECT_EQ(cfg.batch_size, 32);
}

TEST(Config, UnknownKeyIsAnErrorNamingTheKey)
{
  const std::string e = errorOf("{gama: 0.5}");
  EXPECT_NE(e.find("agent.gama"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key"), std::string::npos) << e;
}

TEST(Config, WrongTypesAreErrorsNamingTheKey)
{
  EXPECT_NE(errorOf("{gamma: abc}").find("agent.gamma: expected a number"), std::string::npos);
  EXPECT_NE(errorOf("{batch_size: 1.5}").find("agent.batch_size: expected an integer"), std::string::npos);
  EXPECT_NE(errorOf("{steps: -3}").find("agent.steps: expected a non-negative integer"), std::string::npos);
  EXPECT_NE(errorOf("{dueling: maybe}").find("agent.dueling: expected a boolean"), std::string::npos);
  EXPECT_NE(errorOf("{hidden: 64}").find("agent.hidden: expected a list"), std::string::npos);
  EXPECT_NE(errorOf("{hidden: [64, x]}").find("agent.hidden[1]"), std::string::npos);
  EXPECT_NE(errorOf("{gamma: [1, 2]}").find("agent.gamma"), std::string::npos);
  EXPECT_NE(errorOf("[1, 2]").find("expected a map"), std::string::npos);
}

TEST(Config, WrittenFieldsReadBackToTheSameValues)
{
  ToyConfig a;
  a.gamma = 0.1 + 0.2;  // not representable in short decimal: checks the precision of the writer
  a.hidden = {7};
  a.mode = "fixed";
  YAML::Emitter out;
  writeFields(out, a);
  ToyConfig b;
  readFields(YAML::Load(out.c_str()), b, "agent");
  EXPECT_EQ(b.gamma, a.gamma);
  EXPECT_EQ(b.hidden, a.hidden);
  EXPECT_EQ(b.mode, a.mode);
}

TEST(Config, OverridesSetNestedKeysAndParseValuesAsYaml)
{
  YAML::Node root = YAML::Load("{algorithm: ppo, agent: {gamma: 0.9}}");
  applyOverride(root, "agent.gamma=0.999");
  applyOverride(root, "agent.hidden=[32, 32]");
  applyOverride(root, "trainer.total_steps=5000");
  EXPECT_EQ(root["agent"]["gamma"].as<double>(), 0.999);
  EXPECT_EQ(root["agent"]["hidden"].size(), 2u);
  EXPECT_EQ(root["trainer"]["total_steps"].as<int>(), 5000);
  EXPECT_THROW(applyOverride(root, "agent.gamma"), ConfigError);
  EXPECT_THROW(applyOverride(root, "=3"), ConfigError);
  EXPECT_THROW(applyOverride(root, "algorithm.x=3"), ConfigError);  // algorithm is a scalar, not a section
}

TEST(RunConfig, RejectsUnknownSectionsAlgorithmsAndBadTrainerKeys)
{
  EXPECT_THROW(parseRunConfig(YAML::Load("{algorithm: ppo, env: swimmer, trainr: {}}"), "t"), ConfigError);
  EXPECT_THROW(parseRunConfig(YAML::Load("{algorithm: a2c, env: swimmer}"), "t"), ConfigError);
  try
  {
    parseRunConfig(YAML::Load("{algorithm: ppo, env: swimmer, trainer: {total_step: 5}}"), "t");
    FAIL() << "no throw";
  }
  catch (const ConfigError& e)
  {
    EXPECT_NE(std::string(e.what()).find("trainer.total_step"), std::string::npos) << e.what();
  }
  const RunConfig cfg =
      parseRunConfig(YAML::Load("{algorithm: ddpg, env: pendulum, trainer: {total_steps: 7}, env_options: "
                                "{viscosity: 0.2}}"),
                     "t");
  EXPECT_EQ(cfg.trainer.total_steps, 7u);
  EXPECT_EQ(cfg.env_options.swimmer.viscosity, 0.2);
}

TEST(RunConfig, YamlSyntaxErrorNamesTheSourceAndLine)
{
  try
  {
    parseYaml("a: 1\nb: [1, 2\n", "my.yaml");
    FAIL() << "no throw";
  }
  catch (const ConfigError& e)
  {
    // The flow list opened on line 2 is still open when the text ends, on line 3: yaml-cpp reports the end.
    EXPECT_NE(std::string(e.what()).find("my.yaml: YAML syntax error at line 3"), std::string::npos) << e.what();
  }
  try
  {
    parseYaml("a: 1\nb: 2\n  c: 3\n", "other.yaml");  // a bad indentation on line 3
    FAIL() << "no throw";
  }
  catch (const ConfigError& e)
  {
    EXPECT_NE(std::string(e.what()).find("other.yaml: YAML syntax error at line 3"), std::string::npos) << e.what();
  }
}

TEST(RunConfig, AKeyThatIsAMapOrAListIsAConfigErrorNamingWhereItIs)
{
  // Found by fuzz/config_fuzzer: "? gamma: 0.99" (a complex key: the map {gamma: 0.99} as a key) in a config file
  // ended the program with yaml-cpp's bad conversion instead of a ConfigError.
  const std::string text = "algorithm: dqn\nenv: cartpole\n? gamma: 0.99\n";
  try
  {
    parseRunConfig(parseYaml(text, "my.yaml"), "my.yaml");
    FAIL() << "no throw";
  }
  catch (const ConfigError& e)
  {
    EXPECT_NE(std::string(e.what()).find("my.yaml: a key must be a name, got a map at line 3"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(parseRunConfig(YAML::Load("{algorithm: dqn, env: cartpole, trainer: {? [a, b]: 1}}"), "t"), ConfigError);
  const std::string e = errorOf("{gamma: 0.5, ? [1, 2]: 3}");
  EXPECT_NE(e.find("agent: a key must be a name, got a list"), std::string::npos) << e;
}

TEST(RunConfig, AnObservationHistoryOutOfRangeOrOnDiscreteActionsIsAConfigError)
{
  EXPECT_THROW(parseRunConfig(YAML::Load("{algorithm: ppo, env: pendulum, env_options: {history: 65}}"), "t"),
               ConfigError);
  EXPECT_THROW(parseRunConfig(YAML::Load("{algorithm: ppo, env: pendulum, env_options: {history: -1}}"), "t"),
               ConfigError);
  const RunConfig cartpole =
      parseRunConfig(YAML::Load("{algorithm: dqn, env: cartpole, env_options: {history: 2}}"), "t");
  try
  {
    makeEnv(cartpole, 0);
    FAIL() << "no throw";
  }
  catch (const ConfigError& e)
  {
    EXPECT_NE(std::string(e.what()).find("env_options.history"), std::string::npos) << e.what();
  }
  const RunConfig pendulum =
      parseRunConfig(YAML::Load("{algorithm: ppo, env: pendulum, env_options: {history: 2}}"), "t");
  EXPECT_EQ(makeEnv(pendulum, 0)->observationSpace().dim(), 3 * 3 + 2);
}

TEST(RunConfig, APrivilegedFluidIsForPposCriticOnASwimmerInTheFluid)
{
  const auto message_of = [](const std::string& yaml)
  {
    try
    {
      const RunConfig run = parseRunConfig(YAML::Load(yaml), "t");
      const env::EnvPtr e = makeEnv(run, 0);
      makeAgent(run, e->observationSpace(), e->actionSpace(), 0);
    }
    catch (const std::exception& e)
    {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message_of("{algorithm: ppo, env: pendulum, env_options: {privileged_fluid: true}}")
                .find("env_options.privileged_fluid: pendulum has no fluid"),
            std::string::npos);
  const std::string ground = message_of(
      "{algorithm: ppo, env: swimmer, env_options: {privileged_fluid: true, medium: ground, timestep: 0.001, "
      "frame_skip: 40}}");
  EXPECT_NE(ground.find("privileged_fluid"), std::string::npos) << ground;
  EXPECT_NE(ground.find("ground"), std::string::npos) << ground;
  EXPECT_NE(
      message_of("{algorithm: ddpg, env: swimmer, env_options: {privileged_fluid: true}}").find("only ppo's critic"),
      std::string::npos);
  EXPECT_EQ(message_of("{algorithm: ppo, env: swimmer, env_options: {privileged_fluid: true, history: 1}}"),
            "no error");
  const RunConfig run = parseRunConfig(
      YAML::Load("{algorithm: ppo, env: swimmer, env_options: {privileged_fluid: true, history: 1}}"), "t");
  const env::EnvPtr e = makeEnv(run, 0);
  EXPECT_EQ(e->observationSpace().dim(), 8 * 2 + 2 + 2);
  EXPECT_EQ(e->observationSpace().privileged, 2);
}

namespace
{
std::string readFile(const std::string& path)
{
  std::ifstream file(path);
  EXPECT_TRUE(file.good()) << path;
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

/// The fields a learner checks against its ROS sim (policy_node.cpp), as text.
std::map<std::string, std::string> simFields(const env::SwimmerParams& p, int max_episode_steps)
{
  std::map<std::string, std::string> values = env::taskFieldText(p);
  values["timestep"] = std::to_string(p.timestep);
  values["frame_skip"] = std::to_string(p.frame_skip);
  values["max_episode_steps"] = std::to_string(max_episode_steps);
  return values;
}
}  // namespace

// What `roslaunch snake_rl train.launch algorithm:=A task:=T medium:=M actuation:=U` starts must agree with the config
// it picks, or the policy node refuses to start. The sim's side as launch/train.launch and launch/sim.launch build
// it: task, medium, actuation and heading_observation from the args, max_episode_steps 2000 for the goal task and
// 1000 otherwise, then the sim_params file (config/sim_ground.yaml on the ground, config/sim_goal.yaml for goals).
TEST(ShippedConfigs, EachTrainLaunchCombinationStartsASimThatMatchesItsConfig)
{
  struct Case
  {
    const char* config;
    const char* algorithm;
    const char* task;
    const char* medium;
    const char* actuation;
  };
  const std::string dir = std::string(SNAKE_RL_SOURCE_DIR) + "/config/";
  for (const Case& c : {Case{"ppo_swimmer.yaml", "ppo", "forward", "fluid", "torque"},
                        Case{"ddpg_swimmer.yaml", "ddpg", "forward", "fluid", "torque"},
                        Case{"wave_swimmer.yaml", "wave", "forward", "fluid", "torque"},
                        Case{"ppo_swimmer_velocity.yaml", "ppo", "velocity", "fluid", "torque"},
                        Case{"steer_wave_swimmer_velocity.yaml", "steer_wave", "velocity", "fluid", "torque"},
                        Case{"ppo_swimmer_goal.yaml", "ppo", "goal", "fluid", "torque"},
                        Case{"steer_wave_swimmer_goal.yaml", "steer_wave", "goal", "fluid", "torque"},
                        Case{"ppo_swimmer_servo.yaml", "ppo", "forward", "fluid", "position"},
                        Case{"ppo_swimmer_ground.yaml", "ppo", "forward", "ground", "torque"},
                        Case{"wave_swimmer_ground.yaml", "wave", "forward", "ground", "torque"},
                        Case{"ppo_swimmer_ground_servo.yaml", "ppo", "forward", "ground", "position"}})
  {
    const RunConfig run = parseRunConfig(parseYaml(readFile(dir + c.config), c.config), c.config);
    const env::SwimmerParams& p = run.env_options.swimmer;
    EXPECT_EQ(p.task, c.task) << c.config;
    const int run_steps =
        run.env_options.max_episode_steps < 0 ? p.max_episode_steps : run.env_options.max_episode_steps;

    const std::string task = c.task;
    const std::string medium = c.medium;
    std::string sim_text = "algorithm: ppo\nenv: swimmer\nenv_options:\n";
    sim_text += "  task: " + task + "\n  medium: " + medium + "\n  actuation: " + std::string(c.actuation) + "\n";
    sim_text += std::string("  heading_observation: ") +
                (std::string(c.algorithm) == "ddpg" && task == "forward" ? "sincos" : "raw") + "\n";
    const std::string sim_params = medium == "ground" ? "sim_ground.yaml" : (task == "goal" ? "sim_goal.yaml" : "");
    if (!sim_params.empty())
    {
      std::istringstream lines(readFile(dir + sim_params));
      for (std::string line; std::getline(lines, line);)
        if (!line.empty() && line[0] != '#')
          sim_text += "  " + line + "\n";
    }
    const RunConfig sim = parseRunConfig(parseYaml(sim_text, sim_params), sim_params);
    const auto want = simFields(p, run_steps);
    const auto got = simFields(sim.env_options.swimmer, task == "goal" ? 2000 : 1000);
    for (const auto& [key, value] : want)
      EXPECT_EQ(got.at(key), value) << c.config << ": the sim train.launch starts has " << key << " " << got.at(key)
                                    << (sim_params.empty() ? "" : " (with config/" + sim_params + ")");
  }
}

// Every shipped swimmer config trains and evaluates with its algorithm, a few hundred steps of it, on the robot
// it is shipped for: a key that the env or agent refuses only once it runs (an observation of the wrong size,
// an agent that cannot act on it) fails here with the config's name.
TEST(ShippedConfigs, EachTrainsAFewStepsAndEvaluatesWithItsAlgorithm)
{
  namespace fs = std::filesystem;
  const std::string dir = std::string(SNAKE_RL_SOURCE_DIR) + "/config/";
  const std::pair<const char*, const char*> cases[] = {
      {"ppo_swimmer.yaml", "ppo"},
      {"ddpg_swimmer.yaml", "ddpg"},
      {"wave_swimmer.yaml", "wave"},
      {"ppo_swimmer_velocity.yaml", "ppo"},
      {"steer_wave_swimmer_velocity.yaml", "steer_wave"},
      {"ppo_swimmer_goal.yaml", "ppo"},
      {"steer_wave_swimmer_goal.yaml", "steer_wave"},
      {"ppo_swimmer_servo.yaml", "ppo"},
      {"ppo_swimmer_changing_water.yaml", "ppo"},
      {"ppo_swimmer_ground.yaml", "ppo"},
      {"wave_swimmer_ground.yaml", "wave"},
      {"ppo_swimmer_ground_servo.yaml", "ppo"},
  };
  for (const auto& [config, algorithm] : cases)
  {
    SCOPED_TRACE(config);
    const std::string out =
        (fs::temp_directory_path() / ("snake_rl_shipped_" + std::to_string(getpid()) + "_" + config)).string();
    fs::remove_all(out);
    SessionOptions o;
    o.algorithm = algorithm;
    o.env = "swimmer";
    o.config_path = dir + config;
    o.total_steps = 300;
    o.seed = 1;
    o.out = out;
    o.overrides = {"trainer.eval_every=0", "trainer.eval_episodes=1", "env_options.max_episode_steps=100"};
    try
    {
      Session s(o);
      s.trainer().run();
      EXPECT_EQ(s.trainer().state().step, 300u);
      EXPECT_TRUE(std::isfinite(s.finish().mean_return));
    }
    catch (const std::exception& e)
    {
      ADD_FAILURE() << config << " with " << algorithm << ": " << e.what();
    }
    fs::remove_all(out);
  }
}
