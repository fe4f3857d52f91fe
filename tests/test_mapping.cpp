// Mapping files and the path from files to robot motion. What each test guards:
//  - the minimal mapping form of docs/io.md parses; every malformed form fails naming file and
//  line;
//  - resolution against a robot and a motion names the missing link or segment;
//  - calibration gives H_R_R = (I_R_H)ᵀ I_R_R in the shared pose;
//  - self-retargeting from files: a robot's own motion written as MVNX (segments = its links),
//    read back and retargeted with identity rotations from a mapping file, reproduces its joint
//    trajectory on every shipped and shared robot (the whole file path, end to end).

#include <catch2/catch.hpp>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "retarget/generators/human.hpp"
#include "retarget/generators/human_motion.hpp"
#include "retarget/io/bvh.hpp"
#include "retarget/io/mapping.hpp"
#include "retarget/io/mvnx.hpp"
#include "retarget/io/mvnx_writer.hpp"
#include "retarget/model/build_model.hpp"
#include "retarget/model/urdf.hpp"
#include "retarget/offline/retarget_motion.hpp"
#include "retarget/retargeting/calibration.hpp"
#include "retarget/retargeting/retargeter.hpp"
#include "robot_motion.hpp"
#include "support.hpp"

using namespace retarget;

TEST_CASE("Mapping files: the minimal form parses", "[mapping]") {
  const MappingFile m = parseMapping(R"(
floating_base: true
base: {human: Pelvis, robot: root_link}
links:
  - {human: T8, robot: chest, rotation: {quaternion: [1, 0, 0, 0]}}
  - {human: Head, robot: head, rotation: {rpy: [0, 0, 1.5708]}}
  - {human: RightUpperArm, robot: r_upper_arm, weight: 2.5, gain: 40}
calibration: {frame: npose, joints: {r_elbow: 0.3}}
joints: {r_elbow: {lower: 0.1, velocity: 2}}
regularization: 1.0e-3
)",
                                     "m.yaml");
  REQUIRE(m.links.size() == 4);
  CHECK(m.baseLink == 0);
  CHECK(m.links[0].robot == "root_link");
  CHECK(m.links[1].rotation->isIdentity(1e-12));
  CHECK(angleBetween(*m.links[2].rotation, rpy(0, 0, 1.5708)) < 1e-12);
  CHECK(!m.links[3].rotation);
  CHECK(m.links[3].weight == 2.5);
  CHECK(m.links[3].gain == 40);
  REQUIRE(m.calibration.size() == 1);
  CHECK(m.calibration[0].frame == "npose");
  CHECK(m.calibration[0].joints.at("r_elbow") == 0.3);
  CHECK(*m.joints.at("r_elbow").lower == 0.1);
  CHECK(!m.joints.at("r_elbow").upper);
  CHECK(*m.regularization == 1e-3);
  const MappingFile fixed = parseMapping(
      "floating_base: false\nlinks:\n  - {human: Head, robot: head}\ncalibration: {frame: 3, "
      "window: 4}\n");
  CHECK(fixed.calibration[0].index == 3);
  CHECK(fixed.calibration[0].window == 4);
  const MappingFile list = parseMapping(
      "floating_base: false\nlinks:\n  - {human: Head, robot: head}\ncalibration:\n  - "
      "{frame: identity}\n  - {frame: tpose, joints: {a: 1}}\njoint_velocity_limit: 9\n");
  REQUIRE(list.calibration.size() == 2);
  CHECK(list.calibration[1].frame == "tpose");
  CHECK(list.calibration[1].line == 6);
  CHECK(*list.jointVelocityLimit == 9);
}

