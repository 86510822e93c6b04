// RAII over MuJoCo's C API: unique_ptr owners for mjModel and mjData, so a model or data never leaks on an
// exception and never outlives nothing.
#pragma once

#include <mujoco/mujoco.h>

#include <memory>

namespace snake_rl::env
{
struct MjModelDeleter
{
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};

struct MjDataDeleter
{
  void operator()(mjData* d) const { mj_deleteData(d); }
};

using MjModelPtr = std::unique_ptr<mjModel, MjModelDeleter>;
using MjDataPtr = std::unique_ptr<mjData, MjDataDeleter>;

}  // namespace snake_rl::env
