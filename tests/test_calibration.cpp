// The calibration posture solved from the person's frame (retargeting/calibration_posture.hpp),
// and the feet levelled where the person stands (offline/foot_levelling.hpp).
// What each test guards:
//  - a person who is the robot itself, in an A-pose with the legs spread, against a mapping
//    that lists a T-pose with straight legs: the solve recovers the shoulders' and hips' true
//    values (the person's limb directions are the robot's own), and moves nothing else;
//  - departures under the tolerance are the skeleton's own: the listed posture is kept whole;
//  - `calibration_posture: listed` keeps the listed posture for those who want it;
//  - on CMU 02_01 (a rest pose with the legs spread 20°) onto iCub: the hips solved to the
//    spread, and no frame with the feet crossed (measured from the written postures), where
//    the listed posture crossed them on most frames; a DAZ rest pose (straight legs) is left
//    as listed.

#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdio>

#include "retarget/io/bvh.hpp"
#include "retarget/io/mapping.hpp"
#include "retarget/model/urdf.hpp"
#include "retarget/offline/foot_levelling.hpp"
#include "retarget/offline/retarget_motion.hpp"
#include "retarget/quality/motion_quality.hpp"
#include "retarget/retargeting/calibration_posture.hpp"
#include "support.hpp"

using namespace retarget;

namespace {

Model humanoid() {
  return loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), Base::Floating);
}

/// The humanoid's links on the canonical segments, and the frame its own posture s gives: each
/// mapped segment at its link's world pose (base at the identity).
struct SelfPerson {
  Model model = humanoid();
  LinkMap map;
  SelfPerson() {
    // (segment, link): the trunk, then each limb's segment suffix and link suffix per side.
    map.segments = mvnSegmentNames();
    std::vector<std::pair<std::string, std::string>> pairs = {
        {"Pelvis", "root_link"}, {"T8", "chest"}, {"Head", "head"}};
    const char* limbs[][2] = {{"UpperArm", "upper_arm"}, {"ForeArm", "forearm"},
                              {"Hand", "hand"},          {"UpperLeg", "upper_leg"},
                              {"LowerLeg", "lower_leg"}, {"Foot", "foot"}};
    for (const auto& [side, prefix] : {std::pair{"Right", "r_"}, {"Left", "l_"}})
      for (const auto& limb : limbs)
        pairs.push_back({std::string(side) + limb[0], std::string(prefix) + limb[1]});
    for (const auto& [segment, link] : pairs) {
      const auto it = std::find(map.segments.begin(), map.segments.end(), segment);
      map.links.push_back({link, static_cast<int>(it - map.segments.begin())});
    }
  }
  HumanFrame frame(const Eigen::VectorXd& s) const {
    Data data(model);
    forwardKinematics(model, data, Pose{}, s);
    HumanFrame f(static_cast<int>(map.segments.size()));
    for (const MappedLink& link : map.links) {
      const Pose pose = updateFramePlacement(model, data, model.frameIndex(link.robotLink));
      f.orientations[link.segment] = Quaternion(pose.R);
      f.positions[link.segment] = pose.p;
    }
    return f;
  }
  int joint(const std::string& name) const { return model.variableIndex(name); }
};

}  // namespace

TEST_CASE("Calibration posture: the robot's own A-pose with spread legs, from a listed T-pose",
          "[calibration]") {
  SelfPerson p;
  const Model& m = p.model;
  Eigen::VectorXd tpose = Eigen::VectorXd::Zero(m.variableCount());
  tpose[p.joint("r_shoulder_roll")] = tpose[p.joint("l_shoulder_roll")] = 1.5708;
  Eigen::VectorXd person = tpose;  // arms 40° down, legs spread 20°
  person[p.joint("r_shoulder_roll")] -= 0.7;
  person[p.joint("l_shoulder_roll")] -= 0.7;
  // Which sign of hip roll spreads each leg does not matter here: the person is the robot.
  person[p.joint("r_hip_roll")] = 0.35;
  person[p.joint("l_hip_roll")] = 0.35;
  const HumanFrame f = p.frame(person);
  const CalibrationPosture solved =
      solveCalibrationPosture(m, p.map, mvnSegmentParents(), {&f}, tpose);
  std::printf("self A-pose: %d limbs, %.2f deg off at the listed T-pose, %.2e deg solved\n",
              solved.directions, solved.worstBefore * 180 / kPi, solved.worstAfter * 180 / kPi);
  CHECK(solved.solved);
  CHECK(solved.directions == 4);  // two upper arms, two upper legs
  CHECK(solved.worstBefore > 0.6);
  // The regularisation towards the listed joints (1e-4) shifts the optimum by about 1e-4 of the
  // departure: 7e-5 rad of direction measured on the 0.7 rad shoulders.
  CHECK(solved.worstAfter < 2e-4);
  for (int v = 0; v < m.variableCount(); ++v) {
    INFO(m.variable(v).name);
    CHECK(std::abs(solved.joints[v] - person[v]) < 1e-4);
  }
  SECTION("departures under 10° are left alone") {
    Eigen::VectorXd slight = tpose;
    slight[p.joint("r_hip_roll")] = 0.1;  // 5.7°
    slight[p.joint("l_shoulder_roll")] -= 0.15;
    const HumanFrame g = p.frame(slight);
    const CalibrationPosture kept =
        solveCalibrationPosture(m, p.map, mvnSegmentParents(), {&g}, tpose);
    CHECK_FALSE(kept.solved);
    CHECK(kept.joints == tpose);
  }
  SECTION("no positions, no solve") {
    HumanFrame g = f;
    g.positions.clear();
    const CalibrationPosture kept =
        solveCalibrationPosture(m, p.map, mvnSegmentParents(), {&g}, tpose);
    CHECK_FALSE(kept.solved);
    CHECK(kept.joints == tpose);
  }
}