TEST_CASE("Mapping files: every fault names the file, the line and the key", "[mapping]") {
  const std::string head = "floating_base: true\nbase: {human: Pelvis, robot: root_link}\nlinks:\n";
  auto fails = [&](const std::string& links, const std::string& line, const std::string& what) {
    CAPTURE(links);
    CHECK_THROWS_WITH(parseMapping(head + links, "bad.yaml"),
                      Catch::Contains("bad.yaml:" + line) && Catch::Contains(what));
  };
  fails("  - {human: T8, robot: chest, colour: red}\n", "4", "unknown key 'colour'");
  fails("  - {human: T8}\n", "4", "missing key 'robot'");
  fails("  - {human: T8, robot: chest}\n  - {human: Head, robot: chest}\n", "5",
        "'chest' is mapped twice");
  fails("  - {human: T8, robot: chest, rotation: {quaternion: [2, 0, 0, 0]}}\n", "4", "unit norm");
  fails("  - {human: T8, robot: chest, rotation: {rpy: [0, 0]}}\n", "4", "list of 3 numbers");
  fails("  - {human: T8, robot: chest, weight: -1}\n", "4", "'weight' must be ≥ 0");
  fails("  - {human: T8, robot: chest, gain: zero}\n", "4", "'gain' must be a number");
  CHECK_THROWS_WITH(parseMapping("links:\n  - {human: T8, robot: chest}\n", "nobase.yaml"),
                    Catch::Contains("nobase.yaml:1") && Catch::Contains("needs 'base"));
  CHECK_THROWS_WITH(parseMapping("links: [ {human: T8", "broken.yaml"),
                    Catch::Contains("broken.yaml") && Catch::Contains("malformed YAML"));
  CHECK_THROWS_WITH(parseMapping(head + "  - {human: T8, robot: chest}\nextra: 1\n", "key.yaml"),
                    Catch::Contains("key.yaml:5") && Catch::Contains("unknown key 'extra'"));
  CHECK_THROWS_WITH(loadMapping("/nonexistent.yaml"), Catch::Contains("cannot open"));
  // Found by fuzz_mapping: a key that is not a name (YAML's "? " complex key) let yaml-cpp's
  // own exception escape instead of retarget::Error.
  fails("  - {human: T8, robot: chest, ? [a, b] : 1}\n", "4", "a key must be a name");
  CHECK_THROWS_AS(parseMapping(head + "  ? : Pelvis\n", "null.yaml"), Error);
}

TEST_CASE("Mapping resolution: missing links and segments, calibration", "[mapping]") {
  const Model robot =
      loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), Base::Floating);
  ProceduralHumanMotion person;
  const Motion motion = person.record(0.5, 60.0);
  const std::string head = "base: {human: Pelvis, robot: root_link}\nlinks:\n";
  CHECK_THROWS_WITH(
      resolveMapping(
          parseMapping(head + "  - {human: T8, robot: ribcage}\ncalibration: {frame: npose}\n",
                       "a.yaml"),
          robot, motion),
      Catch::Contains("a.yaml:3") && Catch::Contains("no link 'ribcage'"));
  CHECK_THROWS_WITH(
      resolveMapping(
          parseMapping(head + "  - {human: Tail, robot: chest}\ncalibration: {frame: npose}\n",
                       "b.yaml"),
          robot, motion),
      Catch::Contains("b.yaml:3") && Catch::Contains("segment 'Tail'"));
  CHECK_THROWS_WITH(
      resolveMapping(
          parseMapping(head + "  - {human: T8, robot: chest}\ncalibration: {frame: tpose}\n",
                       "c.yaml"),
          robot, motion),
      Catch::Contains("c.yaml") && Catch::Contains("none of the calibration poses ( tpose )") &&
          Catch::Contains("it has: npose"));
  CHECK_THROWS_WITH(resolveMapping(parseMapping("floating_base: false\nlinks:\n  - {human: T8, "
                                                "robot: chest}\n",
                                                "d.yaml"),
                                   robot, motion),
                    Catch::Contains("d.yaml") && Catch::Contains("floating base"));

  const LinkMap map = resolveMapping(
      parseMapping(head +
                   "  - {human: RightForeArm, robot: r_forearm}\ncalibration: {frame: npose}\n"),
      robot, motion);
  Data data(robot);
  forwardKinematics(robot, data, Pose{}, Eigen::VectorXd::Zero(robot.variableCount()));
  const HumanFrame& npose = *motion.findCalibrationFrame("npose");
  const int forearm = motion.segmentIndex("RightForeArm");
  const Matrix3 expected = npose.orientations[forearm].toRotationMatrix().transpose() *
                           updateFramePlacement(robot, data, robot.frameIndex("r_forearm")).R;
  CHECK(angleBetween(map.links[1].H_R_R, expected) < 1e-12);
  CHECK(map.segments[map.links[1].segment] == "RightForeArm");
}

