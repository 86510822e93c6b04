// `rollout`: one deterministic episode of a checkpoint's policy on its swimmer, written step by step as CSV
// (time, head pose, joint angles, actions, reward), for gait pictures (scripts/plot_gait.py).
//
//   rollout --checkpoint F --out trajectory.csv [--seed S] [--env E] [--set env_options.k=v]...
//           [--fluid-change T:VISCOSITY:DENSITY]...
#include <cmath>
#include <exception>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_args.h"
#include "snake_rl/common/error.h"
#include "snake_rl/env/swimmer.h"
#include "snake_rl/env/velocity_task.h"
#include "snake_rl/env/wrapper.h"
#include "snake_rl/train/config.h"
#include "snake_rl/train/session.h"

namespace
{
const char* const kUsage =
    "usage: rollout --checkpoint FILE --out CSV [--seed S] [--env ENV] [--set env_options.KEY=VALUE]...\n"
    "               [--fluid-change T:VISCOSITY:DENSITY]...\n"
    "One deterministic episode (seed S, default 0) of the checkpoint's policy on its swimmer (or ENV, a swimmer\n"
    "or URDF of the same dimensions; --set: under changed env options, as evaluate); columns:\n"
    "step,t,x,y,yaw,q_1..q_n,a_1..a_n,reward, then the task's: velocity cmd_speed,cmd_yaw_rate,speed,yaw_rate\n"
    "(the measured low-passes), goal goal_x,goal_y; then the body: each link's capsule axis in the world,\n"
    "linkL_ax,linkL_ay,linkL_bx,linkL_by. --fluid-change: at sim time T (s) the water changes to VISCOSITY and\n"
    "DENSITY mid-episode, as the sim node's ~set_fluid does.\n";

struct FluidChange
{
  double time = 0.0;
  double viscosity = 0.0;
  double density = 0.0;
};

FluidChange parseFluidChange(const std::string& text)
{
  FluidChange c;
  char colon1 = 0;
  char colon2 = 0;
  std::istringstream in(text);
  if (!(in >> c.time >> colon1 >> c.viscosity >> colon2 >> c.density) || colon1 != ':' || colon2 != ':' ||
      !(in >> std::ws).eof() || !std::isfinite(c.time) || c.time < 0.0)
    throw snake_rl::InvalidArgument("--fluid-change expects T:VISCOSITY:DENSITY with T >= 0 s, got '" + text + "'");
  return c;
}

}  // namespace

