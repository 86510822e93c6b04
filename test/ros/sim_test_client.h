// A small client of swimmer_sim for the rostest suites: records every joint_states, odom and step_info, sends
// commands, waits with a timeout, and calls the services. Single-threaded: waiting spins the global queue.
#pragma once

#include <gtest/gtest.h>
#include <ros/ros.h>
#include <std_msgs/Float64MultiArray.h>
#include <std_srvs/SetBool.h>

#include <functional>
#include <string>
#include <vector>

#include "snake_rl/GetInfo.h"
#include "snake_rl/Reset.h"
#include "snake_rl/SetFluid.h"
#include "snake_rl/Step.h"
#include "snake_rl/StepInfo.h"
#include "snake_rl/ros/conversions.h"

namespace snake_rl::bridge::test
{
/// One state as the topics deliver it: the three messages with the same stamp.
struct TopicReply
{
  snake_rl::StepInfo info;
  sensor_msgs::JointState joint_state;
  nav_msgs::Odometry odom;
};

class SimClient
{
public:
  explicit SimClient(const std::string& ns = "swimmer", const std::string& node = "swimmer_sim")
    : nh_(ns), srv_prefix_(node + "/")
  {
    command_pub_ = nh_.advertise<std_msgs::Float64MultiArray>("joint_commands", 100);
    const auto hints = ros::TransportHints().tcpNoDelay();
    js_sub_ = nh_.subscribe("joint_states", 1000, &SimClient::onJointState, this, hints);
    odom_sub_ = nh_.subscribe("odom", 1000, &SimClient::onOdom, this, hints);
    info_sub_ = nh_.subscribe("step_info", 1000, &SimClient::onInfo, this, hints);
  }

  /// Waits for the services and for all four topic connections. A subscriber counts its publisher before the
  /// connection handshake ends, so connectedness is proven by a reset whose three messages all arrive.
  bool connect(double timeout = 10.0)
  {
    const std::string reset_name = nh_.resolveName(srv_prefix_ + "reset");
    if (!ros::service::waitForService(reset_name, ros::Duration(timeout)))
      return false;
    if (!waitFor([this] { return command_pub_.getNumSubscribers() > 0; }, timeout))
      return false;
    const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(timeout);
    while (ros::WallTime::now() < end)
    {
      snake_rl::Reset srv;
      srv.request.seed = 0;
      if (!call("reset", srv))
        continue;
      const uint64_t stamp = srv.response.joint_state.header.stamp.toNSec();
      if (waitFor([&] { return hasAll(stamp); }, 0.3))
      {
        last_stamp_ = stamp;
        clear();
        return true;
      }
    }
    return false;
  }

  void clear()
  {
    ros::spinOnce();
    joint_states.clear();
    odoms.clear();
    infos.clear();
  }

  void publish(const std::vector<double>& command)
  {
    std_msgs::Float64MultiArray msg;
    msg.data = command;
    command_pub_.publish(msg);
  }

  /// Publishes one command and waits for its answer, as a lockstep learner does: the first step_info that is
  /// either a refusal or the state after the last one known (a larger stamp; an earlier reset's own step_info
  /// may still be on its way), then the joint_states and odom with that stamp. Fails the test on a timeout.
  TopicReply stepTopic(const std::vector<double>& command, double timeout = 5.0)
  {
    const size_t infos_before = infos.size();
    publish(command);
    TopicReply reply;
    size_t i = infos_before;
    auto answered = [&]
    {
      for (; i < infos.size(); ++i)
        if (!infos[i].accepted || infos[i].header.stamp.toNSec() > last_stamp_)
          return true;
      return false;
    };
    if (!waitFor(answered, timeout))
    {
      ADD_FAILURE() << "no step_info within " << timeout << " s";
      return reply;
    }
    reply.info = infos[i];
    if (!reply.info.accepted)
      return reply;
    const uint64_t stamp = reply.info.header.stamp.toNSec();
    last_stamp_ = stamp;
    if (!waitFor([&] { return hasAll(stamp); }, timeout))
    {
      ADD_FAILURE() << "no joint_states + odom stamped " << stamp << " ns";
      return reply;
    }
    for (const auto& js : joint_states)
      if (js.header.stamp.toNSec() == stamp)
        reply.joint_state = js;
    for (const auto& od : odoms)
      if (od.header.stamp.toNSec() == stamp)
        reply.odom = od;
    return reply;
  }