TEST_CASE("calibrateLinkMap: a robot's own posture as the person gives H_R_R = I", "[mapping]") {
  // Guards the one calibration (the API's, which resolveMapping calls): the rotation is taken
  // from the right frames in the right order (H_R_R = (W I_R_H)ᵀ I_R_R), the map's world turn W
  // enters once, and the window's mean is blind to the sign of each quaternion (q and −q).
  std::mt19937_64 rng(7);
  for (const test::RobotFile& r : test::allRobots()) {
    INFO(r.name);
    const Model model = loadUrdf(r.path.string(), r.base);
    LinkMap map = test::selfMap(model);
    map.robotWorld_R_humanWorld = axisAngle(Vector3::UnitZ(), uniformIn(rng, -kPi, kPi));
    const Eigen::VectorXd s = test::randomJoints(model, rng);
    const Pose base{randomRotation(rng), Vector3(0.1, -0.2, 0.9)};
    Data data(model);
    forwardKinematics(model, data, base, s);
    // The person: each segment where its link is, in the person's world (Wᵀ · I_R_R), in a
    // window of three frames whose quaternions alternate in sign and wobble by 1e-9 rad.
    std::vector<HumanFrame> frames(3, HumanFrame(static_cast<int>(map.segments.size())));
    for (std::size_t k = 0; k < frames.size(); ++k)
      for (const MappedLink& link : map.links) {
        const Matrix3 I_R_R = updateFramePlacement(model, data, model.frameIndex(link.robotLink)).R;
        const Matrix3 wobble = exp(Vector3(1e-9 * double(k), 0, -1e-9 * double(k)));
        const Quaternion q(map.robotWorld_R_humanWorld.transpose() * I_R_R * wobble);
        frames[k].orientations[link.segment] =
            k % 2 ? Quaternion(-q.coeffs()) : q;  // the same rotation
      }
    std::vector<const HumanFrame*> window;
    for (const HumanFrame& f : frames) window.push_back(&f);
    for (MappedLink& link : map.links) link.H_R_R = randomRotation(rng);  // overwritten
    calibrateLinkMap(map, model, base, s, window);
    double worst = 0;
    for (const MappedLink& link : map.links)
      worst = std::max(worst, angleBetween(link.H_R_R, Matrix3::Identity()));
    CHECK(worst < 5e-9);  // the wobble's mean is √2 · 1e-9 rad (measured: that, to 3 digits)
    // A frame without the segment, or a non-unit quaternion, is named.
    HumanFrame bad = frames[0];
    bad.orientations[0].coeffs() *= 1.01;
    CHECK_THROWS_WITH(calibrateLinkMap(map, model, base, s, bad), Catch::Contains("non-unit"));
    CHECK_THROWS_WITH(calibrateLinkMap(map, model, base, s, HumanFrame(0)),
                      Catch::Contains("has no segment"));
  }
}

TEST_CASE("Self-retargeting from files recovers the joint trajectory on every robot", "[mapping]") {
  if (!test::haveSharedData()) WARN("../shared/data is absent: checking the shipped models only");
  for (const auto& r : test::allRobots()) {
    const Model model = loadUrdf(r.path.string(), r.base);
    const LinkMap self = test::selfMap(model);
    const test::SmoothMotion truth(model, 77);
    // The robot's own motion as an MVNX file whose segments are its links.
    Motion recording;
    recording.frameRate = 100;
    recording.segments = self.segments;
    for (int k = 0; k <= 200; ++k)
      recording.frames.push_back(test::selfFrame(model, truth, self, k * 0.01));
    std::ostringstream mvnx;
    writeMvnx(mvnx, recording);
    const Motion motion = readMvnxString(mvnx.str(), r.name + ".mvnx");
    // A mapping file naming every link, identity rotations.
    std::ostringstream yaml;
    yaml << "floating_base: " << (model.floatingBase() ? "true" : "false") << "\n";
    std::size_t first = 0;
    if (model.floatingBase()) {
      yaml << "base: {human: " << self.segments[0] << ", robot: " << self.segments[0]
           << ", rotation: {quaternion: [1, 0, 0, 0]}}\n";
      first = 1;
    }
    yaml << "links:\n";
    for (std::size_t i = first; i < self.links.size(); ++i)
      yaml << "  - {human: " << self.links[i].robotLink << ", robot: " << self.links[i].robotLink
           << ", rotation: {quaternion: [1, 0, 0, 0]}}\n";
    const LinkMap map = resolveMapping(parseMapping(yaml.str(), r.name + ".yaml"), model, motion);
    DefaultRetargeter rt(model, map);
    rt.initialize(motion.frames.front());
    double sum = 0, worst = 0;
    long count = 0;
    for (std::size_t k = 1; k < motion.frames.size(); ++k) {
      REQUIRE(rt.setTargets(motion.frames[k]) == Status::Ok);
      REQUIRE(rt.step(motion.frames[k].time - motion.frames[k - 1].time) == Status::Ok);
      const Eigen::VectorXd e =
          (rt.jointPositions() - truth.joints(motion.frames[k].time)).cwiseAbs() * 180 / kPi;
      sum += e.squaredNorm();
      count += e.size();
      worst = std::max(worst, e.maxCoeff());
    }
    const double rms = std::sqrt(sum / count);
    std::printf("self-retargeting from MVNX %-9s joint error rms %.2e deg, max %.2e deg\n",
                r.name.c_str(), rms, worst);
    CAPTURE(r.name, rms, worst);
    CHECK(rms < 0.05);
    CHECK(worst < 0.5);
  }
}

