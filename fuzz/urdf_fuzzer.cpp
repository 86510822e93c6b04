// libFuzzer target: the bytes as URDF XML, read into the robot model (include/snake_rl/env/robot_model.h) and,
// if it is accepted, turned into MJCF text (mjcf_builder.h). A URDF the swimmer cannot use must be a
// snake_rl::Error (ModelError); one it accepts must give a chain and MJCF that says exactly that chain.
//
// MuJoCo does not compile the MJCF here (slow, and MuJoCo's own parser is not what is fuzzed); the text is
// checked with tinyxml2, the XML parser MuJoCo uses: well-formed, and one body, hinge, capsule and motor per link
// and joint, named as the robot model's. A URDF name that breaks out of its MJCF attribute is a finding.
#include <sanitizer/lsan_interface.h>
#include <tinyxml.h>
#include <tinyxml2.h>

#include <cstdint>
#include <set>
#include <string>

#include "fuzz_util.h"
#include "snake_rl/env/mjcf_builder.h"
#include "snake_rl/env/robot_model.h"

namespace
{
using namespace snake_rl;

std::string attr(const tinyxml2::XMLElement* e, const char* name)
{
  const char* v = e ? e->Attribute(name) : nullptr;
  return v ? v : "<none>";
}

/// Whether urdfdom (3.0.1) refuses the link tree only after it has begun to link it: a joint names a link that does
/// not exist (or none), or not exactly one link is no joint's child. parseURDF then drops a model whose links may
/// hold each other in a cycle (Link::child_links are shared_ptrs), leaking them before parseRobotModel sees
/// anything: a urdfdom leak, of refused files only, that the package could avoid only by parsing the XML itself
/// first. For those inputs alone LeakSanitizer ignores the parse's allocations. Read with tinyxml, as urdfdom
/// reads it (tinyxml2 refuses some files tinyxml accepts).
bool urdfdomDropsALinkedTree(const std::string& xml)
{
  TiXmlDocument doc;
  doc.Parse((xml + std::string(4, '\0')).c_str());  // padded as parseRobotModel pads it (robot_model.cpp says why)
  const TiXmlElement* robot = doc.FirstChildElement("robot");
  if (!robot)
    return false;
  std::set<std::string> links;
  std::set<std::string> children;
  for (const TiXmlElement* l = robot->FirstChildElement("link"); l; l = l->NextSiblingElement("link"))
    if (const char* name = l->Attribute("name"))
      links.insert(name);
  for (const TiXmlElement* j = robot->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint"))
  {
    const TiXmlElement* parent = j->FirstChildElement("parent");
    const TiXmlElement* child = j->FirstChildElement("child");
    const char* p = parent ? parent->Attribute("link") : nullptr;
    const char* c = child ? child->Attribute("link") : nullptr;
    if (!p || !c || !links.count(p) || !links.count(c))
      return true;
    children.insert(c);
  }
  size_t roots = 0;
  for (const std::string& l : links)
    roots += children.count(l) ? 0 : 1;
  return roots != 1;
}

void checkChain(const env::RobotModel& robot)
{
  if (robot.links.size() < 2 || robot.joints.size() + 1 != robot.links.size())
    fuzz::violated("accepted a robot of " + std::to_string(robot.links.size()) + " links and " +
                   std::to_string(robot.joints.size()) + " joints");
  for (size_t i = 0; i < robot.joints.size(); ++i)
    if (robot.joints[i].parent != robot.links[i].name || robot.joints[i].child != robot.links[i + 1].name)
      fuzz::violated("joint " + std::to_string(i) + " '" + robot.joints[i].name + "' does not connect links " +
                     std::to_string(i) + " and " + std::to_string(i + 1));
}

void checkMjcf(const env::RobotModel& robot, const std::string& mjcf)
{
  tinyxml2::XMLDocument doc;
  if (doc.Parse(mjcf.data(), mjcf.size()) != tinyxml2::XML_SUCCESS)
    fuzz::violated(std::string("the MJCF of an accepted robot is not well-formed XML: ") + doc.ErrorStr() + "\n" +
                   mjcf);
  const tinyxml2::XMLElement* root = doc.FirstChildElement("mujoco");
  const tinyxml2::XMLElement* world = root ? root->FirstChildElement("worldbody") : nullptr;
  if (!world)
    fuzz::violated("the MJCF has no mujoco/worldbody:\n" + mjcf);
  // The bodies nest: link i's body holds link i + 1's.
  const tinyxml2::XMLElement* parent = world;
  for (size_t i = 0; i < robot.links.size(); ++i)
  {
    const tinyxml2::XMLElement* body = parent->FirstChildElement("body");
    if (!body || body->NextSiblingElement("body") || attr(body, "name") != robot.links[i].name)
      fuzz::violated("MJCF body " + std::to_string(i) + " is '" + attr(body, "name") +
                     "', expected exactly one named '" + robot.links[i].name + "':\n" + mjcf);
    const tinyxml2::XMLElement* geom = body->FirstChildElement("geom");
    if (!geom || geom->NextSiblingElement("geom") || attr(geom, "name") != robot.links[i].name ||
        attr(geom, "type") != "capsule")
      fuzz::violated("MJCF body '" + robot.links[i].name + "' does not hold exactly its capsule:\n" + mjcf);
    int joints = 0;
    for (const tinyxml2::XMLElement* j = body->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint"))
      ++joints;
    const tinyxml2::XMLElement* joint = body->FirstChildElement("joint");
    if (i > 0 && (joints != 1 || attr(joint, "name") != robot.joints[i - 1].name))
      fuzz::violated("MJCF body '" + robot.links[i].name + "' does not hold exactly the hinge '" +
                     robot.joints[i - 1].name + "':\n" + mjcf);
    if (i == 0 && joints != 3)
      fuzz::violated("the MJCF head body does not hold exactly the 3 base joints:\n" + mjcf);
    parent = body;
  }
  if (parent->FirstChildElement("body"))
    fuzz::violated("the MJCF has more bodies than links:\n" + mjcf);
  const tinyxml2::XMLElement* actuator = root->FirstChildElement("actuator");
  const tinyxml2::XMLElement* motor = actuator ? actuator->FirstChildElement() : nullptr;
  for (const env::JointModel& j : robot.joints)
  {
    if (!motor || std::string(motor->Name()) != "motor" || attr(motor, "name") != j.name ||
        attr(motor, "joint") != j.name)
      fuzz::violated("MJCF motor '" + attr(motor, "name") + "' is not joint '" + j.name + "''s:\n" + mjcf);
    motor = motor->NextSiblingElement();
  }
  if (motor)
    fuzz::violated("the MJCF has more motors than joints:\n" + mjcf);
}
}  // namespace

// libFuzzer's entry point, named by libFuzzer.
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)  // NOLINT(readability-identifier-naming)
{
  const std::string xml = fuzz::bytesOf(data, size);
  env::RobotModel robot;
  const bool ignore_leaks = urdfdomDropsALinkedTree(xml);
  if (ignore_leaks)
    __lsan_disable();
  try
  {
    robot = env::parseRobotModel(xml, "fuzz.urdf");
  }
  catch (const Error&)
  {
    if (ignore_leaks)
      __lsan_enable();
    return 0;
  }
  if (ignore_leaks)
    __lsan_enable();
  checkChain(robot);
  std::string mjcf;
  try
  {
    mjcf = env::buildMjcf(robot, env::SwimmerParams());
  }
  catch (const Error&)
  {
    return 0;  // e.g. a joint named after a base joint
  }
  checkMjcf(robot, mjcf);
  return 0;
}