TEST_CASE("Calibration posture: CMU rest poses onto iCub", "[calibration][data]") {
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping the CMU rest poses onto iCub");
    return;
  }
  const Model model =
      loadUrdf((test::sharedData() / "robots/icub/iCubGazeboV2_5.urdf").string(), Base::Floating);
  MappingFile file = loadMapping((test::sourceDir() / "configs/icub.yaml").string());
  // The calibration alone: without LimbOrder, which would hold the feet apart whatever the
  // calibration.
  OfflineOptions calibrationOnly;
  calibrationOnly.limbOrder = false;
  const auto crossedFeet = [&](const Motion& motion, const LinkMap& map) {
    MotionQuality quality(model, QualitySetup::from(model, map, {}));
    retargetMotion<LogMap>(
        model, file, map, motion, 0.0,
        [&](const HumanFrame& f, const Pose& base, const Eigen::VectorXd& s) {
          quality.add(f.time, base, s, f);
        },
        calibrationOnly);
    return quality.clip().feetCrossed;
  };
  const Motion spread = readBvh((test::sharedData() / "motions/bvh/02_01.bvh").string());
  CalibrationPosture posture;
  const LinkMap solvedMap = resolveMapping(file, model, spread, &posture);
  const double rRoll = posture.joints[model.variableIndex("r_hip_roll")];
  const double lRoll = posture.joints[model.variableIndex("l_hip_roll")];
  std::printf("02_01 onto iCub: hip roll solved %.3f / %.3f rad (listed 0)\n", rRoll, lRoll);
  CHECK(posture.solved);
  CHECK(std::abs(rRoll - 0.349) < 0.01);  // atan(2.45 / 6.73), the rest pose's spread
  CHECK(std::abs(lRoll - 0.349) < 0.01);
  const long solvedCrossed = crossedFeet(spread, solvedMap);
  file.solveCalibrationPosture = false;
  CalibrationPosture listed;
  const LinkMap listedMap = resolveMapping(file, model, spread, &listed);
  CHECK_FALSE(listed.solved);
  CHECK(listed.joints == listed.listed);
  const long listedCrossed = crossedFeet(spread, listedMap);
  std::printf("02_01 onto iCub: feet crossed on %ld frames solved, %ld listed (of %zu)\n",
              solvedCrossed, listedCrossed, spread.frames.size());
  CHECK(solvedCrossed == 0);
  CHECK(listedCrossed > 150);
  // A DAZ rest pose stands with straight legs: nothing to solve.
  file.solveCalibrationPosture = true;
  const Motion straight = readBvh((test::sharedData() / "motions/bvh/10_02_daz.bvh").string());
  CalibrationPosture daz;
  resolveMapping(file, model, straight, &daz);
  CHECK_FALSE(daz.solved);
  CHECK(daz.joints == daz.listed);
}

