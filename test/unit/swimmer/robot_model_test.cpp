// URDF -> RobotModel: the shipped robots read as the intended chains, and every kind of bad URDF fails with
// a ModelError naming the file and the offending element.
#include <gtest/gtest.h>
#include <malloc.h>

#include <cstdio>
#include <fstream>
#include <utility>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/common/file_io.h"
#include "snake_rl/env/robot_model.h"
#include "swimmer_test_util.h"

using namespace snake_rl::env;
using snake_rl::ModelError;
using snake_rl::env::test::contains;
using snake_rl::env::test::urdfPath;
using snake_rl::env::test::writeTempFile;

namespace
{
std::string swimmerText()
{
  return snake_rl::readFile(urdfPath("swimmer3"));
}

/// `text` with the first occurrence of `from` replaced; fails the test if `from` is absent.
std::string replaced(std::string text, const std::string& from, const std::string& to)
{
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "fixture text not found: " << from;
  if (at != std::string::npos)
    text.replace(at, from.size(), to);
  return text;
}

/// Loads `text` from a temp file and returns the ModelError's message ("" if nothing was thrown).
std::string loadError(const std::string& file_name, const std::string& text)
{
  const std::string path = writeTempFile(file_name, text);
  try
  {
    loadRobotModel(path);
  }
  catch (const ModelError& e)
  {
    return e.what();
  }
  return "";
}

constexpr const char* kLink3Collision = R"(    <collision>
      <origin xyz="-0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.1" length="1"/></geometry>
    </collision>
  </link>
</robot>)";
}  // namespace

TEST(RobotModel, Swimmer3ReadsAsGymsChain)
{
  const RobotModel robot = loadRobotModel(urdfPath("swimmer3"));
  EXPECT_EQ(robot.name, "swimmer3");
  EXPECT_EQ(robot.base_link, "base_link");  // the frame-only root KDL wants; not a simulated link
  ASSERT_EQ(robot.numLinks(), 3);
  ASSERT_EQ(robot.numJoints(), 2);
  EXPECT_EQ(robot.links[0].name, "head");
  EXPECT_EQ(robot.links[1].name, "link_2");
  EXPECT_EQ(robot.links[2].name, "link_3");
  // Capsule segments exactly gym's fromto: head 1.5..0.5, the others 0..-1 in their own frames.
  EXPECT_EQ(robot.links[0].capsule_from, Eigen::Vector3d(1.5, 0, 0));
  EXPECT_EQ(robot.links[0].capsule_to, Eigen::Vector3d(0.5, 0, 0));
  for (int i = 1; i < 3; ++i)
  {
    EXPECT_EQ(robot.links[i].capsule_from, Eigen::Vector3d(0, 0, 0));
    EXPECT_EQ(robot.links[i].capsule_to, Eigen::Vector3d(-1, 0, 0));
  }
  for (const LinkModel& l : robot.links)
  {
    EXPECT_EQ(l.radius, 0.1);
    EXPECT_NEAR(l.mass, 35.60, 0.01);
  }
  EXPECT_EQ(robot.joints[0].name, "joint_1");
  EXPECT_EQ(robot.joints[0].parent, "head");
  EXPECT_EQ(robot.joints[0].child, "link_2");
  EXPECT_EQ(robot.joints[0].origin_xyz, Eigen::Vector3d(0.5, 0, 0));
  EXPECT_EQ(robot.joints[1].origin_xyz, Eigen::Vector3d(-1, 0, 0));
  for (const JointModel& j : robot.joints)
  {
    EXPECT_EQ(j.axis, Eigen::Vector3d::UnitZ());
    EXPECT_EQ(j.lower, -1.7453292519943295);
    EXPECT_EQ(j.upper, 1.7453292519943295);
    EXPECT_EQ(j.effort, 150.0);
    EXPECT_GT(j.velocity, 0.0);
    EXPECT_EQ(j.origin_rotation.coeffs(), Eigen::Quaterniond::Identity().coeffs());
  }
}