  /// Calls ~step and, if it stepped, waits until its published messages are in (keeps the records in order).
  snake_rl::Step::Response stepService(const std::vector<double>& command, uint32_t steps = 1)
  {
    snake_rl::Step srv;
    srv.request.command = command;
    srv.request.steps = steps;
    EXPECT_TRUE(call("step", srv));
    if (srv.response.success)
      awaitPublished(srv.response.joint_state.header.stamp.toNSec());
    return srv.response;
  }

  snake_rl::Reset::Response reset(int64_t seed)
  {
    snake_rl::Reset srv;
    srv.request.seed = seed;
    EXPECT_TRUE(call("reset", srv));
    EXPECT_TRUE(srv.response.success) << srv.response.message;
    if (srv.response.success)
      awaitPublished(srv.response.joint_state.header.stamp.toNSec());
    return srv.response;
  }

  snake_rl::GetInfo::Response info()
  {
    snake_rl::GetInfo srv;
    EXPECT_TRUE(call("get_info", srv));
    return srv.response;
  }

  bool setPaused(bool paused)
  {
    std_srvs::SetBool srv;
    srv.request.data = paused;
    return call("set_paused", srv) && srv.response.success;
  }

  snake_rl::SetFluid::Response setFluid(double viscosity, double density)
  {
    snake_rl::SetFluid srv;
    srv.request.viscosity = viscosity;
    srv.request.density = density;
    EXPECT_TRUE(call("set_fluid", srv));
    return srv.response;
  }

  template <typename S>
  bool call(const std::string& name, S& srv)
  {
    return ros::service::call(nh_.resolveName(srv_prefix_ + name), srv);
  }

  /// Spins until `done` or the timeout (wall s); true if done.
  static bool waitFor(const std::function<bool()>& done, double timeout)
  {
    const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(timeout);
    while (!done())
    {
      if (ros::WallTime::now() > end)
        return false;
      ros::spinOnce();
      ros::WallDuration(0.0002).sleep();
    }
    return true;
  }

  /// Spins for `seconds` of wall time, collecting whatever arrives.
  static void spinFor(double seconds)
  {
    waitFor([] { return false; }, seconds);
  }

  bool hasAll(uint64_t stamp) const
  {
    auto has = [stamp](const auto& msgs)
    {
      for (const auto& m : msgs)
        if (m.header.stamp.toNSec() == stamp)
          return true;
      return false;
    };
    return has(joint_states) && has(odoms) && has(infos);
  }

  /// Waits for the three messages of a state a service call reported, and takes it as the last known.
  void awaitPublished(uint64_t stamp)
  {
    EXPECT_TRUE(waitFor([&] { return hasAll(stamp); }, 5.0)) << "no messages stamped " << stamp << " ns";
    last_stamp_ = stamp;
  }

  std::vector<sensor_msgs::JointState> joint_states;
  std::vector<nav_msgs::Odometry> odoms;
  std::vector<snake_rl::StepInfo> infos;

private:
  void onJointState(const sensor_msgs::JointState::ConstPtr& msg) { joint_states.push_back(*msg); }
  void onOdom(const nav_msgs::Odometry::ConstPtr& msg) { odoms.push_back(*msg); }
  void onInfo(const snake_rl::StepInfo::ConstPtr& msg) { infos.push_back(*msg); }

  ros::NodeHandle nh_;
  std::string srv_prefix_;
  uint64_t last_stamp_ = 0;  // ns, the newest state this client knows
  ros::Publisher command_pub_;
  ros::Subscriber js_sub_;
  ros::Subscriber odom_sub_;
  ros::Subscriber info_sub_;
};

}  // namespace snake_rl::bridge::test