// Guards the feet levelled where the person stands (offline/foot_levelling.hpp): a person whose
// left foot stands turned by a known tilt against the calibration (the rest pose's foot) gets
// that foot's calibration turned by exactly that tilt, about a horizontal axis of the sole (its
// heading kept), so that the robot's sole at those targets is level; the right foot, level
// already, and a take too short to tell, are left as calibrated.
TEST_CASE("Foot levelling: a tilt the person stands with is taken out of the foot's calibration",
          "[calibration]") {
  const Model model = humanoid();
  LinkMap map;
  map.add("LeftFoot", "l_foot");
  map.add("RightFoot", "r_foot");
  MappingFile file;
  file.feet.push_back({"left", "l_sole", "LeftFoot", 0.16, 0.08, Vector3::Zero(), 1});
  file.feet.push_back({"right", "r_sole", "RightFoot", 0.16, 0.08, Vector3::Zero(), 2});
  std::vector<Sole> soles;
  for (const MappingFile::Foot& f : file.feet)
    soles.push_back(
        Sole::make(model.frameIndex(f.frame), f.frame, f.length, f.width, f.offset, "test"));
  Data data(model);
  forwardKinematics(model, data, Pose{}, Eigen::VectorXd::Zero(model.variableCount()));
  const Matrix3 leftFoot = updateFramePlacement(model, data, model.frameIndex("l_foot")).R;
  const Matrix3 rightFoot = updateFramePlacement(model, data, model.frameIndex("r_foot")).R;
  const Matrix3 leftSole = soles[0].pose(model, data).R;
  // The person's left foot turned by 12° about the foot's x and −8° about its y (toes down).
  Matrix3 tilt =
      axisAngle(Vector3::UnitX(), 12 * kPi / 180) * axisAngle(Vector3::UnitY(), -8 * kPi / 180);
  const double expected = std::acos((tilt.transpose() * Vector3::UnitZ()).z());
  const auto take = [&](int frames) {
    Motion motion;
    motion.segments = map.segments;
    for (int k = 0; k < frames; ++k) {
      HumanFrame f(2);
      f.time = k / 120.0;
      f.orientations[0] = Quaternion(leftFoot * tilt);
      f.orientations[1] = Quaternion(rightFoot);
      motion.frames.push_back(f);
    }
    return motion;
  };
  const auto standing = [](std::size_t frames) {
    PersonStance p;
    p.stance.assign(frames, FeetFlags{true, true, true, true});
    p.liftingSoon.assign(frames, FeetFlags{});
    return p;
  };
  const Motion motion = take(60);  // 0.5 s of weight on both feet
  LinkMap levelled = map;
  const std::vector<FootLevelling> result =
      levelFeet(levelled, model, file, motion, soles, standing(motion.frames.size()));
  REQUIRE(result.size() == 2);
  std::printf("foot levelling: left turned %.6f deg (the person's tilt %.6f), right %.2e\n",
              result[0].angle * 180 / kPi, expected * 180 / kPi, result[1].angle);
  CHECK(result[0].link == 0);
  CHECK(result[0].frames == 59);  // frame 0 is stance by default, not measured
  CHECK(result[0].angle == Approx(expected).margin(1e-12));
  // The robot's sole at the levelled target: flat, and turned about a horizontal axis only.
  const Matrix3 link_R_sole = leftFoot.transpose() * leftSole;
  const Matrix3 target = (leftFoot * tilt) * levelled.links[0].H_R_R * link_R_sole;
  CHECK((target.col(2) - Vector3::UnitZ()).norm() < 1e-12);
  const Matrix3 before = (leftFoot * tilt) * map.links[0].H_R_R * link_R_sole;
  CHECK(std::abs(log(before.transpose() * target).z()) < 1e-12);
  CHECK(result[1].angle < 1e-7);
  CHECK((levelled.links[1].H_R_R - map.links[1].H_R_R).norm() < 1e-7);
  // Under 0.25 s of weight: too few frames to say how the person stands; left as calibrated.
  const Motion brief = take(25);
  LinkMap untouched = map;
  const std::vector<FootLevelling> none =
      levelFeet(untouched, model, file, brief, soles, standing(brief.frames.size()));
  CHECK(none[0].angle == 0.0);
  CHECK((untouched.links[0].H_R_R - map.links[0].H_R_R).norm() == 0.0);
  // A foot whose weight-bearing frames stand it beyond kMaxLevelling off level (on its toes,
  // say) is no foot standing flat: left as calibrated, the angle it asked for reported.
  tilt = axisAngle(Vector3::UnitY(), 60 * kPi / 180);
  const Motion tiptoe = take(60);
  LinkMap steep = map;
  const std::vector<FootLevelling> skipped =
      levelFeet(steep, model, file, tiptoe, soles, standing(tiptoe.frames.size()));
  CHECK(skipped[0].angle == 0.0);
  CHECK(skipped[0].offLevel == Approx(60 * kPi / 180).margin(1e-9));
  CHECK((steep.links[0].H_R_R - map.links[0].H_R_R).norm() == 0.0);
}