namespace {

double meanErrorDegrees(const std::string& robot, const std::string& config,
                        const std::filesystem::path& motionFile) {
  const MappingFile file = loadMapping((test::sourceDir() / "configs" / config).string());
  const Model model = loadUrdf(robot, file.floatingBase ? Base::Floating : Base::Fixed);
  const Motion motion = motionFile.extension() == ".bvh" ? readBvh(motionFile.string())
                                                         : readMvnx(motionFile.string());
  const LinkMap map = resolveMapping(file, model, motion);
  long nonFinite = 0, outside = 0;
  const RetargetingSummary summary = retargetMotion<LogMap>(
      model, file, map, motion, 0.0,
      [&](const HumanFrame&, const Pose& base, const Eigen::VectorXd& s) {
        nonFinite += !s.allFinite() || !base.R.allFinite() || !base.p.allFinite();
        for (int v = 0; v < s.size(); ++v)
          outside += s[v] < model.variable(v).limits.lower || s[v] > model.variable(v).limits.upper;
      });
  CHECK(nonFinite == 0);
  CHECK(outside == 0);
  CHECK(summary.notOk == 0);
  return summary.meanOverLinks() * 180 / kPi;
}

}  // namespace

TEST_CASE("Recordings onto the IIT 66-DoF human: MVNX < 1°, every CMU clip < 3°", "[mapping]") {
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping the recordings");
    return;
  }
  const std::string human =
      (test::sharedData() / "robots/human/humanSubject01_66dof.urdf").string();
  const auto motions = test::sharedData() / "motions";
  const double mocap = meanErrorDegrees(human, "human66.yaml", motions / "mvnx/test_mocap.mvnx");
  std::printf("test_mocap.mvnx onto human66: mean link error %.3f deg\n", mocap);
  CHECK(mocap < 1.0);
  for (const char* clip : {"02_01.bvh", "05_06.bvh", "13_26.bvh", "05_14_daz.bvh", "10_02_daz.bvh",
                           "13_32_daz.bvh", "16_36_daz.bvh", "131_03.bvh"}) {
    const double e = meanErrorDegrees(human, "human66.yaml", motions / "bvh" / clip);
    std::printf("%-14s onto human66: mean link error %.3f deg\n", clip, e);
    CAPTURE(clip, e);
    CHECK(e < 3.0);
  }
}

TEST_CASE("Calibration turns the person to face where the robot faces", "[mapping]") {
  // Guards the heading between the two worlds: iCub's root_link faces −x, the person +x. A
  // person raising the right arm forward must make iCub raise its right arm forward (towards
  // −x), not backward, which a world-frame copy of the human's rotations would ask for.
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping iCub");
    return;
  }
  const MappingFile file = loadMapping((test::sourceDir() / "configs/icub.yaml").string());
  const Model icub =
      loadUrdf((test::sharedData() / "robots/icub/iCubGazeboV2_5.urdf").string(), Base::Floating);
  const Model human = buildModel(humanDescription(), Base::Floating);
  Motion motion;
  motion.source = "<arm forward>";
  motion.frameRate = 100;
  motion.segments = mvnSegmentNames();
  auto frameAt = [&](double shoulderFlexion) {
    Data data(human);
    Eigen::VectorXd s = Eigen::VectorXd::Zero(human.variableCount());
    s[human.variableIndex("jRightShoulder_roty")] = shoulderFlexion;  // negative: forward
    forwardKinematics(human, data, Pose{}, s);
    HumanFrame f(23);
    for (int i = 0; i < 23; ++i)
      f.orientations[i] =
          Quaternion(updateFramePlacement(human, data, human.frameIndex(motion.segments[i])).R);
    return f;
  };
  motion.calibrationFrames.emplace_back("npose", frameAt(0.0));
  motion.frames.push_back(frameAt(-1.2));
  const LinkMap map = resolveMapping(file, icub, motion);
  DefaultRetargeter rt(icub, map);
  rt.initialize(motion.frames[0]);
  Data data(icub);
  forwardKinematics(icub, data, rt.basePose(), rt.jointPositions());
  const Vector3 hand = updateFramePlacement(icub, data, icub.frameIndex("r_hand")).p;
  const Vector3 shoulder = updateFramePlacement(icub, data, icub.frameIndex("r_upper_arm")).p;
  CAPTURE(hand.transpose(), shoulder.transpose());
  CHECK(hand.x() < shoulder.x() - 0.1);                      // forward of iCub is −x
  CHECK(rt.trackingErrors().maxCoeff() < 16.0 / 180 * kPi);  // 15° of elbow stop at most
}