int main(int argc, char** argv)
{
  std::string checkpoint;
  std::string out;
  std::string env_name;
  uint64_t seed = 0;
  std::vector<std::string> overrides;
  std::vector<FluidChange> fluid_changes;
  try
  {
    const bool run =
        snake_rl::tools::Flags()
            .text("--checkpoint", checkpoint)
            .text("--out", out)
            .count("--seed", seed)
            .text("--env", env_name)
            .value("--set", [&overrides](const std::string&, const std::string& v) { overrides.push_back(v); })
            .value("--fluid-change", [&fluid_changes](const std::string&, const std::string& v)
                   { fluid_changes.push_back(parseFluidChange(v)); })
            .parse(argc, argv);
    if (!run)
    {
      std::cout << kUsage;
      return 0;
    }
    if (checkpoint.empty() || out.empty())
      throw snake_rl::InvalidArgument("--checkpoint and --out are required");
  }
  catch (const snake_rl::Error& e)
  {
    std::cerr << "rollout: " << e.what() << "\n" << kUsage;
    return 2;
  }
  try
  {
    using namespace snake_rl;
    train::RunSpec spec;
    auto trainer = train::loadTrainerForEvaluation(checkpoint, env_name, seed, &spec, 0, overrides);
    YAML::Node root = train::parseYaml(spec.config_yaml, checkpoint);
    for (const std::string& o : overrides)
      train::applyOverride(root, o);  // env_options only: loadTrainerForEvaluation has refused the rest
    train::RunConfig config = train::parseRunConfig(root, checkpoint);
    if (!env_name.empty())
      config.env = env_name;
    env::EnvPtr e = train::makeEnv(config, seed);
    env::Env* inner = e.get();
    if (auto* w = dynamic_cast<env::Wrapper*>(inner))
      inner = &w->unwrapped();
    auto* swimmer = dynamic_cast<env::Swimmer*>(inner);
    if (!swimmer)
      throw InvalidArgument("rollout draws swimmers; the checkpoint's env is '" + config.env + "'");
    rl::Agent& agent = trainer->agent();

    std::ofstream csv(out);
    if (!csv)
      throw IoError("cannot write '" + out + "'");
    const int n = swimmer->numJoints();
    csv << "step,t,x,y,yaw";
    for (int j = 0; j < n; ++j)
      csv << ",q_" << j + 1;
    for (int j = 0; j < n; ++j)
      csv << ",a_" << j + 1;
    const std::string task = swimmer->task().name();
    csv << ",reward";
    if (task == "velocity")
      csv << ",cmd_speed,cmd_yaw_rate,speed,yaw_rate";
    if (task == "goal")
      csv << ",goal_x,goal_y";
    const int links = swimmer->robot().numLinks();
    for (int l = 0; l < links; ++l)
      csv << ",link" << l + 1 << "_ax,link" << l + 1 << "_ay,link" << l + 1 << "_bx,link" << l + 1 << "_by";
    csv << "\n" << std::setprecision(10);
    Eigen::VectorXd obs = e->reset(seed);
    agent.evaluationEpisodeStart();
    double total = 0.0;
    const auto row = [&](int k, const Eigen::VectorXd& action, double reward)
    {
      const Eigen::Vector3d pose = swimmer->basePose();
      const Eigen::VectorXd q = swimmer->jointPositions();
      csv << k << "," << k * swimmer->controlPeriod() << "," << pose[0] << "," << pose[1] << "," << pose[2];
      for (int j = 0; j < n; ++j)
        csv << "," << q[j];
      for (int j = 0; j < n; ++j)
        csv << "," << (action.size() == n ? action[j] : 0.0);
      csv << "," << reward;
      const Eigen::Vector2d c = swimmer->task().command();
      if (task == "velocity")
      {
        const Eigen::Vector2d m = static_cast<const env::VelocityTask&>(swimmer->task()).measured();
        csv << "," << c[0] << "," << c[1] << "," << m[0] << "," << m[1];
      }
      if (task == "goal")
        csv << "," << c[0] << "," << c[1];
      // The body: each link's capsule axis segment in the world (a capsule's axis is its geom frame's z, half
      // its cylinder's length size[1]); geoms are one per link, in chain order after any ground plane.
      const mjModel* m = swimmer->model();
      const mjData* d = swimmer->data();
      const int first = m->ngeom - links;
      for (int g = first; g < m->ngeom; ++g)
      {
        const double h = m->geom_size[3 * g + 1];
        const mjtNum* p = d->geom_xpos + 3 * g;
        const mjtNum* r = d->geom_xmat + 9 * g;  // row-major: the z axis is column 2
        csv << "," << p[0] - h * r[2] << "," << p[1] - h * r[5] << "," << p[0] + h * r[2] << "," << p[1] + h * r[5];
      }
      csv << "\n";
    };
    row(0, Eigen::VectorXd(), 0.0);
    size_t next_change = 0;
    for (int k = 1;; ++k)
    {
      // Changes due by the start of this control period take effect before it (setFluid checks the values).
      while (next_change < fluid_changes.size() && fluid_changes[next_change].time <= swimmer->simTime() + 1e-9)
      {
        const FluidChange& c = fluid_changes[next_change++];
        swimmer->setFluid(c.viscosity, c.density);
        std::cerr << "rollout: t " << swimmer->simTime() << " s: fluid viscosity " << c.viscosity << ", density "
                  << c.density << "\n";
      }
      const Eigen::VectorXd action = agent.predict(obs, false);
      const env::StepResult r = e->step(action);
      total += r.reward;
      obs = r.observation;
      row(k, action, r.reward);
      if (r.terminated || r.truncated)
        break;
    }
    if (!csv)
      throw IoError("writing '" + out + "' failed");
    std::cout << "return: " << total << "\n"
              << "head_x: " << swimmer->basePose()[0] << "\n"
              << "trajectory: " << out << "\n";
    return 0;
  }
  catch (const snake_rl::Error& e)
  {
    std::cerr << "rollout: error: " << e.what() << "\n";
    return 1;
  }
  catch (const std::exception& e)
  {
    std::cerr << "rollout: unexpected error: " << e.what() << "\n";
    return 1;
  }
}
