// URDF -> RobotModel: parse with urdfdom, walk the chain from the root, validate what the swimmer needs.
#include "snake_rl/env/robot_model.h"

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <cmath>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <vector>

#include "snake_rl/common/error.h"

namespace snake_rl::env
{
namespace
{
// A direction within ~1.4e-4 rad of a coordinate axis is taken as that axis. URDF files write angles as
// decimals (pi/2 as 1.5708 tilts a cylinder by 3.7e-6 rad), and the snake's links lie along x: snapping makes
// the capsule segment exactly the intended one, so the model equals gym's swimmer bit for bit.
constexpr double kAxisSnapCos = 1.0 - 1e-8;

// urdfdom reports parse errors through console_bridge and returns null; this collects them for the
// exception instead of letting them go to stderr only.
class CapturingHandler : public console_bridge::OutputHandler
{
public:
  void log(const std::string& text, console_bridge::LogLevel level, const char* /*filename*/, int /*line*/) override
  {
    if (level < console_bridge::CONSOLE_BRIDGE_LOG_ERROR)
      return;
    if (!messages.empty())
      messages += "; ";
    messages += text;
  }
  std::string messages;
};

std::string jointTypeName(int type)
{
  switch (type)
  {
    case urdf::Joint::REVOLUTE:
      return "revolute";
    case urdf::Joint::CONTINUOUS:
      return "continuous";
    case urdf::Joint::PRISMATIC:
      return "prismatic";
    case urdf::Joint::FLOATING:
      return "floating";
    case urdf::Joint::PLANAR:
      return "planar";
    case urdf::Joint::FIXED:
      return "fixed";
    default:
      return "unknown";
  }
}

Eigen::Quaterniond toEigen(const urdf::Rotation& r)
{
  return Eigen::Quaterniond(r.w, r.x, r.y, r.z).normalized();
}
Eigen::Vector3d toEigen(const urdf::Vector3& v)
{
  return Eigen::Vector3d(v.x, v.y, v.z);
}

/// `v` (unit) snapped onto a coordinate axis when it is that close to one.
Eigen::Vector3d snapToAxis(const Eigen::Vector3d& v)
{
  for (int k = 0; k < 3; ++k)
    if (std::abs(v[k]) > kAxisSnapCos)
    {
      Eigen::Vector3d e = Eigen::Vector3d::Zero();
      e[k] = v[k] > 0 ? 1.0 : -1.0;
      return e;
    }
  return v;
}

LinkModel readLink(const urdf::Link& link, const std::string& where)
{
  const std::string who = where + ": link '" + link.name + "'";
  if (link.collision_array.size() != 1)
    throw ModelError(who + " has " + std::to_string(link.collision_array.size()) +
                     " collision elements, expected exactly one cylinder");
  const urdf::Collision& collision = *link.collision_array.front();
  if (!collision.geometry || collision.geometry->type != urdf::Geometry::CYLINDER)
    throw ModelError(who +
                     ": collision geometry is not a cylinder (the swimmer's links are capsules, written as "
                     "cylinders in URDF)");
  const auto& cylinder = static_cast<const urdf::Cylinder&>(*collision.geometry);
  if (!(cylinder.radius > 0.0) || !(cylinder.length > 0.0))
    throw ModelError(who + ": cylinder radius and length must be positive");

  LinkModel out;
  out.name = link.name;
  out.radius = cylinder.radius;
  const Eigen::Vector3d center = toEigen(collision.origin.position);
  const Eigen::Vector3d axis = snapToAxis(toEigen(collision.origin.rotation) * Eigen::Vector3d::UnitZ());
  out.capsule_from = center + 0.5 * cylinder.length * axis;
  out.capsule_to = center - 0.5 * cylinder.length * axis;
  if (link.inertial)
  {
    out.mass = link.inertial->mass;
    out.com = toEigen(link.inertial->origin.position);
    Eigen::Matrix3d i;
    i << link.inertial->ixx, link.inertial->ixy, link.inertial->ixz,  //
        link.inertial->ixy, link.inertial->iyy, link.inertial->iyz,   //
        link.inertial->ixz, link.inertial->iyz, link.inertial->izz;
    const Eigen::Matrix3d r = toEigen(link.inertial->origin.rotation).toRotationMatrix();
    out.inertia = r * i * r.transpose();
  }
  return out;
}

JointModel readJoint(const urdf::Joint& joint, const std::string& where)
{
  const std::string who = where + ": joint '" + joint.name + "'";
  if (joint.type != urdf::Joint::REVOLUTE)
    throw ModelError(who + " is of type " + jointTypeName(joint.type) +
                     ", the swimmer needs revolute joints (hinges about z with limits)");
  if (!joint.limits)
    throw ModelError(who + " has no <limit>");
  if (!(joint.limits->lower < joint.limits->upper))
    throw ModelError(who + ": limit lower " + std::to_string(joint.limits->lower) + " is not below upper " +
                     std::to_string(joint.limits->upper));
  Eigen::Vector3d axis = toEigen(joint.axis);
  if (!(axis.norm() > 0.0))
    throw ModelError(who + " has a zero axis");
  axis = snapToAxis(axis.normalized());
  if (std::abs(axis.z()) != 1.0)
    throw ModelError(who + " has axis (" + std::to_string(joint.axis.x) + ", " + std::to_string(joint.axis.y) + ", " +
                     std::to_string(joint.axis.z) + "), the planar swimmer needs hinges about z");
  // The base slides in the world's xy plane, so every link frame must keep z up: origins may turn about z only.
  const Eigen::Quaterniond q = toEigen(joint.parent_to_joint_origin_transform.rotation);
  if (snapToAxis(q * Eigen::Vector3d::UnitZ()) != Eigen::Vector3d::UnitZ())
    throw ModelError(who + ": origin rotation tilts the z axis, only rotations about z keep the snake planar");

  JointModel out;
  out.name = joint.name;
  out.parent = joint.parent_link_name;
  out.child = joint.child_link_name;
  out.origin_xyz = toEigen(joint.parent_to_joint_origin_transform.position);
  // Exactly about z (drops a tilt below the snapping tolerance); no rotation gives the exact identity.
  const Eigen::Vector3d x_axis = q * Eigen::Vector3d::UnitX();
  out.origin_rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(std::atan2(x_axis.y(), x_axis.x()), Eigen::Vector3d::UnitZ()));
  out.axis = axis;
  out.lower = joint.limits->lower;
  out.upper = joint.limits->upper;
  out.effort = joint.limits->effort;
  out.velocity = joint.limits->velocity;
  return out;
}

/// True for a root link that only names a frame: no collision, no visual, no mass, and one fixed child joint.
/// It must sit exactly at its child's frame, which is then the head: the chain's physics stays the head-rooted
/// one bit for bit. Any other fixed joint (or an offset) is a ModelError naming it.
bool isBaseLink(const urdf::Link& link, const std::string& where)
{
  const bool massless = !link.inertial || link.inertial->mass == 0.0;
  if (!link.collision_array.empty() || !link.visual_array.empty() || !massless)
    return false;
  const std::string who = where + ": root link '" + link.name + "'";
  if (link.child_joints.size() != 1)
    throw ModelError(who + " (massless, no geometry: a base link) must have exactly one child joint, has " +
                     std::to_string(link.child_joints.size()));
  const urdf::Joint& joint = *link.child_joints.front();
  if (joint.type != urdf::Joint::FIXED)
    throw ModelError(who + " is a base link: its joint '" + joint.name + "' must be fixed, is " +
                     jointTypeName(joint.type));
  const urdf::Pose& o = joint.parent_to_joint_origin_transform;
  const Eigen::Quaterniond q = toEigen(o.rotation);
  if (o.position.x != 0.0 || o.position.y != 0.0 || o.position.z != 0.0 || std::abs(q.w()) < 1.0 - 1e-12)
    throw ModelError(who + " is a base link: its fixed joint '" + joint.name +
                     "' must have a zero origin (the base link is the head frame)");
  return true;
}

urdf::ModelInterfaceSharedPtr parseWithMessages(const std::string& xml, const std::string& context)
{
  // console_bridge's handler is process-global: serialize our swaps of it.
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  CapturingHandler handler;
  console_bridge::useOutputHandler(&handler);
  urdf::ModelInterfaceSharedPtr model;
  std::string exception_text;
  try
  {
    // TinyXML 2.6.2, urdfdom's parser, takes the length of a UTF-8 character from its lead byte and copies that many
    // bytes: text that ends inside a character is read past its terminating NUL, and parsed on from whatever lies
    // beyond it in memory. NULs after the text (as many as the longest character) stop it at the end.
    model = urdf::parseURDF(xml + std::string(4, '\0'));
  }
  catch (const std::exception& e)
  {
    exception_text = e.what();
  }
  console_bridge::restorePreviousOutputHandler();
  if (!model)
  {
    std::string why = handler.messages;
    if (!exception_text.empty())
      why += (why.empty() ? "" : "; ") + exception_text;
    throw ModelError(context + ": cannot parse URDF" + (why.empty() ? "" : ": " + why));
  }
  return model;
}

/// urdfdom ties every link to its children with shared_ptrs (Link::child_links), so joints that form a cycle make a
/// model that owns itself, and dropping it leaks the links on the cycle. validateGraph refuses such a model; this
/// cuts those edges when the model goes, whatever became of it.
struct ChildLinksCut
{
  urdf::ModelInterface& model;
  ~ChildLinksCut()
  {
    for (const auto& [name, link] : model.links_)
      if (link)
        link->child_links.clear();
  }
};
}  // namespace

