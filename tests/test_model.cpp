// Model building and URDF loading: the tree is validated with errors that name the culprit,
// fixed joints merge away while every link stays addressable, mimic joints resolve into shared
// variables with intersected limits, and masses merge without loss.

#include <catch2/catch.hpp>

#include <string>

#include "retarget/kinematics/limbs.hpp"
#include "retarget/model/build_model.hpp"
#include "retarget/model/load_robot.hpp"
#include "retarget/model/urdf.hpp"
#include "support.hpp"

using namespace retarget;
using Catch::Matchers::Contains;

namespace {

// base ─(revolute a)→ l1 ─(fixed f)→ tip
//                     l1 ─(revolute b, mimics a: 2a + 0.1)→ l2
ModelDescription smallRobot() {
  ModelDescription d;
  d.name = "small";
  d.source = "small.urdf";
  Inertial unit;
  unit.mass = 1.0;
  unit.inertia = Matrix3::Identity() * 0.01;
  d.links = {{"base", unit, {}}, {"l1", unit, {}}, {"tip", unit, {}}, {"l2", unit, {}}};
  JointDescription a;
  a.name = "a";
  a.type = JointType::Revolute;
  a.parent = "base";
  a.child = "l1";
  a.axis = Vector3(0, 0, 2);  // not unit: normalised by the builder
  a.limits = {-1.0, 1.0, 3.0, 10.0};
  JointDescription f;
  f.name = "f";
  f.parent = "l1";
  f.child = "tip";
  f.origin.p = Vector3(0.5, 0, 0);
  JointDescription b = a;
  b.name = "b";
  b.parent = "l1";
  b.child = "l2";
  b.limits = {-1.0, 1.5, 4.0, 10.0};
  b.mimic = {"a", 2.0, 0.1};
  d.joints = {a, f, b};
  return d;
}

std::string errorOf(const ModelDescription& d) {
  try {
    buildModel(d, Base::Fixed);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST_CASE("fixed joints merge into bodies, every link stays a named frame", "[model]") {
  const Model model = buildModel(smallRobot(), Base::Fixed);
  CHECK(model.bodyCount() == 3);   // base, l1 (+tip), l2
  CHECK(model.frameCount() == 4);  // every link
  CHECK(model.variableCount() == 1);
  CHECK(model.nv() == 1);
  const Frame& tip = model.frame(model.frameIndex("tip"));
  CHECK(model.body(tip.body).name == "l1");
  CHECK(tip.body_M_frame.p.isApprox(Vector3(0.5, 0, 0)));
  CHECK(model.body(1).axis.isApprox(Vector3::UnitZ()));
  // Merged mass: l1 and tip (1 kg each, 0.5 m apart) make one 2 kg body with its CoM between
  // them and the parallel-axis inertia 2·0.01 + 2·(0.25)² about z.
  const Inertial& l1 = model.body(1).inertial;
  CHECK(l1.mass == 2.0);
  CHECK(l1.com.isApprox(Vector3(0.25, 0, 0)));
  CHECK(std::abs(l1.inertia(2, 2) - (0.02 + 2 * 0.0625)) < 1e-15);
  CHECK(std::abs(l1.inertia(0, 0) - 0.02) < 1e-15);
  CHECK(model.totalMass() == 4.0);
  CHECK(model.body(0).subtreeMass == 4.0);
  CHECK_THROWS_WITH(model.frameIndex("nope"), Contains("small.urdf") && Contains("'nope'"));
}

TEST_CASE("mimic joints share their leader's variable, limits intersect", "[model]") {
  const Model model = buildModel(smallRobot(), Base::Floating);
  CHECK(model.nv() == 7);
  const Body& b = model.body(2);
  CHECK(b.variable == model.variableIndex("a"));
  CHECK(b.multiplier == 2.0);
  CHECK(b.offset == 0.1);
  // b = 2a + 0.1 ∈ [−1, 1.5] ⇒ a ∈ [−0.55, 0.7]; |ḃ| = 2|ȧ| ≤ 4 ⇒ |ȧ| ≤ 2.
  const JointLimits& l = model.variable(0).limits;
  CHECK(l.lower == Approx(-0.55));
  CHECK(l.upper == Approx(0.7));
  CHECK(l.velocity == 2.0);
  CHECK(model.findVariable("b") == -1);  // a mimic joint is not an independent coordinate
}

TEST_CASE("invalid trees are rejected with the culprit named", "[model]") {
  auto d = smallRobot();
  d.joints[1].child = "ghost";
  CHECK_THAT(errorOf(d), Contains("small.urdf") && Contains("'f'") && Contains("'ghost'"));

  d = smallRobot();
  d.joints[2].child = "tip";  // tip gets two parents
  CHECK_THAT(errorOf(d), Contains("'tip'") && Contains("two joints"));

  d = smallRobot();
  d.links.push_back({"orphan", {}, {}});
  CHECK_THAT(errorOf(d), Contains("2 root links") && Contains("'orphan'"));

  d = smallRobot();
  d.joints[2].mimic.joint = "missing";
  CHECK_THAT(errorOf(d), Contains("'b'") && Contains("'missing'"));

  d = smallRobot();
  d.joints[2].mimic.joint = "f";
  CHECK_THAT(errorOf(d), Contains("fixed"));

  d = smallRobot();
  d.joints[2].limits = {5.0, 6.0, 1.0, 1.0};  // b ∈ [5, 6] needs a ≥ 2.45, outside a's range
  CHECK_THAT(errorOf(d), Contains("no common range"));

  d = smallRobot();
  d.joints[0].axis = Vector3::Zero();
  CHECK_THAT(errorOf(d), Contains("'a'") && Contains("axis"));

  d = smallRobot();
  d.joints[0].limits.lower = 2.0;
  CHECK_THAT(errorOf(d), Contains("'a'") && Contains("lower limit"));

  d = smallRobot();
  d.links.push_back(d.links[0]);
  CHECK_THAT(errorOf(d), Contains("'base'") && Contains("twice"));

  d = smallRobot();
  d.links[1].inertial.mass = -1.0;
  CHECK_THAT(errorOf(d), Contains("'l1'") && Contains("inertial"));

  // A cycle: l1 → l2 → l1 detached from the root.
  d = smallRobot();
  d.joints[0].parent = "l2";
  CHECK_THAT(errorOf(d), Contains("cycle") || Contains("root"));
}

TEST_CASE("URDF errors name the file and urdfdom's reason", "[model][urdf]") {
  CHECK_THROWS_WITH(loadUrdf("/nonexistent/robot.urdf", Base::Fixed),
                    Contains("/nonexistent/robot.urdf") && Contains("cannot open"));
  CHECK_THROWS_WITH(
      loadUrdfString("<robot name='x'><link name='a'/>", Base::Fixed, "trunc.urdf"),
      Contains("trunc.urdf:1") && Contains("not a valid URDF") && Contains("malformed XML"));
  // Found by fuzz_urdf: an unterminated XML declaration over a long document made urdfdom's
  // TinyXML 1 read past the end of the text (AddressSanitizer: heap-buffer-overflow); malformed
  // XML is now rejected before urdfdom parses it, naming the line.
  CHECK_THROWS_WITH(
      loadUrdfString("<?xml version=\"1\" iyy=\"0.005\"/>\n<robot name='x'>\n<link name='a'/>\n"
                     "</robot>\n<x>.0\"13\xc6",
                     Base::Fixed, "declaration.urdf"),
      Contains("declaration.urdf:1") && Contains("malformed XML"));
  const std::string missingChild =
      "<robot name='x'><link name='a'/><joint name='j' type='revolute'><parent link='a'/>"
      "<child link='b'/><axis xyz='0 0 1'/><limit lower='-1' upper='1' effort='1' "
      "velocity='1'/></joint></robot>";
  CHECK_THROWS_WITH(loadUrdfString(missingChild, Base::Fixed, "missing.urdf"),
                    Contains("missing.urdf") && Contains("b"));
  const std::string floating =
      "<robot name='x'><link name='a'/><link name='b'/><joint name='free' type='floating'>"
      "<parent link='a'/><child link='b'/></joint></robot>";
  CHECK_THROWS_WITH(loadUrdfString(floating, Base::Fixed, "f.urdf"),
                    Contains("f.urdf") && Contains("'free'") && Contains("Base::Floating"));
  // Found by fuzz_urdf: urdfdom leaks on a loop; retarget rejects it first, naming the line.
  const std::string loop =
      "<robot name='x'>\n<link name='a'/><link name='b'/><link name='c'/>\n"
      "<joint name='j1' type='fixed'><parent link='a'/><child link='b'/></joint>\n"
      "<joint name='j2' type='fixed'><parent link='b'/><child link='c'/></joint>\n"
      "<joint name='j3' type='fixed'><parent link='c'/><child link='b'/></joint>\n</robot>";
  CHECK_THROWS_WITH(loadUrdfString(loop, Base::Fixed, "loop.urdf"),
                    Contains("loop.urdf:5") && Contains("'b' already has a parent joint"));
  const std::string cycle =
      "<robot name='x'>\n<link name='a'/><link name='b'/>\n"
      "<joint name='j1' type='fixed'><parent link='a'/><child link='b'/></joint>\n"
      "<joint name='j2' type='fixed'><parent link='b'/><child link='a'/></joint>\n</robot>";
  CHECK_THROWS_WITH(loadUrdfString(cycle, Base::Fixed, "cycle.urdf"),
                    Contains("cycle.urdf:") && Contains("own ancestor"));
}

TEST_CASE("URDF extras are skipped, negative axes and continuous joints kept", "[model][urdf]") {
  const std::string xml = R"(<robot name="extras" xmlns:drake="http://drake.mit.edu">
    <link name="base"/><link name="arm"/><link name="wheel"/><link name="sole"/>
    <frame name="drake_frame" link="arm" xyz="0 0 0" rpy="0 0 0"/>
    <gazebo reference="arm"><sensor name="s" type="imu"/></gazebo>
    <transmission name="t"><type>x</type></transmission>
    <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/>
      <origin xyz="0 0 1" rpy="0 0 1.5707963267948966"/><axis xyz="-1 0 0"/>
      <limit lower="-2" upper="1" effort="5" velocity="0"/></joint>
    <joint name="spin" type="continuous"><parent link="arm"/><child link="wheel"/>
      <axis xyz="0 -0 -1"/></joint>
    <joint name="sole_fixed" type="fixed"><parent link="arm"/><child link="sole"/>
      <origin xyz="0.1 0 0"/></joint>
  </robot>)";
  const Model model = loadUrdfString(xml, Base::Fixed);
  CHECK(model.variableCount() == 2);
  CHECK(model.frameCount() == 4);
  const Variable& shoulder = model.variable(model.variableIndex("shoulder"));
  CHECK(shoulder.limits.lower == -2.0);
  CHECK(shoulder.limits.velocity == kInfinity);  // URDF's velocity="0" means "not given"
  CHECK(model.body(shoulder.body).axis.isApprox(-Vector3::UnitX()));
  const Variable& spin = model.variable(model.variableIndex("spin"));
  CHECK(spin.type == JointType::Continuous);
  CHECK(spin.limits.lower == -kInfinity);
  CHECK(model.body(spin.body).axis.isApprox(-Vector3::UnitZ()));
  CHECK(model.body(model.frame(model.frameIndex("sole")).body).name == "arm");
}

TEST_CASE("shared robots load with the expected sizes", "[model][urdf][shared]") {
  if (!test::haveSharedData()) {
    WARN("skipped: ../shared/data is absent");
    return;
  }
  struct Expected {
    std::string name;
    int variables, frames;
  };
  // NAO's 42 moving joints (as its URDF lists them) minus 1 hip and 16 finger
  // mimics leave 25 variables; every link is a frame.
  const std::vector<Expected> expected = {{"icub", 32, 213},   {"nao", 25, 79},
                                          {"atlas", 30, 70},   {"baxter", 15, 49},
                                          {"human66", 66, 69}, {"human48", 48, 51}};
  for (const auto& robot : test::sharedRobots()) {
    const Model model = loadUrdf(robot.path.string(), robot.base);
    for (const auto& e : expected) {
      if (e.name != robot.name) continue;
      CAPTURE(robot.name);
      CHECK(model.variableCount() == e.variables);
      CHECK(model.frameCount() == e.frames);
    }
  }
  const Model nao =
      loadUrdf((test::sharedData() / "robots/nao/nao_V50.urdf").string(), Base::Floating);
  const Body& rhip = nao.body(nao.frame(nao.frameIndex("RPelvis")).body);
  CHECK(rhip.joint == "RHipYawPitch");
  CHECK(nao.variable(rhip.variable).name == "LHipYawPitch");
  CHECK(nao.findFrame("l_sole") >= 0);
}

TEST_CASE("bodiesByDepth: every moving body once, each after its parent", "[model]") {
  // Guards forward kinematics' order (the bodies by depth, so that independent branches
  // interleave): a body placed before its parent would read the parent's pose of the last call.
  for (const test::RobotFile& robot : test::allRobots()) {
    const Model model = loadUrdf(robot.path.string(), Base::Floating);
    CAPTURE(robot.path.string());
    const std::vector<int>& order = model.bodiesByDepth();
    REQUIRE(static_cast<int>(order.size()) == model.bodyCount() - 1);
    std::vector<int> position(static_cast<std::size_t>(model.bodyCount()), -1);
    for (std::size_t k = 0; k < order.size(); ++k) {
      REQUIRE(order[k] >= 1);
      REQUIRE(order[k] < model.bodyCount());
      REQUIRE(position[static_cast<std::size_t>(order[k])] == -1);  // once
      position[static_cast<std::size_t>(order[k])] = static_cast<int>(k);
    }
    for (int b = 1; b < model.bodyCount(); ++b)
      CHECK(position[static_cast<std::size_t>(model.body(b).parent)] <
            position[static_cast<std::size_t>(b)]);
  }
}

TEST_CASE("findLimbs: each joint's limb and the forward axis, from the tree alone", "[model]") {
  // Guards the classification `retarget info` prints and mappings are written from: known
  // joints of robots of every layout (the shipped humanoid; iCub, whose base faces −x so that
  // its left is −y; Atlas, NAO; an MJCF humanoid; Baxter's fixed arms, which have no knees).
  struct Expect {
    std::string robot;
    std::filesystem::path path;
    Base base;
    Vector3 forward;
    std::vector<std::pair<std::string, Limb>> joints;
  };
  const auto r = test::sharedData() / "robots";
  std::vector<Expect> robots = {{"humanoid",
                                 test::sourceDir() / "models/retarget_humanoid.urdf",
                                 Base::Floating,
                                 Vector3::UnitX(),
                                 {{"l_knee", Limb::LeftLeg},
                                  {"r_hip_yaw", Limb::RightLeg},
                                  {"l_elbow", Limb::LeftArm},
                                  {"r_shoulder_pitch", Limb::RightArm},
                                  {"neck_pitch", Limb::Head},
                                  {"torso_yaw", Limb::Trunk}}}};
  if (test::haveSharedData()) {
    robots.push_back({"icub",
                      r / "icub/iCubGazeboV2_5.urdf",
                      Base::Floating,
                      -Vector3::UnitX(),
                      {{"l_knee", Limb::LeftLeg},
                       {"r_ankle_roll", Limb::RightLeg},
                       {"l_wrist_yaw", Limb::LeftArm},
                       {"r_elbow", Limb::RightArm},
                       {"neck_yaw", Limb::Head},
                       {"torso_pitch", Limb::Trunk}}});
    robots.push_back({"atlas",
                      r / "atlas/atlas_convex_hull.urdf",
                      Base::Floating,
                      Vector3::UnitX(),
                      {{"l_leg_kny", Limb::LeftLeg},
                       {"r_arm_ely", Limb::RightArm},
                       {"neck_ay", Limb::Head},
                       {"back_bkz", Limb::Trunk}}});
    robots.push_back({"nao",
                      r / "nao/nao_V50.urdf",
                      Base::Floating,
                      Vector3::UnitX(),
                      {{"LKneePitch", Limb::LeftLeg},
                       {"RElbowRoll", Limb::RightArm},
                       {"HeadPitch", Limb::Head}}});
    robots.push_back({"apollo",
                      r / "mjcf/apptronik_apollo/apptronik_apollo.xml",
                      Base::Floating,
                      Vector3::UnitX(),
                      {{"l_knee_fe", Limb::LeftLeg},
                       {"r_wrist_pitch", Limb::RightArm},
                       {"neck_pitch", Limb::Head},
                       {"torso_roll", Limb::Trunk}}});
    robots.push_back({"baxter",
                      r / "baxter/baxter.urdf",
                      Base::Fixed,
                      Vector3::UnitX(),
                      {{"left_e1", Limb::LeftArm}, {"right_w2", Limb::RightArm}}});
  }
  for (const Expect& e : robots) {
    CAPTURE(e.robot);
    const Model model = loadRobot(e.path.string(), e.base);
    const Limbs limbs = findLimbs(model);
    CHECK(limbs.forwardFromKnees == (e.robot != "baxter"));
    CHECK((limbs.forward - e.forward).norm() < 0.1);
    for (const auto& [joint, limb] : e.joints) {
      CAPTURE(joint);
      CHECK(std::string(toString(
                limbs.ofBody[std::size_t(model.variable(model.variableIndex(joint)).body)])) ==
            toString(limb));
    }
  }
}