TEST(RobotModel, HeadRootedUrdfReadsAsTheSameChain)
{
  // Without the base link (the head as URDF root, as older files have it) the chain is the same.
  std::string text = swimmerText();
  text = replaced(text, R"(<link name="base_link"/>)", "");
  const auto from = text.find(R"(<joint name="base_joint")");
  const auto to = text.find("</joint>", from);
  ASSERT_NE(from, std::string::npos);
  text.erase(from, to + 8 - from);
  const RobotModel headed = loadRobotModel(writeTempFile("headed.urdf", text));
  const RobotModel based = loadRobotModel(urdfPath("swimmer3"));
  EXPECT_TRUE(headed.base_link.empty());
  ASSERT_EQ(headed.numLinks(), based.numLinks());
  for (int i = 0; i < headed.numLinks(); ++i)
  {
    EXPECT_EQ(headed.links[i].name, based.links[i].name);
    EXPECT_EQ(headed.links[i].capsule_from, based.links[i].capsule_from);
  }
}

TEST(RobotModel, BaseLinkMustBeFixedAtTheHeadFrame)
{
  const std::string offset = replaced(swimmerText(), R"(<origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>)",
                                      R"(<origin xyz="0.1 0 0" rpy="0 0 0"/>
  </joint>)");
  const std::string m1 = loadError("offset_base.urdf", offset);
  EXPECT_TRUE(contains(m1, "base_joint")) << m1;
  EXPECT_TRUE(contains(m1, "zero origin")) << m1;
  const std::string moving = replaced(swimmerText(), R"(<joint name="base_joint" type="fixed">)",
                                      R"(<joint name="base_joint" type="floating">)");
  const std::string m2 = loadError("floating_base.urdf", moving);
  EXPECT_TRUE(contains(m2, "base_joint")) << m2;
  EXPECT_TRUE(contains(m2, "floating")) << m2;
}

// A walk over the chain would loop forever on these: each must be refused first, naming the link.
TEST(RobotModel, LinkWithTwoParentsIsRefusedNamingIt)
{
  const std::string back = R"(  <joint name="joint_back" type="revolute">
    <parent link="link_3"/>
    <child link="link_2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="150" velocity="10"/>
  </joint>
</robot>)";
  const std::string m = loadError("loop.urdf", replaced(swimmerText(), "</robot>", back));
  EXPECT_TRUE(contains(m, "link 'link_2' has two parent joints")) << m;
  EXPECT_TRUE(contains(m, "joint_back")) << m;
}

TEST(RobotModel, RefusedCycleLeavesNoMemoryBehind)
{
  // Found by fuzz/urdf_fuzzer (LeakSanitizer): urdfdom links every link to its children with shared_ptrs, so a joint
  // cycle below the root (link_3 -> link_2) made the refused model own itself, and every such parse leaked its links.
  const std::string back = R"(  <joint name="joint_back" type="revolute">
    <parent link="link_3"/>
    <child link="link_2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="150" velocity="10"/>
  </joint>
</robot>)";
  const std::string text = replaced(swimmerText(), "</robot>", back);
  const auto refuse = [&] { EXPECT_THROW(parseRobotModel(text, "cycle.urdf"), ModelError); };
  refuse();  // the first parse sets up what lives for the process (console_bridge, statics)
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 33))
  const auto in_use = [] { return static_cast<long long>(mallinfo2().uordblks); };
  const long long before = in_use();
  for (int i = 0; i < 50; ++i)
    refuse();
  // A leak is ~2 kB of links, joints and geometry per parse.
  EXPECT_LT(in_use() - before, 16 * 1024) << "bytes still allocated after 50 refused parses";
#else
  GTEST_SKIP() << "needs glibc's mallinfo2";
#endif
}

TEST(RobotModel, TextEndingInsideACharacterIsNotReadPastItsEnd)
{
  // Found by fuzz/urdf_fuzzer (AddressSanitizer, heap-buffer-overflow in TinyXML's TiXmlBase::ReadName): a URDF that
  // ends in the lead byte of a 4-byte UTF-8 character inside an attribute. TinyXML copies the whole character,
  // terminating NUL included, and parses on from the bytes beyond the text. Here those bytes (the string's own
  // buffer, past its end) hold a valid robot, which was read as if the text held it.
  const std::string cylinder = R"(<collision><geometry><cylinder radius="0.1" length="1"/></geometry></collision>)";
  const std::string visible = "<?xml version=\"1.0\"?>\n<robot name=\"r\" note=\"\xf1";
  const std::string beyond =
      R"(xx"><link name="a">)" + cylinder + R"(</link><link name="b">)" + cylinder +
      R"(</link><joint name="j" type="revolute"><parent link="a"/><child link="b"/>)" +
      R"(<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>)";
  std::string text = visible + '\0' + beyond;
  text.resize(visible.size());  // keeps the buffer: `beyond` still follows the terminating NUL
  ASSERT_GT(text.capacity(), visible.size() + beyond.size());
  try
  {
    const RobotModel robot = parseRobotModel(text, "cut.urdf");
    FAIL() << "read " << robot.numLinks() << " links from beyond the end of the text";
  }
  catch (const ModelError& e)
  {
    EXPECT_TRUE(contains(e.what(), "cut.urdf")) << e.what();
  }
}