/// The link graph before anything walks it: every link has at most one parent joint, no joint leads back to an
/// ancestor, and every link hangs off the root. Each failure names the link; a walk over an unchecked graph
/// could loop forever.
static void validateGraph(const urdf::ModelInterface& model, const std::string& context)
{
  std::map<std::string, std::string> parent_joint;  // child link -> the joint that carries it
  for (const auto& [name, joint] : model.joints_)
  {
    if (!joint)
      continue;
    const auto [it, inserted] = parent_joint.emplace(joint->child_link_name, name);
    if (!inserted)
      throw ModelError(context + ": link '" + joint->child_link_name + "' has two parent joints ('" + it->second +
                       "' and '" + name + "'); the snake must be a single chain");
    if (joint->child_link_name == joint->parent_link_name)
      throw ModelError(context + ": joint '" + name + "' connects link '" + joint->child_link_name + "' to itself");
  }
  const urdf::LinkConstSharedPtr root = model.getRoot();
  if (!root)
    throw ModelError(context + ": the URDF has no root link");
  std::set<std::string> reached{root->name};
  std::vector<std::string> todo{root->name};
  while (!todo.empty())
  {
    const std::string name = todo.back();
    todo.pop_back();
    for (const auto& [joint_name, joint] : model.joints_)
      if (joint && joint->parent_link_name == name)
      {
        if (!reached.insert(joint->child_link_name).second)
          throw ModelError(context + ": joint '" + joint_name + "' leads back to link '" + joint->child_link_name +
                           "' (a cycle); the snake must be a single chain");
        todo.push_back(joint->child_link_name);
      }
  }
  for (const auto& [name, link] : model.links_)
    if (!reached.count(name))
      throw ModelError(context + ": link '" + name + "' is not connected to the root link '" + root->name + "'");
}