namespace {

/// The shared robots other than the human models, with their shipped mapping files.
std::vector<std::pair<std::string, std::string>> sharedRobotMappings() {
  return {{"icub/iCubGazeboV2_5.urdf", "icub.yaml"},
          {"nao/nao_V50.urdf", "nao.yaml"},
          {"atlas/atlas_convex_hull.urdf", "atlas.yaml"},
          {"baxter/baxter.urdf", "baxter.yaml"}};
}

/// A shared robot loaded with its shipped mapping file (base mode as the file says).
struct MappedRobot {
  std::string config;
  MappingFile file;
  Model model;
};
std::vector<MappedRobot> loadSharedRobotMappings() {
  std::vector<MappedRobot> out;
  for (const auto& [urdf, config] : sharedRobotMappings()) {
    MappingFile file = loadMapping((test::sourceDir() / "configs" / config).string());
    Model model = loadUrdf((test::sharedData() / "robots" / urdf).string(),
                           file.floatingBase ? Base::Floating : Base::Fixed);
    out.push_back({config, std::move(file), std::move(model)});
  }
  return out;
}

Motion cmuClip(const char* clip) {
  return readBvh((test::sharedData() / "motions/bvh" / clip).string());
}

/// The streamed errors against the acceptance's static optimum: the same tick iterated 500
/// times on the frame's targets held still, from the streamed posture.
struct AgainstStaticOptimum {
  int sampled = 0;
  int within = 0;    // frames whose every link is within 0.5° of the optimum's
  double worst = 0;  // deg: the largest per-link excess on those where the iteration converged
  int cycling = 0;   // frames where the iteration has no limit (it ends moving > 1e-6 rad)
  bool lowerThanCycle = true;  // on those, the streamed potential ≤ that of the cycle's iterates
};

/// Σ w θ²/2 over the mapped links: the potential whose stationary points the log-map tick seeks.
double logPotential(DefaultRetargeter& rt) {
  const Eigen::VectorXd& e = rt.trackingErrors();
  double sum = 0;
  for (int i = 0; i < rt.linkCount(); ++i) sum += 0.5 * rt.linkWeight(i) * e[i] * e[i];
  return sum;
}

/// Streams the first 600 frames of `motion`, settling every frame when `converge` (retarget run
/// --converge), and compares every `every`-th frame with its static optimum. `velocityLimit` > 0
/// replaces the URDF's joint velocity limits.
AgainstStaticOptimum againstStaticOptimum(const Model& robot, const MappingFile& file,
                                          const Motion& motion, bool converge, int every,
                                          double velocityLimit = 0.0) {
  const LinkMap map = resolveMapping(file, robot, motion);
  DefaultRetargeter rt(robot, map);
  if (velocityLimit > 0) rt.constraint<JointVelocityLimits>().setAll(velocityLimit);
  rt.initialize(motion.frames.front());
  AgainstStaticOptimum out;
  for (std::size_t k = 1; k < std::min<std::size_t>(motion.frames.size(), 600); ++k) {
    REQUIRE(rt.setTargets(motion.frames[k]) == Status::Ok);
    const double dt = motion.frames[k].time - motion.frames[k - 1].time;
    REQUIRE(rt.step(dt) == Status::Ok);
    if (converge) REQUIRE(rt.settle(dt) == Status::Ok);
    if (k % every != 0) continue;
    const Eigen::VectorXd streamed = rt.trackingErrors();
    const double potential = logPotential(rt);
    auto still = rt;
    HumanFrame held = motion.frames[k];
    for (Vector3& w : held.angularVelocities) w.setZero();
    still.setTargets(held);
    Eigen::VectorXd before = still.jointPositions();
    double lowestOfLast = std::numeric_limits<double>::infinity();
    for (int it = 0; it < 500; ++it) {
      std::copy_n(still.jointPositions().data(), before.size(),
                  before.data());  // (GCC 12 warns of a false use-after-free on the assignment)
      still.step(dt);
      if (it >= 490) lowestOfLast = std::min(lowestOfLast, logPotential(still));
    }
    ++out.sampled;
    const double excess = (streamed - still.trackingErrors()).maxCoeff() * 180 / kPi;
    out.within += excess < 0.5;
    if ((still.jointPositions() - before).cwiseAbs().maxCoeff() > 1e-6) {
      // A full Gauss–Newton step too long for the non-linearity: the iteration swings between
      // postures (0.05-0.1 rad a step, measured), none of them an optimum.
      ++out.cycling;
      out.lowerThanCycle = out.lowerThanCycle && potential <= lowestOfLast + 1e-9;
    } else {
      out.worst = std::max(out.worst, excess);
    }
  }
  return out;
}

}  // namespace

