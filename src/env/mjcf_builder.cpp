// MJCF generation from the robot model and compilation through MuJoCo's VFS.
#include "snake_rl/env/mjcf_builder.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <sstream>

#include "snake_rl/common/error.h"

namespace snake_rl::env
{
namespace
{
/// Shortest text that reads back as the same double, so the MJCF carries the URDF's numbers exactly.
std::string num(double x)
{
  char buffer[32];
  for (int precision = 15; precision <= 17; ++precision)
  {
    std::snprintf(buffer, sizeof(buffer), "%.*g", precision, x);
    if (std::strtod(buffer, nullptr) == x)
      break;
  }
  return buffer;
}

/// `text` for an XML attribute value: URDF names may hold any character, and a quote (say) must not end the attribute
/// or change the model. MuJoCo's XML parser (tinyxml2) reads the references back, so the names stay the URDF's.
std::string xmlAttr(const std::string& text)
{
  std::string out;
  for (const char c : text)
    switch (c)
    {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      case '\t':
      case '\n':
      case '\r':  // as character references: XML parsers normalize raw line ends and whitespace in attributes
        out += "&#" + std::to_string(static_cast<int>(c)) + ";";
        break;
      default:
        out += c;
    }
  return out;
}

std::string vec(const Eigen::Vector3d& v)
{
  return num(v.x()) + " " + num(v.y()) + " " + num(v.z());
}

struct VfsDeleter
{
  void operator()(mjVFS* vfs) const
  {
    mj_deleteVFS(vfs);
    delete vfs;
  }
};
}  // namespace

double groundClearance(const RobotModel& robot)
{
  // Every link frame lies in the head frame's plane up to the joints' z offsets (the joints turn about z only).
  double z = 0.0;
  double clearance = 0.0;
  for (size_t i = 0; i < robot.links.size(); ++i)
  {
    if (i > 0)
      z += robot.joints[i - 1].origin_xyz.z();
    const LinkModel& link = robot.links[i];
    const double lowest = z + std::min(link.capsule_from.z(), link.capsule_to.z()) - link.radius;
    clearance = std::max(clearance, -lowest);
  }
  return clearance;
}

std::string buildMjcf(const RobotModel& robot, const SwimmerParams& params)
{
  validate(params);
  if (robot.links.size() < 2 || robot.joints.size() + 1 != robot.links.size())
    throw ModelError(robot.source + ": robot model has " + std::to_string(robot.links.size()) + " links and " +
                     std::to_string(robot.joints.size()) + " joints, expected a chain of at least 2 links");
  const bool ground = params.medium == "ground";
  for (const JointModel& j : robot.joints)
    for (const char* base : {kBaseSlideX, kBaseSlideY, kBaseYaw, kBaseSlideZ})
      if (j.name == base)
        throw ModelError(robot.source + ": joint '" + j.name + "' collides with the name of a base joint");
  if (ground)
    for (const LinkModel& link : robot.links)
      if (link.name == kGroundGeom)
        throw ModelError(robot.source + ": link '" + link.name + "' collides with the name of the ground plane");
  const bool servo = params.actuation == "position";
  if (servo)
    for (const JointModel& j : robot.joints)
      if (!(j.effort > 0) || !(j.velocity > 0) || !(j.lower < j.upper))
        throw ModelError(robot.source + ": joint '" + j.name +
                         "' needs a positive effort and velocity limit and lower < upper for position servos "
                         "(actuation: position), got effort " +
                         num(j.effort) + ", velocity " + num(j.velocity) + ", range [" + num(j.lower) + ", " +
                         num(j.upper) + "]");

  const std::string armature = num(params.armature);
  // Fluid: no contacts at all (gym: contype = conaffinity = 0), so condim is irrelevant; 1 keeps gym's value. Ground:
  // the links still collide with nothing by type; the explicit contact pairs below are their only contacts.
  const std::string geom_common =
      "\" density=\"" + num(params.geom_density) + "\" contype=\"0\" conaffinity=\"0\" condim=\"1\"/>\n";

  std::ostringstream x;
  x << "<mujoco model=\"" << xmlAttr(robot.name.empty() ? "swimmer" : robot.name) << "\">\n"
    << "  <compiler autolimits=\"true\" angle=\"radian\" inertiafromgeom=\"true\"/>\n"
    << "  <option timestep=\"" << num(params.timestep) << "\" integrator=\"" << params.integrator << "\"";
  if (ground)
    x << " gravity=\"0 0 " << num(-kGravity) << "\" viscosity=\"0\" density=\"0\"/>\n";
  else
    x << " viscosity=\"" << num(params.viscosity) << "\" density=\"" << num(params.density) << "\"/>\n";
  x << "  <worldbody>\n";
  if (ground)
    x << "    <geom name=\"" << kGroundGeom << "\" type=\"plane\" pos=\"0 0 0\" size=\"0 0 1\" contype=\"0\" "
      << "conaffinity=\"0\"/>\n";

  std::string indent = "    ";
  for (size_t i = 0; i < robot.links.size(); ++i)
  {
    const LinkModel& link = robot.links[i];
    x << indent << "<body name=\"" << xmlAttr(link.name) << "\"";
    if (i == 0)
    {
      // On the ground the head starts with every capsule resting on the plane.
      x << " pos=\"0 0 " << num(ground ? groundClearance(robot) : 0.0) << "\">\n";
      // The free planar base acts at the head frame origin, as gym's torso joints do.
      x << indent << "  <joint name=\"" << kBaseSlideX << "\" type=\"slide\" pos=\"0 0 0\" axis=\"1 0 0\" armature=\""
        << armature << "\"/>\n"
        << indent << "  <joint name=\"" << kBaseSlideY << "\" type=\"slide\" pos=\"0 0 0\" axis=\"0 1 0\" armature=\""
        << armature << "\"/>\n"
        << indent << "  <joint name=\"" << kBaseYaw << "\" type=\"hinge\" pos=\"0 0 0\" axis=\"0 0 1\" armature=\""
        << armature << "\"/>\n";
      // After the yaw, so qpos keeps x, y, yaw first; the body stays level (no roll, no pitch).
      if (ground)
        x << indent << "  <joint name=\"" << kBaseSlideZ << "\" type=\"slide\" pos=\"0 0 0\" axis=\"0 0 1\" armature=\""
          << armature << "\"/>\n";
    }
    else
    {
      const JointModel& joint = robot.joints[i - 1];
      x << " pos=\"" << vec(joint.origin_xyz) << "\"";
      const Eigen::Quaterniond& q = joint.origin_rotation;
      if (q.vec().squaredNorm() != 0.0)
        x << " quat=\"" << num(q.w()) << " " << num(q.x()) << " " << num(q.y()) << " " << num(q.z()) << "\"";
      x << ">\n";
      x << indent << "  <joint name=\"" << xmlAttr(joint.name) << "\" type=\"hinge\" pos=\"0 0 0\" axis=\""
        << vec(joint.axis) << "\" limited=\"true\" range=\"" << num(joint.lower) << " " << num(joint.upper)
        << "\" armature=\"" << armature << "\"/>\n";
    }
    x << indent << "  <geom name=\"" << xmlAttr(link.name) << "\" type=\"capsule\" fromto=\"" << vec(link.capsule_from)
      << " " << vec(link.capsule_to) << "\" size=\"" << num(link.radius) << geom_common;
    indent += "  ";
  }
  for (size_t i = robot.links.size(); i > 0; --i)
  {
    indent.resize(indent.size() - 2);
    x << indent << "</body>\n";
  }
  x << "  </worldbody>\n";
  if (ground)
  {
    // Plane-capsule contacts have their first tangent along the capsule's axis (MuJoCo's collider sets the frame
    // so), so friction[0] acts along the link and friction[1] across it. condim 3: sliding friction only; the
    // torsional and rolling entries are unused.
    x << "  <contact>\n";
    for (const LinkModel& link : robot.links)
      x << "    <pair geom1=\"" << kGroundGeom << "\" geom2=\"" << xmlAttr(link.name) << "\" condim=\"3\" friction=\""
        << num(params.ground_friction_axial) << " " << num(params.ground_friction_lateral)
        << " 0.005 0.0001 0.0001\"/>\n";
    x << "  </contact>\n";
  }
  x << "  <actuator>\n";
  const std::string ctrl_limit = num(params.ctrl_limit);
  for (const JointModel& joint : robot.joints)
    if (servo)
      // A PD servo: force = kp ctrl - kp q - kd qdot with ctrl the target angle (rad), clamped to the URDF's effort.
      x << "    <general name=\"" << xmlAttr(joint.name) << "\" joint=\"" << xmlAttr(joint.name)
        << "\" gaintype=\"fixed\" biastype=\"affine\" gainprm=\"" << num(params.servo_kp) << "\" biasprm=\"0 "
        << num(-params.servo_kp) << " " << num(-params.servo_kd) << "\" ctrllimited=\"true\" ctrlrange=\""
        << num(joint.lower) << " " << num(joint.upper) << "\" forcelimited=\"true\" forcerange=\"" << num(-joint.effort)
        << " " << num(joint.effort) << "\"/>\n";
    else
      x << "    <motor name=\"" << xmlAttr(joint.name) << "\" joint=\"" << xmlAttr(joint.name) << "\" gear=\""
        << num(params.gear) << "\" ctrllimited=\"true\" ctrlrange=\"-" << ctrl_limit << " " << ctrl_limit << "\"/>\n";
  x << "  </actuator>\n</mujoco>\n";
  return x.str();
}

MjModelPtr compileMjcf(const std::string& mjcf, const std::string& name)
{
  // mjVFS holds 2000 file names of 1000 bytes each: far too big for the stack.
  std::unique_ptr<mjVFS, VfsDeleter> vfs(new mjVFS);
  mj_defaultVFS(vfs.get());
  if (name.empty() || name.size() >= mjMAXVFSNAME)
    throw ModelError("MJCF file name '" + name + "' is empty or too long for MuJoCo's VFS");
  if (mj_makeEmptyFileVFS(vfs.get(), name.c_str(), static_cast<int>(mjcf.size())) != 0)
    throw ModelError(name + ": cannot create the file in MuJoCo's VFS");
  const int index = mj_findFileVFS(vfs.get(), name.c_str());
  if (index < 0)
    throw ModelError(name + ": file not found in MuJoCo's VFS after creating it");
  std::memcpy(vfs->filedata[index], mjcf.data(), mjcf.size());

  char error[1024] = "";
  MjModelPtr model(mj_loadXML(name.c_str(), vfs.get(), error, sizeof(error)));
  if (!model)
    throw ModelError(name + ": MuJoCo cannot compile the MJCF: " + std::string(error));
  return model;
}

MjModelPtr buildSwimmerModel(const RobotModel& robot, const SwimmerParams& params)
{
  // The robot's source (a URDF path) names the generated file, so MuJoCo's errors point at the robot.
  std::string name = robot.source.empty() ? std::string("swimmer") : robot.source;
  const auto slash = name.find_last_of('/');
  if (slash != std::string::npos)
    name = name.substr(slash + 1);
  return compileMjcf(buildMjcf(robot, params), name + ".xml");
}

}  // namespace snake_rl::env