RobotModel parseRobotModel(const std::string& urdf_xml, const std::string& context)
{
  const urdf::ModelInterfaceSharedPtr urdf_model = parseWithMessages(urdf_xml, context);
  const ChildLinksCut cut{*urdf_model};
  validateGraph(*urdf_model, context);
  RobotModel robot;
  robot.name = urdf_model->getName();
  robot.source = context;

  // Walk the chain from the root (the head); a link with two children makes a tree, not a snake.
  urdf::LinkConstSharedPtr link = urdf_model->getRoot();
  if (link && isBaseLink(*link, context))
  {
    robot.base_link = link->name;
    link = urdf_model->getLink(link->child_joints.front()->child_link_name);
  }
  while (link)
  {
    robot.links.push_back(readLink(*link, context));
    if (link->child_joints.empty())
      break;
    if (link->child_joints.size() > 1)
      throw ModelError(context + ": link '" + link->name + "' has " + std::to_string(link->child_joints.size()) +
                       " child joints; the snake must be a single chain");
    const urdf::Joint& joint = *link->child_joints.front();
    robot.joints.push_back(readJoint(joint, context));
    link = urdf_model->getLink(joint.child_link_name);
  }
  if (robot.links.size() < 2)
    throw ModelError(context + ": the robot has " + std::to_string(robot.links.size()) +
                     " link(s), a swimmer needs at least 2");
  return robot;
}

RobotModel loadRobotModel(const std::string& urdf_path)
{
  std::ifstream in(urdf_path, std::ios::binary);
  if (!in)
    throw ModelError("cannot open URDF file '" + urdf_path + "'");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad())
    throw ModelError("cannot read URDF file '" + urdf_path + "'");
  return parseRobotModel(text.str(), urdf_path);
}

}  // namespace snake_rl::env