TEST_CASE("Robots from CMU clips, --converge: each link within 0.5° of its frame's static optimum",
          "[mapping]") {
  // Guards Retargeter::settle as `retarget run --converge` uses it: at every 25th of the first
  // 600 frames of every CMU clip, on iCub, NAO, Atlas and Baxter, each link's error is within
  // 0.5° of the static optimum (the tick iterated to convergence on the frame, from the
  // streamed posture) wherever that iteration converges; where it does not (it cycles), the
  // streamed posture's weighted error is no higher than any posture of the cycle.
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping the robots");
    return;
  }
  for (const auto& [config, file, robot] : loadSharedRobotMappings()) {
    for (const char* clip : {"02_01.bvh", "05_06.bvh", "05_14_daz.bvh", "10_02_daz.bvh",
                             "131_03.bvh", "13_26.bvh", "13_32_daz.bvh", "16_36_daz.bvh"}) {
      const Motion motion = cmuClip(clip);
      const AgainstStaticOptimum c = againstStaticOptimum(robot, file, motion, true, 25);
      std::printf(
          "%-12s %-14s --converge: %d/%d frames within 0.5 deg, worst excess %.4f deg where the "
          "iteration converges; %d cycling, streamed potential lower: %s\n",
          config.c_str(), clip, c.within, c.sampled, c.worst, c.cycling,
          c.lowerThanCycle ? "yes" : "no");
      CAPTURE(config, clip, c.within, c.sampled, c.worst, c.cycling);
      CHECK(c.worst < 0.5);
      CHECK(c.lowerThanCycle);
      CHECK(c.cycling <= c.sampled / 10);
    }
  }
}

TEST_CASE("Robots from CMU clips, one step per frame: against the static optimum", "[mapping]") {
  // The default stream (one step per frame, within the velocity limits) against the same
  // optimum, with the URDF's velocity limits and with them lifted to 100 rad/s (docs/io.md has
  // the figures: where only the first is far, the robot is slower than the person). Every
  // frame within 0.5° where that holds (iCub on 13_26 and 02_01), and the measured count of
  // frames within elsewhere.
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping the robots");
    return;
  }
  // (config clip) → frames within 0.5°: with the URDF's velocity limits, and lifted.
  const std::map<std::string, std::pair<int, int>> expectedWithin = {
      {"icub.yaml 13_26.bvh", {11, 11}},      {"icub.yaml 02_01.bvh", {6, 6}},
      {"icub.yaml 10_02_daz.bvh", {9, 11}},   {"icub.yaml 131_03.bvh", {7, 9}},
      {"nao.yaml 13_26.bvh", {9, 8}},         {"nao.yaml 02_01.bvh", {3, 3}},
      {"nao.yaml 10_02_daz.bvh", {6, 8}},     {"nao.yaml 131_03.bvh", {4, 5}},
      {"atlas.yaml 13_26.bvh", {8, 8}},       {"atlas.yaml 02_01.bvh", {6, 6}},
      {"atlas.yaml 10_02_daz.bvh", {9, 9}},   {"atlas.yaml 131_03.bvh", {6, 9}},
      {"baxter.yaml 13_26.bvh", {0, 11}},     {"baxter.yaml 02_01.bvh", {0, 5}},
      {"baxter.yaml 10_02_daz.bvh", {3, 11}}, {"baxter.yaml 131_03.bvh", {1, 3}}};
  for (const auto& [config, file, robot] : loadSharedRobotMappings()) {
    for (const char* clip : {"13_26.bvh", "02_01.bvh", "10_02_daz.bvh", "131_03.bvh"}) {
      const Motion motion = cmuClip(clip);
      const AgainstStaticOptimum limited = againstStaticOptimum(robot, file, motion, false, 50);
      const AgainstStaticOptimum lifted =
          againstStaticOptimum(robot, file, motion, false, 50, 100.0);
      std::printf(
          "%-12s %-14s one step per frame: %d/%d frames within 0.5 deg (velocity limits "
          "lifted: %d/%d)\n",
          config.c_str(), clip, limited.within, limited.sampled, lifted.within, lifted.sampled);
      // Every cell asserted against its measured value (the calibration posture solved from each
      // clip's rest pose, 2026-12-17), one sampled frame of allowance for another compiler's
      // round-off: a regression of the fit on any robot shows.
      // Lifting the velocity limits fits no worse, to one sampled frame (it takes another path:
      // NAO on 13_26 measures 9 frames within limited, 8 lifted).
      const auto measured = expectedWithin.find(config + " " + clip);
      REQUIRE(measured != expectedWithin.end());
      CAPTURE(config, clip, limited.within, lifted.within);
      CHECK(limited.within >= measured->second.first - 1);
      CHECK(lifted.within >= measured->second.second - 1);
      CHECK(lifted.within >= limited.within - 1);
      if (config == "icub.yaml" &&
          (std::string(clip) == "13_26.bvh" || std::string(clip) == "02_01.bvh"))
        CHECK(limited.within == limited.sampled);
    }
  }
}

