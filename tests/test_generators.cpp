// The shipped models: the committed URDFs are exactly what the generators write, the URDF
// writer round-trips, and the models have the anatomy they claim (segment names, DoF,
// proportions scaled with height, left/right mirror symmetry, soles on the ground).

#include <catch2/catch.hpp>

#include <fstream>
#include <random>
#include <sstream>

#include "retarget/generators/human.hpp"
#include "retarget/generators/human_motion.hpp"
#include "retarget/generators/humanoid.hpp"
#include "retarget/generators/urdf_writer.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/model/urdf.hpp"
#include "support.hpp"

using namespace retarget;

namespace {

std::string readFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

Vector3 framePosition(const Model& model, Data& data, const std::string& frame) {
  return updateFramePlacement(model, data, model.frameIndex(frame)).p;
}

}  // namespace

TEST_CASE("committed models are the generators' output", "[generators]") {
  // If this fails, regenerate with: build/examples/retarget_generate_models models
  CHECK(readFile(test::sourceDir() / "models/retarget_human.urdf") ==
        writeUrdf(humanDescription()));
  CHECK(readFile(test::sourceDir() / "models/retarget_humanoid.urdf") ==
        writeUrdf(humanoidDescription()));
  HumanoidParameters pitchOnly;
  pitchOnly.ankleRoll = false;
  pitchOnly.name = "retarget_humanoid_pitch_ankles";
  CHECK(readFile(test::sourceDir() / "models/retarget_humanoid_pitch_ankles.urdf") ==
        writeUrdf(humanoidDescription(pitchOnly)));
}

TEST_CASE("URDF writer round-trips a description", "[generators][urdf]") {
  for (const ModelDescription& d : {humanDescription(), humanoidDescription()}) {
    CAPTURE(d.name);
    const Model direct = buildModel(d, Base::Floating);
    const Model viaUrdf = loadUrdfString(writeUrdf(d), Base::Floating);
    REQUIRE(direct.bodyCount() == viaUrdf.bodyCount());
    REQUIRE(direct.frameCount() == viaUrdf.frameCount());
    REQUIRE(direct.variableCount() == viaUrdf.variableCount());
    for (int b = 0; b < direct.bodyCount(); ++b) {
      const Body& x = direct.body(b);
      const Body& y = viaUrdf.body(b);
      CHECK(x.name == y.name);
      CHECK(x.joint == y.joint);
      CHECK((x.parent_M_joint.R - y.parent_M_joint.R).cwiseAbs().maxCoeff() < 1e-14);
      CHECK((x.parent_M_joint.p - y.parent_M_joint.p).cwiseAbs().maxCoeff() == 0.0);
      CHECK((x.axis - y.axis).cwiseAbs().maxCoeff() == 0.0);
      CHECK(std::abs(x.inertial.mass - y.inertial.mass) < 1e-14);
      CHECK((x.inertial.inertia - y.inertial.inertia).cwiseAbs().maxCoeff() < 1e-14);
    }
    for (int v = 0; v < direct.variableCount(); ++v) {
      CHECK(direct.variable(v).name == viaUrdf.variable(v).name);
      CHECK(direct.variable(v).limits.lower == viaUrdf.variable(v).limits.lower);
      CHECK(direct.variable(v).limits.upper == viaUrdf.variable(v).limits.upper);
      CHECK(direct.variable(v).limits.velocity == viaUrdf.variable(v).limits.velocity);
    }
  }
}

