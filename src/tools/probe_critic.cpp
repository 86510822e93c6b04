// `probe_critic`: how DDPG critics rate states they were not trained on. One deterministic episode of a
// checkpoint's policy gives the states; for each DDPG checkpoint, the mean Q1(s', mu(s')) over them with one
// observation entry shifted by each of a list of values (and the mean action there).
//
//   probe_critic --states CKPT --checkpoint CKPT [--checkpoint CKPT]... [--entry I] [--shifts A,B,...] [--seed S]
#include <exception>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_args.h"
#include "snake_rl/common/error.h"
#include "snake_rl/rl/ddpg_agent.h"
#include "snake_rl/train/config.h"
#include "snake_rl/train/session.h"

namespace
{
const char* const kUsage =
    "usage: probe_critic --states FILE --checkpoint FILE [--checkpoint FILE]... [--entry I] [--shifts A,B,...]\n"
    "                    [--seed S]\n"
    "The states are one deterministic episode (seed S, default 0) of the --states checkpoint's policy. For each\n"
    "--checkpoint (DDPG) it prints the mean of its critic's Q1(s', mu(s')) over those states with observation\n"
    "entry I (default 0: the swimmer's yaw under heading_observation raw) shifted by each value (default\n"
    "-2pi,-pi,-1,0,1,pi,2pi,3pi,4pi), and the actor's mean action there.\n";

std::vector<double> parseList(const std::string& text)
{
  std::vector<double> values;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ','))
  {
    size_t used = 0;
    double v = 0.0;
    try
    {
      v = std::stod(item, &used);
    }
    catch (const std::exception&)
    {
      used = 0;
    }
    if (used != item.size() || item.empty())
      throw snake_rl::InvalidArgument("--shifts expects numbers separated by commas, got '" + text + "'");
    values.push_back(v);
  }
  if (values.empty())
    throw snake_rl::InvalidArgument("--shifts expects at least one number");
  return values;
}
}  // namespace

int main(int argc, char** argv)
{
  using namespace snake_rl;
  std::string states_from;
  std::vector<std::string> checkpoints;
  uint64_t entry = 0;
  uint64_t seed = 0;
  const double pi = 3.14159265358979323846;
  std::vector<double> shifts = {-2 * pi, -pi, -1.0, 0.0, 1.0, pi, 2 * pi, 3 * pi, 4 * pi};
  try
  {
    const bool run =
        tools::Flags()
            .text("--states", states_from)
            .value("--checkpoint",
                   [&checkpoints](const std::string&, const std::string& v) { checkpoints.push_back(v); })
            .count("--entry", entry)
            .count("--seed", seed)
            .value("--shifts", [&shifts](const std::string&, const std::string& v) { shifts = parseList(v); })
            .parse(argc, argv);
    if (!run)
    {
      std::cout << kUsage;
      return 0;
    }
    if (states_from.empty() || checkpoints.empty())
      throw InvalidArgument("--states and at least one --checkpoint are required");
  }
  catch (const Error& e)
  {
    std::cerr << "probe_critic: " << e.what() << "\n" << kUsage;
    return 2;
  }
  try
  {
    train::RunSpec spec;
    const auto source = train::loadTrainerForEvaluation(states_from, "", seed, &spec, 1);
    const train::RunConfig config = train::parseRunConfig(train::parseYaml(spec.config_yaml, states_from), states_from);
    env::EnvPtr e = train::makeEnv(config, seed);
    if (entry >= static_cast<uint64_t>(e->observationSpace().dim()))
      throw InvalidArgument("--entry " + std::to_string(entry) + " is beyond the observation's " +
                            std::to_string(e->observationSpace().dim()) + " entries");
    std::vector<Eigen::VectorXd> states;
    Eigen::VectorXd obs = e->reset(seed);
    source->agent().evaluationEpisodeStart();
    for (;;)
    {
      states.push_back(obs);
      const env::StepResult r = e->step(source->agent().predict(obs, false));
      if (r.terminated || r.truncated)
        break;
      obs = r.observation;
    }
    Eigen::MatrixXf s(states.front().size(), static_cast<Eigen::Index>(states.size()));
    for (size_t k = 0; k < states.size(); ++k)
      s.col(static_cast<Eigen::Index>(k)) = states[k].cast<float>();
    const auto row = static_cast<Eigen::Index>(entry);
    std::cout << states.size() << " states; entry " << entry << " spans " << s.row(row).minCoeff() << " to "
              << s.row(row).maxCoeff() << "\n"
              << std::fixed << std::setprecision(1);
    for (const std::string& path : checkpoints)
    {
      const auto trainer = train::loadTrainerForEvaluation(path, "", seed, nullptr, 1);
      const auto* ddpg = dynamic_cast<const rl::DdpgAgent*>(&trainer->agent());
      if (ddpg == nullptr)
        throw InvalidArgument(path + " is a " + trainer->agent().algorithm() + " checkpoint, not ddpg");
      if (ddpg->config().normalize_observations)
        throw InvalidArgument(path + " normalizes its observations; probe_critic feeds them raw");
      if (ddpg->actor().inputDim() != s.rows())
        throw InvalidArgument(path + "'s networks take " + std::to_string(ddpg->actor().inputDim()) +
                              " observation entries, the states have " + std::to_string(s.rows()));
      std::cout << path << "\n";
      nn::Mlp<float> actor = ddpg->actor();
      nn::Mlp<float> critic = ddpg->critic();
      for (const double shift : shifts)
      {
        Eigen::MatrixXf shifted = s;
        shifted.row(row).array() += static_cast<float>(shift);
        const Eigen::MatrixXf mu = actor.forward(shifted);
        const double q = critic.forward(shifted, mu).cast<double>().mean();
        std::cout << "  shift " << std::setw(6) << std::setprecision(3) << shift << "  Q " << std::setw(8)
                  << std::setprecision(1) << q << "  mean action" << std::setprecision(2);
        for (Eigen::Index i = 0; i < mu.rows(); ++i)
          std::cout << " " << mu.row(i).mean();
        std::cout << "\n";
      }
    }
    return 0;
  }
  catch (const Error& e)
  {
    std::cerr << "probe_critic: error: " << e.what() << "\n";
    return 1;
  }
  catch (const std::exception& e)
  {
    std::cerr << "probe_critic: unexpected error: " << e.what() << "\n";
    return 1;
  }
}