TEST(RobotModel, CycleThroughTheRootIsRefused)
{
  // link_3 -> head closes the chain into a ring: head gets a second parent.
  const std::string ring = R"(  <joint name="joint_ring" type="revolute">
    <parent link="link_3"/>
    <child link="head"/>
    <origin xyz="-1 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="150" velocity="10"/>
  </joint>
</robot>)";
  const std::string m = loadError("ring.urdf", replaced(swimmerText(), "</robot>", ring));
  EXPECT_TRUE(contains(m, "head")) << m;
  EXPECT_FALSE(m.empty());
}

TEST(RobotModel, UnconnectedLinkIsRefusedNamingIt)
{
  const std::string stray =
      R"(  <link name="stray"><collision><geometry><cylinder radius="0.1" length="1"/></geometry></collision></link>
</robot>)";
  const std::string m = loadError("stray.urdf", replaced(swimmerText(), "</robot>", stray));
  EXPECT_TRUE(contains(m, "stray")) << m;
}

TEST(RobotModel, DuplicateLinkNameIsRefusedNamingIt)
{
  const std::string twin =
      R"(  <link name="link_3"><collision><geometry><cylinder radius="0.1" length="1"/></geometry></collision></link>
</robot>)";
  const std::string m = loadError("twin.urdf", replaced(swimmerText(), "</robot>", twin));
  EXPECT_TRUE(contains(m, "link_3")) << m;
}

TEST(RobotModel, DecimalHalfPiStillGivesTheExactSegment)
{
  // Hand-written URDFs say 1.5708 for pi/2: a tilt of 3.7e-6 rad that must not leak into the capsule.
  std::string text = swimmerText();
  for (size_t at; (at = text.find("1.5707963267948966")) != std::string::npos;)
    text.replace(at, 18, "1.5708");
  const RobotModel robot = parseRobotModel(text, "decimal.urdf");
  EXPECT_EQ(robot.links[0].capsule_from, Eigen::Vector3d(1.5, 0, 0));
  EXPECT_EQ(robot.links[0].capsule_to, Eigen::Vector3d(0.5, 0, 0));
  EXPECT_EQ(robot.links[2].capsule_to, Eigen::Vector3d(-1, 0, 0));
}

TEST(RobotModel, MissingFileNamesTheFile)
{
  try
  {
    loadRobotModel("/nonexistent/snake_rl/nothing_here.urdf");
    FAIL() << "no throw";
  }
  catch (const ModelError& e)
  {
    EXPECT_TRUE(contains(e.what(), "/nonexistent/snake_rl/nothing_here.urdf")) << e.what();
  }
}

TEST(RobotModel, MalformedXmlNamesTheFile)
{
  const std::string text = swimmerText();
  const std::string msg = loadError("snake_rl_malformed.urdf", text.substr(0, text.size() / 2));
  EXPECT_TRUE(contains(msg, "snake_rl_malformed.urdf")) << msg;
  EXPECT_TRUE(contains(msg, "cannot parse")) << msg;
  const std::string not_urdf = loadError("snake_rl_not_urdf.urdf", "<html><body>hello</body></html>");
  EXPECT_TRUE(contains(not_urdf, "snake_rl_not_urdf.urdf")) << not_urdf;
}

TEST(RobotModel, NonRevoluteJointNamesTheJointAndItsType)
{
  for (const std::string type : {"prismatic", "continuous", "fixed"})
  {
    const std::string text = replaced(swimmerText(), R"(<joint name="joint_2" type="revolute">)",
                                      R"(<joint name="joint_2" type=")" + type + "\">");
    const std::string msg = loadError("snake_rl_" + type + ".urdf", text);
    EXPECT_TRUE(contains(msg, "joint_2")) << msg;
    EXPECT_TRUE(contains(msg, type)) << msg;
    EXPECT_TRUE(contains(msg, "snake_rl_" + type + ".urdf")) << msg;
  }
}