TEST_CASE("human model: 23 MVN segments, 66 DoF, proportions from height", "[generators]") {
  const Model human = buildModel(humanDescription(), Base::Floating);
  for (const std::string& s : mvnSegmentNames()) CHECK(human.findFrame(s) >= 0);
  CHECK(human.variableCount() == 66);
  CHECK(human.findVariable("jRightC7Shoulder_rotx") >= 0);
  CHECK(human.totalMass() == Approx(70.0).epsilon(1e-12));

  // Positions in the N-pose scale linearly with height: the ratio test catches a length that
  // was written in metres instead of as a fraction of the height.
  const auto positions = [](double height) {
    HumanParameters p;
    p.height = height;
    const Model m = buildModel(humanDescription(p), Base::Floating);
    Data data(m);
    forwardKinematics(m, data, {Matrix3::Identity(), Vector3(0, 0, 0.530 * height)},
                      Eigen::VectorXd::Zero(m.variableCount()));
    std::vector<Vector3> out;
    for (const Frame& f : m.frames())
      out.push_back(updateFramePlacement(m, data, m.findFrame(f.name)).p);
    return out;
  };
  const auto a = positions(1.5), b = positions(1.9);
  for (std::size_t i = 0; i < a.size(); ++i) CHECK((a[i] * (1.9 / 1.5) - b[i]).norm() < 1e-12);

  Data data(human);
  forwardKinematics(human, data, {Matrix3::Identity(), Vector3(0, 0, 0.530 * 1.75)},
                    Eigen::VectorXd::Zero(66));
  CHECK(framePosition(human, data, "RightFoot").z() == Approx(0.039 * 1.75));
  CHECK(framePosition(human, data, "Head").z() == Approx(0.900 * 1.75));
  CHECK(framePosition(human, data, "RightUpperArm").z() == Approx(0.818 * 1.75));
  CHECK(framePosition(human, data, "LeftUpperArm").y() == Approx(0.129 * 1.75));
}

TEST_CASE("humanoid: 32 DoF, soles on the ground, left and right mirror", "[generators]") {
  const Model robot = buildModel(humanoidDescription(), Base::Floating);
  CHECK(robot.variableCount() == 32);
  Data data(robot);
  const Pose standing{Matrix3::Identity(), Vector3(0, 0, 0.48 * 1.04)};
  forwardKinematics(robot, data, standing, Eigen::VectorXd::Zero(32));
  CHECK(std::abs(framePosition(robot, data, "l_sole").z()) < 1e-15);
  CHECK(std::abs(framePosition(robot, data, "r_sole").z()) < 1e-15);

  // The same angle on both sides is the same anatomical motion, so the pose mirrors in y. A
  // wrong sign on one mirrored axis breaks this.
  std::mt19937_64 rng(3);
  const Matrix3 mirror = Vector3(1, -1, 1).asDiagonal();
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::VectorXd s = Eigen::VectorXd::Zero(32);
    for (const char* joint :
         {"shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_prosup", "wrist_pitch",
          "wrist_yaw", "hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll"}) {
      const Variable& v = robot.variable(robot.variableIndex(std::string("l_") + joint));
      const double value = uniformIn(rng, v.limits.lower, v.limits.upper);
      s[robot.variableIndex(std::string("l_") + joint)] = value;
      s[robot.variableIndex(std::string("r_") + joint)] = value;
    }
    forwardKinematics(robot, data, standing, s);
    for (const char* frame : {"hand_tip", "sole", "forearm", "lower_leg"}) {
      CAPTURE(frame);
      const Vector3 l = framePosition(robot, data, std::string("l_") + frame);
      const Vector3 r = framePosition(robot, data, std::string("r_") + frame);
      CHECK((l - mirror * r).norm() < 1e-12);
    }
  }
}

TEST_CASE("Procedural human motion: within the range of motion, ω equals the SO(3) derivative",
          "[generators]") {
  // Guards the generator the demo and host loop stream: a sign error in the angular velocities
  // would feed the retargeter a wrong feed-forward; a joint past its limit an impossible person.
  ProceduralHumanMotion person;
  const Model& model = person.model();
  for (double t = 0.0; t < 10.0; t += 0.37) {
    Eigen::VectorXd s, rate;
    person.joints(t, s, rate);
    for (int i = 0; i < model.variableCount(); ++i) {
      CHECK(s[i] >= model.variable(i).limits.lower);
      CHECK(s[i] <= model.variable(i).limits.upper);
    }
    const double h = 1e-6;
    const HumanFrame now = person.frame(t), before = person.frame(t - h),
                     after = person.frame(t + h);
    REQUIRE(now.segmentCount() == 23);
    for (int i = 0; i < now.segmentCount(); ++i) {
      const Matrix3 Ra = after.orientations[i].toRotationMatrix();
      const Matrix3 Rb = before.orientations[i].toRotationMatrix();
      const Vector3 fd = log(Ra * Rb.transpose()) / (2 * h);
      CAPTURE(t, mvnSegmentNames()[i]);
      CHECK((now.angularVelocities[i] - fd).norm() < 1e-6);
    }
  }
  const HumanFrame npose = person.calibrationFrame();
  for (const Quaternion& q : npose.orientations)
    CHECK(q.angularDistance(Quaternion::Identity()) < 1e-12);
}