TEST_CASE("retargetMotion: velocity limits hold between frames, --converge trades them for fit",
          "[mapping]") {
  // Guards the velocity limits over whole frames in the offline loop (design.md §5: a Python IK
  // tool overshot them 27×), the summary's count of frames that exceed them, and what
  // --converge buys: a lower error, and frames faster than the robot can move.
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping the robots");
    return;
  }
  const MappingFile file = loadMapping((test::sourceDir() / "configs/baxter.yaml").string());
  const Model robot =
      loadUrdf((test::sharedData() / "robots/baxter/baxter.urdf").string(), Base::Fixed);
  Motion motion = readBvh((test::sharedData() / "motions/bvh/13_26.bvh").string());
  motion.frames.resize(600);
  const LinkMap map = resolveMapping(file, robot, motion);
  auto run = [&](bool converge) {
    OfflineOptions offline;
    offline.converge = converge;
    return retargetMotion<LogMap>(
        robot, file, map, motion, 0.0,
        [](const HumanFrame&, const Pose&, const Eigen::VectorXd&) {}, offline);
  };
  const RetargetingSummary streamed = run(false), converged = run(true);
  CHECK(streamed.velocityExceeded == 0);
  CHECK(streamed.settleIterations == 0);
  CHECK(converged.velocityExceeded > 0);  // Baxter's arms are slower than the dancer's
  CHECK(converged.settleIterations > converged.frames);
  CHECK(converged.meanOverLinks() < streamed.meanOverLinks());
  std::printf(
      "baxter 13_26 (600 frames): mean link error %.3f deg streamed, %.3f deg converged "
      "(%.1f settle iterations a frame, %ld frames faster than the velocity limits)\n",
      streamed.meanOverLinks() * 180 / kPi, converged.meanOverLinks() * 180 / kPi,
      double(converged.settleIterations) / double(converged.frames - 1),
      converged.velocityExceeded);
}

TEST_CASE("Fixed base: a person turning in place does not drag the arms round", "[mapping]") {
  // Guards LinkMap::turnSegment: the pelvis's turning about the vertical is taken out of every
  // frame for a robot that cannot turn; with remove_turning: false it is not.
  const Model robot =
      loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), Base::Fixed);
  ProceduralHumanMotion person;
  Motion motion = person.record(0.0, 100.0);  // the calibration frame and one frame
  const HumanFrame still = person.frame(0.0);
  motion.frames.clear();
  for (int k = 0; k < 100; ++k) {  // the same posture, turning by up to 1 rad about z
    HumanFrame f = still;
    const Matrix3 turn = axisAngle(Vector3::UnitZ(), 0.01 * k);
    for (int i = 0; i < f.segmentCount(); ++i) {
      f.orientations[i] = Quaternion(turn * f.orientations[i].toRotationMatrix());
      f.angularVelocities[i] = turn * f.angularVelocities[i] + Vector3(0, 0, 1.0);
    }
    f.time = 0.01 * k;
    motion.frames.push_back(f);
  }
  const std::string links =
      "links:\n  - {human: RightUpperArm, robot: r_upper_arm}\n  - {human: RightForeArm, robot: "
      "r_forearm}\n  - {human: LeftUpperArm, robot: l_upper_arm}\ncalibration: {frame: npose}\n";
  for (const bool remove : {true, false}) {
    const MappingFile file = parseMapping(std::string("floating_base: false\n") +
                                          (remove ? "" : "remove_turning: false\n") + links);
    const LinkMap map = resolveMapping(file, robot, motion);
    DefaultRetargeter rt(robot, map);
    rt.initialize(motion.frames.front());
    const Eigen::VectorXd first = rt.jointPositions();
    for (std::size_t k = 1; k < motion.frames.size(); ++k) {
      rt.setTargets(motion.frames[k]);
      rt.step(0.01);
    }
    const double moved = (rt.jointPositions() - first).cwiseAbs().maxCoeff();
    CAPTURE(remove, moved);
    if (remove)
      CHECK(moved < 1e-6);
    else
      CHECK(moved > 0.1);
  }
}