TEST(RobotModel, HingeNotAboutZNamesTheJoint)
{
  const std::string text = replaced(swimmerText(), R"(<axis xyz="0 0 1"/>)", R"(<axis xyz="0 1 0"/>)");
  const std::string msg = loadError("snake_rl_axis.urdf", text);
  EXPECT_TRUE(contains(msg, "joint_1")) << msg;
  EXPECT_TRUE(contains(msg, "axis")) << msg;
}

TEST(RobotModel, BranchingTreeNamesTheLinkWithTwoChildren)
{
  const std::string fin = R"(  <link name="fin">
    <collision><origin xyz="0 0.5 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.1" length="1"/></geometry></collision>
  </link>
  <joint name="fin_joint" type="revolute">
    <parent link="link_2"/><child link="fin"/><origin xyz="-0.5 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="150" velocity="10"/>
  </joint>
</robot>)";
  const std::string text = replaced(swimmerText(), "</robot>", fin);
  const std::string msg = loadError("snake_rl_branch.urdf", text);
  EXPECT_TRUE(contains(msg, "'link_2'")) << msg;
  EXPECT_TRUE(contains(msg, "chain")) << msg;
}

TEST(RobotModel, LinkWithoutCylinderNamesTheLink)
{
  const std::string box = R"(    <collision>
      <origin xyz="-0.5 0 0" rpy="0 0 0"/>
      <geometry><box size="1 0.2 0.2"/></geometry>
    </collision>
  </link>
</robot>)";
  const std::string with_box = loadError("snake_rl_box.urdf", replaced(swimmerText(), kLink3Collision, box));
  EXPECT_TRUE(contains(with_box, "link_3")) << with_box;
  EXPECT_TRUE(contains(with_box, "cylinder")) << with_box;

  const std::string none =
      loadError("snake_rl_nocollision.urdf", replaced(swimmerText(), kLink3Collision, "  </link>\n</robot>"));
  EXPECT_TRUE(contains(none, "link_3")) << none;
  EXPECT_TRUE(contains(none, "0 collision")) << none;
}

TEST(RobotModel, SingleLinkIsNotASwimmer)
{
  const std::string text =
      R"(<robot name="blob"><link name="head"><collision><geometry><cylinder radius="0.1" length="1"/></geometry></collision></link></robot>)";
  const std::string msg = loadError("snake_rl_blob.urdf", text);
  EXPECT_TRUE(contains(msg, "at least 2")) << msg;
}

TEST(RobotModel, ShippedSnakesAreChainsOfUnitCapsules)
{
  for (int n : {5, 6})
  {
    const RobotModel robot = loadRobotModel(urdfPath("snake" + std::to_string(n)));
    ASSERT_EQ(robot.numLinks(), n);
    for (int i = 1; i < n; ++i)
    {
      EXPECT_EQ(robot.links[i].name, "link_" + std::to_string(i + 1));
      EXPECT_EQ(robot.links[i].capsule_to, Eigen::Vector3d(-1, 0, 0));
      EXPECT_EQ(robot.joints[i - 1].name, "joint_" + std::to_string(i));
      EXPECT_EQ(robot.joints[i - 1].origin_xyz.x(), i == 1 ? 0.5 : -1.0);
    }
  }
}

TEST(RobotModel, ShippedUrdfsAreWhatTheGeneratorWrites)
{
  // The URDFs are generated (scripts/make_snake_urdf.py) and committed; a hand edit or a changed generator
  // without regenerating shows up here.
  if (!std::ifstream("/usr/bin/python3").good())
    GTEST_SKIP() << "/usr/bin/python3 not installed";
  for (const auto& [links, name] :
       std::vector<std::pair<int, std::string>>{{3, "swimmer3"}, {5, "snake5"}, {6, "snake6"}})
  {
    const std::string command = "/usr/bin/python3 " + std::string(SNAKE_RL_SOURCE_DIR) +
                                "/scripts/make_snake_urdf.py --links " + std::to_string(links);
    FILE* pipe = ::popen(command.c_str(), "r");
    ASSERT_NE(pipe, nullptr);
    std::string generated;
    char buffer[4096];
    for (size_t n; (n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0;)
      generated.append(buffer, n);
    ASSERT_EQ(::pclose(pipe), 0) << command;
    EXPECT_EQ(generated, snake_rl::readFile(urdfPath(name)))
        << name << ": regenerate with " << command << " --out urdf/" << name << ".urdf";
  }
}
