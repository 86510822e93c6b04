// The snake robot as plain data, read from its URDF with urdfdom: the links in chain order (head first) with
// their capsules, and the hinges between them. The MJCF builder and the ROS nodes work from this struct,
// never from urdfdom types, so urdfdom stays a private dependency of the env layer.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <string>
#include <vector>

namespace snake_rl::env
{
/// One link. URDF has no capsule, so the collision element is a cylinder; the capsule is the cylinder's
/// axis segment swept by its radius (the end caps add a hemisphere beyond each end of the segment).
struct LinkModel
{
  std::string name;
  Eigen::Vector3d capsule_from = Eigen::Vector3d::Zero();  // (3 x 1) m, link frame: the cylinder's +z end
  Eigen::Vector3d capsule_to = Eigen::Vector3d::Zero();    // (3 x 1) m, link frame: the cylinder's -z end
  double radius = 0.0;                                     // m
  // The URDF's inertial element, for information (RViz, checks); the simulator computes mass and inertia
  // from the capsule and the geom density instead, as gym's swimmer does.
  double mass = 0.0;                                  // kg, 0 without an inertial element
  Eigen::Vector3d com = Eigen::Vector3d::Zero();      // (3 x 1) m, link frame
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  // (3 x 3) kg m^2 about com, in the link frame
};

/// One revolute joint; joint i connects links[i] (parent) and links[i + 1] (child).
struct JointModel
{
  std::string name;
  std::string parent;                                                   // parent link name
  std::string child;                                                    // child link name
  Eigen::Vector3d origin_xyz = Eigen::Vector3d::Zero();                 // (3 x 1) m, child frame in the parent frame
  Eigen::Quaterniond origin_rotation = Eigen::Quaterniond::Identity();  // child frame in the parent frame (about z)
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();                      // (3 x 1) unit, child frame: +z or -z
  double lower = 0.0;                                                   // rad
  double upper = 0.0;                                                   // rad
  double effort = 0.0;                                                  // N m, the URDF's effort limit
  double velocity = 0.0;                                                // rad/s, informational (not enforced)
};

struct RobotModel
{
  std::string name;    // the URDF's robot name
  std::string source;  // file path, or the context given to parseRobotModel
  // The URDF's root when it is a frame-only base link (no geometry, no mass, fixed to the head at the head
  // frame's origin), as KDL wants; empty when the head is the root. Not simulated: it is the head frame.
  std::string base_link;
  std::vector<LinkModel> links;    // (n_links) chain order, head (the URDF root) first
  std::vector<JointModel> joints;  // (n_links - 1) joints[i] carries links[i + 1]

  int numLinks() const { return static_cast<int>(links.size()); }
  int numJoints() const { return static_cast<int>(joints.size()); }
};

/// Reads and validates a URDF file. Throws ModelError naming the file and, where it applies, the element:
/// missing or unparsable file, a tree that is not a single chain (names the link with two children), a joint
/// that is not revolute about z or lacks limits (names the joint and its type), a link without exactly one
/// cylinder collision element (names the link), a frame-only root link whose joint is not fixed at a zero origin.
RobotModel loadRobotModel(const std::string& urdf_path);

/// The same from URDF text; `context` (e.g. a file name) goes into every error message.
RobotModel parseRobotModel(const std::string& urdf_xml, const std::string& context);

}  // namespace snake_rl::env