TEST_CASE("Every recording onto iCub, NAO, Atlas, Baxter: no NaN, limits hold, errors reported",
          "[mapping]") {
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping the recordings");
    return;
  }
  const auto robots = test::sharedData() / "robots";
  const auto motions = test::sharedData() / "motions";
  for (const auto& [urdf, config] : sharedRobotMappings()) {
    std::printf("%-12s", config.c_str());
    for (const char* clip :
         {"mvnx/test_mocap.mvnx", "mvnx/Meri-020.mvnx", "bvh/02_01.bvh", "bvh/05_06.bvh",
          "bvh/13_26.bvh", "bvh/05_14_daz.bvh", "bvh/10_02_daz.bvh", "bvh/13_32_daz.bvh",
          "bvh/16_36_daz.bvh", "bvh/131_03.bvh"}) {
      CAPTURE(config, clip);
      // meanErrorDegrees checks: no NaN, every joint inside its limits, every step Ok.
      std::printf(" %6.2f", meanErrorDegrees((robots / urdf).string(), config, motions / clip));
    }
    std::printf("  (mean link error, degrees)\n");
  }
}

TEST_CASE("Mapping checks: the silent mistakes are caught, naming the file and line", "[mapping]") {
  // Each check on the shipped humanoid and its mapping with one mistake made: two links on one
  // rigid body and Pelvis and T8 swapped are errors; robot_forward reversed and a calibration
  // joint in degrees are warnings. The unedited mapping raises none.
  std::ifstream in((test::sourceDir() / "configs/retarget_humanoid.yaml").string());
  const std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  const Model model =
      loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), Base::Floating);
  ProceduralHumanMotion person;
  const Motion motion = person.record(0.0, 100.0);
  const auto edited = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    REQUIRE(t.find(from) != std::string::npos);
    t.replace(t.find(from), from.size(), to);
    return parseMapping(t, "humanoid.yaml");
  };
  std::vector<std::string> warnings;
  resolveMapping(parseMapping(text, "humanoid.yaml"), model, motion, nullptr, &warnings);
  CHECK(warnings.empty());

  CHECK_THROWS_WITH(
      resolveMapping(edited("  - {human: LeftFoot, robot: l_foot}",
                            "  - {human: LeftFoot, robot: l_foot}\n"
                            "  - {human: LeftToe, robot: l_sole}"),
                     model, motion),
      "humanoid.yaml:21: robot link 'l_sole' (LeftToe) and 'l_foot' (LeftFoot, line 20) are one "
      "rigid body of robot 'retarget_humanoid' (body 'l_foot', fixed joints between them): it "
      "can follow one segment only; map one of them, or a link a joint moves");
  CHECK_THROWS_WITH(
      resolveMapping(edited("base: {human: Pelvis, robot: root_link}\nlinks:\n  - {human: T8,",
                            "base: {human: T8, robot: root_link}\nlinks:\n  - {human: Pelvis,"),
                     model, motion),
      "humanoid.yaml:5: the legs hang from 'root_link', mapped to T8, not from 'chest', mapped "
      "to Pelvis (line 7): are Pelvis and T8 swapped?");

  warnings.clear();
  resolveMapping(edited("floating_base: true", "floating_base: true\nrobot_forward: [-1, 0, 0]"),
                 model, motion, nullptr, &warnings);
  REQUIRE(warnings.size() == 1);
  CHECK(warnings[0] ==
        "humanoid.yaml: robot_forward [-1.00, 0.00, 0.00] contradicts the knees, which bend as if "
        "the robot faced [1.00, 0.00, 0.00] (180 deg away): set robot_forward to the base link's "
        "forward axis");
  warnings.clear();
  resolveMapping(edited("{frame: tpose, joints: {r_shoulder_roll: 1.5708,",
                        "{frame: tpose, joints: {r_shoulder_roll: 90,"),
                 model, motion, nullptr, &warnings);
  REQUIRE(warnings.size() == 1);
  CHECK(warnings[0] ==
        "humanoid.yaml:23: calibration: joint 'r_shoulder_roll' = 90 is outside its limits "
        "[-0.2, 2.8]");
}
