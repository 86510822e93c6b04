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
// medium ground: the base's vertical slide (qpos[3], after the yaw), the plane's geom, and gravity (m/s^2).
inline constexpr const char* kBaseSlideZ = "slider_z";
inline constexpr const char* kGroundGeom = "ground";
inline constexpr double kGravity = 9.81;

/// MJCF of the swimmer. Bodies, hinges and motors are named after the URDF's links and joints, in chain
/// order: qpos = (x, y, yaw, joints...) (nq = n_links + 2), ctrl = one motor per URDF joint (nu = n_links - 1).
/// With medium ground, a vertical slide follows the yaw (nq = n_links + 3), the head starts at the height where
/// the lowest capsule touches the plane, and each link has a contact pair with the plane.
/// With actuation position, the actuators are PD servos whose ctrl is the target angle within the joint's range.
/// Throws ModelError if a URDF name collides with a base joint or the ground's name, or (servos) a joint lacks
/// positive effort and velocity limits; validates `params`.
std::string buildMjcf(const RobotModel& robot, const SwimmerParams& params);

/// Compiles MJCF text; `name` is the file name inside the VFS and appears in errors. Throws ModelError with
/// MuJoCo's own message.
MjModelPtr compileMjcf(const std::string& mjcf, const std::string& name = "model.xml");

/// buildMjcf + compileMjcf.
/// m: how far below the head frame's origin the lowest point of any capsule lies, at the initial pose.
double groundClearance(const RobotModel& robot);

MjModelPtr buildSwimmerModel(const RobotModel& robot, const SwimmerParams& params);

}  // namespace snake_rl::env
