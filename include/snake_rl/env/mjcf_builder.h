// RobotModel + SwimmerParams -> MJCF text -> compiled mjModel (through MuJoCo's virtual file system, no
// temporary files). The MJCF equals gym's swimmer.xml for the 3-link robot: the same bodies, frames,
// capsules, joints (base: slide x, slide y, hinge z at the head frame origin), motors and options.
#pragma once

#include <string>

#include "snake_rl/env/mujoco_ptr.h"
#include "snake_rl/env/robot_model.h"
#include "snake_rl/env/swimmer_params.h"

namespace snake_rl::env
{
// MJCF names of the free planar base (gym's), first in qpos/qvel: qpos[0] = x, qpos[1] = y, qpos[2] = yaw.
inline constexpr const char* kBaseSlideX = "slider1";
inline constexpr const char* kBaseSlideY = "slider2";
inline constexpr const char* kBaseYaw = "free_body_rot";

/// MJCF of the swimmer. Bodies, hinges and motors are named after the URDF's links and joints, in chain
/// order: qpos = (x, y, yaw, joints...) (nq = n_links + 2), ctrl = one motor per URDF joint (nu = n_links - 1).
/// Throws ModelError if a URDF name collides with a base joint name; validates `params`.
std::string buildMjcf(const RobotModel& robot, const SwimmerParams& params);

/// Compiles MJCF text; `name` is the file name inside the VFS and appears in errors. Throws ModelError with
/// MuJoCo's own message.
MjModelPtr compileMjcf(const std::string& mjcf, const std::string& name = "model.xml");

/// buildMjcf + compileMjcf.
MjModelPtr buildSwimmerModel(const RobotModel& robot, const SwimmerParams& params);

}  // namespace snake_rl::env
