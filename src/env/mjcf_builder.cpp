// MJCF generation from the robot model and compilation through MuJoCo's VFS.
#include "snake_rl/env/mjcf_builder.h"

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

std::string buildMjcf(const RobotModel& robot, const SwimmerParams& params)
{
  validate(params);
  if (robot.links.size() < 2 || robot.joints.size() + 1 != robot.links.size())
    throw ModelError(robot.source + ": robot model has " + std::to_string(robot.links.size()) + " links and " +
                     std::to_string(robot.joints.size()) + " joints, expected a chain of at least 2 links");
  for (const JointModel& j : robot.joints)
    for (const char* base : {kBaseSlideX, kBaseSlideY, kBaseYaw})
      if (j.name == base)
        throw ModelError(robot.source + ": joint '" + j.name + "' collides with the name of a base joint");

  const std::string armature = num(params.armature);
  // No contacts at all (gym: contype = conaffinity = 0), so condim is irrelevant; 1 keeps gym's value.
  const std::string geom_common =
      "\" density=\"" + num(params.geom_density) + "\" contype=\"0\" conaffinity=\"0\" condim=\"1\"/>\n";

  std::ostringstream x;
  x << "<mujoco model=\"" << xmlAttr(robot.name.empty() ? "swimmer" : robot.name) << "\">\n"
    << "  <compiler autolimits=\"true\" angle=\"radian\" inertiafromgeom=\"true\"/>\n"
    << "  <option timestep=\"" << num(params.timestep) << "\" integrator=\"" << params.integrator << "\" viscosity=\""
    << num(params.viscosity) << "\" density=\"" << num(params.density) << "\"/>\n"
    << "  <worldbody>\n";

  std::string indent = "    ";
  for (size_t i = 0; i < robot.links.size(); ++i)
  {
    const LinkModel& link = robot.links[i];
    x << indent << "<body name=\"" << xmlAttr(link.name) << "\"";
    if (i == 0)
    {
      x << " pos=\"0 0 0\">\n";
      // The free planar base acts at the head frame origin, as gym's torso joints do.
      x << indent << "  <joint name=\"" << kBaseSlideX << "\" type=\"slide\" pos=\"0 0 0\" axis=\"1 0 0\" armature=\""
        << armature << "\"/>\n"
        << indent << "  <joint name=\"" << kBaseSlideY << "\" type=\"slide\" pos=\"0 0 0\" axis=\"0 1 0\" armature=\""
        << armature << "\"/>\n"
        << indent << "  <joint name=\"" << kBaseYaw << "\" type=\"hinge\" pos=\"0 0 0\" axis=\"0 0 1\" armature=\""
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
  x << "  </worldbody>\n  <actuator>\n";
  const std::string ctrl_limit = num(params.ctrl_limit);
  for (const JointModel& joint : robot.joints)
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
