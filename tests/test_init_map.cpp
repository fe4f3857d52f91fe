// Drafted mappings (retarget init-map): the draft agrees with what was written by hand where
// the hand-written mapping is known right, and runs unedited on every robot.
#include <catch2/catch.hpp>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "retarget/init_map/mapping_draft.hpp"
#include "retarget/io/bvh.hpp"
#include "retarget/io/mapping.hpp"
#include "retarget/model/load_robot.hpp"
#include "retarget/offline/retarget_motion.hpp"
#include "retarget/quality/motion_quality.hpp"
#include "support.hpp"

using namespace retarget;

namespace {

struct Robot {
  std::string file, config;
  bool fixed = false;
};

/// The shared robots of test::sharedRobots() and the three MJCF models, each with the
/// hand-written mapping of configs/ its draft is compared with.
std::vector<Robot> sharedRobots() {
  const std::map<std::string, std::string> configs = {
      {"icub", "icub.yaml"},     {"nao", "nao.yaml"},         {"atlas", "atlas.yaml"},
      {"baxter", "baxter.yaml"}, {"human66", "human66.yaml"}, {"human48", "human48.yaml"}};
  std::vector<Robot> out;
  for (const test::RobotFile& r : test::sharedRobots())
    out.push_back({r.path.string(), configs.at(r.name), r.base == Base::Fixed});
  const auto mjcf = test::sharedData() / "robots/mjcf";
  out.push_back({(mjcf / "apptronik_apollo/apptronik_apollo.xml").string(), "apollo.yaml"});
  out.push_back(
      {(mjcf / "berkeley_humanoid/berkeley_humanoid.xml").string(), "berkeley_humanoid.yaml"});
  out.push_back({(mjcf / "fourier_n1/n1.xml").string(), "fourier_n1.yaml"});
  return out;
}

Model load(const Robot& r) {
  return loadRobot(r.file, r.fixed ? Base::Fixed : Base::Floating);
}

MappingFile draftFile(const Model& model) {
  std::ostringstream text;
  writeMappingDraft(text, model, draftMapping(model));
  return parseMapping(text.str(), "<draft of " + model.name() + ">");
}

/// human segment → the robot body its link is on.
std::map<std::string, int> bodies(const Model& model, const MappingFile& file) {
  std::map<std::string, int> out;
  for (const MappingFile::Link& l : file.links)
    out[l.human] = model.frame(model.frameIndex(l.robot)).body;
  return out;
}

std::map<std::string, double> poseJoints(const MappingFile& file, const std::string& frame) {
  for (const MappingFile::CalibrationPose& p : file.calibration)
    if (p.frame == frame) return p.joints;
  FAIL("no calibration pose " << frame);
  return {};
}

}  // namespace

TEST_CASE("init-map: the shipped humanoid's draft is its hand-written mapping", "[init_map]") {
  // Guards the whole draft on the one robot the repository ships: the links (the same body for
  // every segment), the forward axis, and the T-pose's shoulder rolls of ±π/2 that the
  // hand-written file lists; no shared data needed.
  const Model model =
      loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), Base::Floating);
  const MappingFile draft = draftFile(model);
  const MappingFile hand =
      loadMapping((test::sourceDir() / "configs/retarget_humanoid.yaml").string());
  CHECK(bodies(model, draft) == bodies(model, hand));
  CHECK((draft.robotForward - hand.robotForward).norm() < 1e-9);
  for (const std::string frame : {"npose", "tpose"}) {
    CAPTURE(frame);
    const auto want = poseJoints(hand, frame);
    auto got = poseJoints(draft, frame);
    CHECK(got.size() == want.size());
    for (const auto& [joint, value] : want) CHECK(got[joint] == Approx(value).margin(1e-4));
  }
  REQUIRE(draft.feet.size() == 2);
  CHECK(draft.feet[0].frame == "l_sole");
  CHECK(draft.feet[1].frame == "r_sole");
}

TEST_CASE("init-map: drafts of third-party robots agree with their hand-written mappings",
          "[init_map][data]") {
  // Each figure below was worked out by hand (configs/*.yaml): the links (on the same bodies),
  // NAO's and Atlas's calibration joints, and the soles that came from Apollo's corner sites,
  // Berkeley's collision box, N1's foot inertia and (the centre) Atlas's sole frame in Drake.
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: no third-party robots to draft");
    return;
  }
  for (const Robot& r : sharedRobots()) {
    CAPTURE(r.file);
    const Model model = load(r);
    const MappingFile draft = draftFile(model);
    const MappingFile hand = loadMapping((test::sourceDir() / "configs" / r.config).string());
    const auto drafted = bodies(model, draft), written = bodies(model, hand);
    // NAO's is the exception: its draft's upper arm is the body after the elbow yaw (the only
    // joint that twists the upper arm), where the hand-written file maps the one before it.
    if (r.config != "nao.yaml") {
      // Every drafted segment on the body the person chose (the hand-written human models also
      // map the spine, clavicles and toes, optionally).
      for (const auto& [segment, body] : drafted) {
        CAPTURE(segment);
        REQUIRE(written.count(segment));
        CHECK(written.at(segment) == body);
      }
      CHECK((draft.robotForward - hand.robotForward).norm() < 1e-9);
    }
    // NAO's T-pose as written lifts the arms by shoulder roll past its range (the draft keeps
    // within it, another way): only its N-pose is compared.
    if (r.config == "nao.yaml" || r.config == "atlas.yaml") {
      for (const std::string frame : {"npose", "tpose"}) {
        if (r.config == "nao.yaml" && frame == "tpose") continue;
        CAPTURE(frame);
        const auto want = poseJoints(hand, frame);
        auto got = poseJoints(draft, frame);
        for (const auto& [joint, value] : want) CHECK(got[joint] == Approx(value).margin(0.02));
      }
    }
    // Soles: the centre and the size the person gave, from the same model data.
    if (r.config == "apollo.yaml" || r.config == "berkeley_humanoid.yaml" ||
        r.config == "fourier_n1.yaml" || r.config == "atlas.yaml") {
      Data data(model);
      forwardKinematics(model, data, Pose::identity(),
                        Eigen::VectorXd::Zero(model.variableCount()));
      updateFramePlacements(model, data);
      REQUIRE(draft.feet.size() == 2);
      for (std::size_t i = 0; i < 2; ++i) {
        const MappingFile::Foot &d = draft.feet[i], &h = hand.feet[i];
        const Vector3 dc = data.oMf[std::size_t(model.frameIndex(d.frame))].act(d.offset);
        const Vector3 hc = data.oMf[std::size_t(model.frameIndex(h.frame))].act(h.offset);
        CHECK((dc - hc).norm() < 0.003);
        if (r.config == "atlas.yaml") continue;  // the hand-written size is Drake's, not the box's
        CHECK(d.length == Approx(h.length).margin(0.003));
        CHECK(d.width == Approx(h.width).margin(0.003));
      }
    }
  }
}

TEST_CASE("init-map: per-joint velocity limits count like the draft's one-for-all limit",
          "[init_map][data]") {
  // Guards the figures' joint speed against the limits the run enforced, joint by joint: the
  // human66 draft's `joint_velocity_limit` rewritten as the same limit on every joint, a run on
  // 02_01 must be the run of the draft, and the written postures' frames faster than a limit
  // must be the summary's (measured against the model's 1 rad/s placeholders instead: 342 of 0).
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: no human model to draft");
    return;
  }
  const Motion motion = readBvh((test::sharedData() / "motions/bvh/02_01.bvh").string());
  const Model model = loadRobot(
      (test::sharedData() / "robots/human/humanSubject01_66dof.urdf").string(), Base::Floating);
  const MappingFile common = draftFile(model);
  REQUIRE(common.jointVelocityLimit);
  MappingFile perJoint = common;
  perJoint.jointVelocityLimit.reset();
  for (int v = 0; v < model.variableCount(); ++v)
    perJoint.joints[model.variable(v).name].velocity = *common.jointVelocityLimit;
  const auto run = [&](const MappingFile& file) {
    const LinkMap map = resolveMapping(file, model, motion);
    MotionQuality quality(
        model, QualitySetup::from(model, map, {}, enforcedVelocityLimits(model, file).limits()));
    std::vector<Eigen::VectorXd> written;
    const RetargetingSummary summary = retargetMotion<LogMap>(
        model, file, map, motion, 0.0,
        [&](const HumanFrame& f, const Pose& base, const Eigen::VectorXd& s) {
          quality.add(f.time, base, s, f);
          written.push_back(s);
        });
    CHECK(quality.clip().velocityExceeded == summary.velocityExceeded);
    return written;
  };
  const std::vector<Eigen::VectorXd> a = run(common), b = run(perJoint);
  REQUIRE(a.size() == b.size());
  double largest = 0;
  for (std::size_t k = 0; k < a.size(); ++k)
    largest = std::max(largest, (a[k] - b[k]).cwiseAbs().maxCoeff());
  CHECK(largest == 0.0);
}

TEST_CASE("init-map: every draft runs CMU clips unedited, within 1 deg of its hand-written mapping",
          "[init_map][data]") {
  // Guards the acceptance on two clips: 02_01 (a walk from a rest pose with the legs spread)
  // and 16_36_daz (a T-pose rest, then elbows bent past NAO's 88.5° of flexion on most frames,
  // where the upper arm's weight decides what gives way). Each robot's draft read back,
  // resolved against the clip and retargeted over it: no NaN, within the joint limits, no step
  // not Ok, no frame with crossed feet or hands; and its mean link error, over the links both
  // map, within 1° of (or below) the hand-written mapping's on the same clip (measured: iCub
  // +0.66° and +0.96°, NAO −10.7° and +0.40°, every other robot within +0.05°; NAO's draft with
  // its upper arm at full weight gave +1.21° on 16_36_daz).
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: no third-party robots to draft");
    return;
  }
  for (const char* clip : {"02_01", "16_36_daz"}) {
    const Motion motion =
        readBvh((test::sharedData() / "motions/bvh" / (std::string(clip) + ".bvh")).string());
    for (const Robot& r : sharedRobots()) {
      CAPTURE(clip, r.file);
      const Model model = load(r);
      // Mean error per human segment over the clip, from one mapping.
      const auto run = [&](const MappingFile& file, bool checks) {
        std::vector<std::string> warnings;
        const LinkMap map = resolveMapping(file, model, motion, nullptr, &warnings);
        std::vector<SoleRectangle> soles;
        for (const MappingFile::Foot& foot : file.feet)
          soles.push_back({model.frameIndex(foot.frame), foot.length, foot.width, foot.offset});
        MotionQuality quality(
            model,
            QualitySetup::from(model, map, soles, enforcedVelocityLimits(model, file).limits()));
        long outside = 0, nonFinite = 0;
        const RetargetingSummary summary = retargetMotion<LogMap>(
            model, file, map, motion, 0.0,
            [&](const HumanFrame& f, const Pose& base, const Eigen::VectorXd& s) {
              quality.add(f.time, base, s, f);
              nonFinite += !s.allFinite() || !base.p.allFinite() || !base.R.allFinite();
              for (int i = 0; i < model.variableCount(); ++i)
                outside +=
                    s[i] < model.variable(i).limits.lower || s[i] > model.variable(i).limits.upper;
            });
        if (checks) {
          CHECK(warnings.empty());
          CHECK(summary.frames == long(motion.frames.size()));
          CHECK(summary.notOk == 0);
          CHECK(nonFinite == 0);
          CHECK(outside == 0);
          CHECK(quality.clip().feetCrossed == 0);
          CHECK(quality.clip().handsCrossed == 0);
        }
        // The written postures' joint speeds, measured against the limit the run enforced (a
        // draft's joint_velocity_limit replaces the human models' 1 rad/s placeholders), count
        // the frames the summary counts from the constraint.
        CHECK(quality.clip().velocityExceeded == summary.velocityExceeded);
        std::map<std::string, double> perSegment;
        for (std::size_t i = 0; i < map.links.size(); ++i)
          perSegment[map.segments[std::size_t(map.links[i].segment)]] = summary.meanError(int(i));
        return perSegment;
      };
      const auto drafted = run(draftFile(model), true);
      const auto written =
          run(loadMapping((test::sourceDir() / "configs" / r.config).string()), false);
      double draftSum = 0, handSum = 0;
      int common = 0;
      for (const auto& [segment, error] : drafted)
        if (written.count(segment)) {
          draftSum += error;
          handSum += written.at(segment);
          ++common;
        }
      REQUIRE(common > 0);
      const double draft = draftSum / common * 180 / kPi, hand = handSum / common * 180 / kPi;
      std::printf("%s onto %s: draft %.3f deg, hand-written %.3f deg over %d links\n", clip,
                  model.name().c_str(), draft, hand, common);
      CHECK(draft <= hand + 1.0);
    }
  }
}

namespace {

/// A biped written for the sole tests: a pelvis, per leg a hip, a knee (one-sided) and an
/// ankle, and a foot whose collision is `footCollision` (URDF text).
std::string biped(const std::string& footCollision) {
  std::string legs;
  for (const auto& [side, y] : {std::pair{"l", 0.1}, std::pair{"r", -0.1}}) {
    const std::string s = side;
    const auto joint = [&](const std::string& name, const std::string& parent,
                           const std::string& child, const std::string& xyz,
                           const std::string& limits) {
      return "<joint name='" + name + "' type='revolute'><parent link='" + parent +
             "'/><child link='" + child + "'/><origin xyz='" + xyz +
             "'/><axis xyz='0 1 0'/><limit " + limits + " effort='1' velocity='5'/></joint>";
    };
    legs += "<link name='" + s + "_thigh'/><link name='" + s + "_shank'/><link name='" + s +
            "_foot'><collision>" + footCollision + "</collision></link>" +
            joint(s + "_hip", "pelvis", s + "_thigh", "0 " + std::to_string(y) + " 0",
                  "lower='-1' upper='1'") +
            joint(s + "_knee", s + "_thigh", s + "_shank", "0 0 -0.4", "lower='0' upper='2'") +
            joint(s + "_ankle", s + "_shank", s + "_foot", "0 0 -0.4", "lower='-1' upper='1'");
  }
  return "<robot name='biped'><link name='pelvis'/>" + legs + "</robot>";
}

}  // namespace

TEST_CASE("init-map: collision shapes are read from URDF and MJCF", "[init_map][model]") {
  // Guards the shapes a sole is found from: type, size convention (half extents, half length)
  // and placement, as written in each format; meshes and visual geoms are not shapes.
  const ModelDescription urdf = urdfDescriptionFromString(
      "<robot name='r'><link name='a'>"
      "<collision><origin xyz='0.1 0 -0.05' rpy='0 0 1.5707963267948966'/>"
      "<geometry><box size='0.2 0.1 0.04'/></geometry></collision>"
      "<collision><geometry><cylinder radius='0.03' length='0.1'/></geometry></collision>"
      "<collision><geometry><sphere radius='0.02'/></geometry></collision>"
      "<collision><geometry><mesh filename='foot.stl'/></geometry></collision>"
      "</link></robot>");
  REQUIRE(urdf.links.size() == 1);
  const auto& u = urdf.links[0].collisions;
  REQUIRE(u.size() == 3);
  CHECK(u[0].type == CollisionShape::Type::Box);
  CHECK((u[0].size - Vector3(0.1, 0.05, 0.02)).norm() < 1e-15);
  CHECK((u[0].link_M_shape.p - Vector3(0.1, 0, -0.05)).norm() < 1e-15);
  CHECK((u[0].link_M_shape.R * Vector3::UnitX() - Vector3::UnitY()).norm() < 1e-12);
  CHECK(u[1].type == CollisionShape::Type::Cylinder);
  CHECK((u[1].size - Vector3(0.03, 0.05, 0)).norm() < 1e-15);
  CHECK(u[2].type == CollisionShape::Type::Sphere);
  CHECK(u[2].size.x() == 0.02);
  const MjcfDescription mjcf = mjcfDescriptionFromString(
      "<mujoco><worldbody><body name='b'><freejoint/>"
      "<geom type='box' size='0.1 0.05 0.02' pos='0.1 0 -0.05'/>"
      "<geom type='capsule' fromto='0 0 0 0 0 -0.2' size='0.03'/>"
      "<geom type='box' size='1 1 1' contype='0' conaffinity='0'/>"
      "</body></worldbody></mujoco>");
  const LinkDescription* b = nullptr;
  for (const LinkDescription& l : mjcf.description.links)
    if (l.name == "b") b = &l;
  REQUIRE(b);
  REQUIRE(b->collisions.size() == 2);
  CHECK(b->collisions[0].type == CollisionShape::Type::Box);
  CHECK((b->collisions[0].size - Vector3(0.1, 0.05, 0.02)).norm() < 1e-15);
  CHECK((b->collisions[0].link_M_shape.p - Vector3(0.1, 0, -0.05)).norm() < 1e-15);
  CHECK(b->collisions[1].type == CollisionShape::Type::Capsule);
  CHECK((b->collisions[1].size - Vector3(0.03, 0.1, 0)).norm() < 1e-15);
  CHECK((b->collisions[1].link_M_shape.p - Vector3(0, 0, -0.1)).norm() < 1e-15);
}

TEST_CASE("init-map: a sole from the foot's collision shapes", "[init_map]") {
  // Guards guessSole against soles worked out from the written shapes: a box's bottom face, a
  // vertical cylinder's bottom disc (its bounding square), and a ball foot, which has no sole
  // to read (the draft then falls back to proportion).
  struct Case {
    std::string collision;
    double length, width;
    Vector3 centre;  // in the foot frame
    SoleGuess::Source source;
  };
  const std::vector<Case> cases = {
      {"<origin xyz='0.05 0 -0.06'/><geometry><box size='0.2 0.1 0.04'/></geometry>", 0.2, 0.1,
       Vector3(0.05, 0, -0.08), SoleGuess::Source::Collision},
      {"<origin xyz='0.02 0 -0.05'/><geometry><cylinder radius='0.06' length='0.02'/></geometry>",
       0.12, 0.12, Vector3(0.02, 0, -0.06), SoleGuess::Source::Collision},
      {"<geometry><sphere radius='0.01'/></geometry>", 0.25 * 0.8, 0.45 * 0.25 * 0.8,
       Vector3::Zero(), SoleGuess::Source::Proportion},
  };
  for (const Case& c : cases) {
    CAPTURE(c.collision);
    const Model model = loadUrdfString(biped(c.collision), Base::Floating);
    const RobotLayout layout = findRobotLayout(model);
    REQUIRE(layout.leftLeg.end >= 0);
    REQUIRE(model.body(layout.leftLeg.end).name == "l_foot");
    const SoleGuess sole = guessSole(
        model, layout.leftLeg, Eigen::VectorXd::Zero(model.variableCount()), Vector3::UnitX());
    CHECK(sole.source == c.source);
    CHECK(model.frame(sole.frame).name == "l_foot");
    CHECK(sole.length == Approx(c.length).margin(1e-3));
    CHECK(sole.width == Approx(c.width).margin(1e-3));
    if (c.source == SoleGuess::Source::Collision) CHECK((sole.offset - c.centre).norm() < 1e-3);
  }
}

TEST_CASE("init-map: a sole from a foot's collision mesh (STL, OBJ)", "[init_map][model]") {
  // Guards the mesh path: a binary STL in millimetres found through `package://` (scale 0.001)
  // and an ASCII OBJ beside the URDF give the sole of the box they are the corners of, as the
  // box primitive does in the test above (0.2 x 0.1 centred at (0.05, 0, -0.08)); a mesh whose
  // file is absent is left out (the draft falls back to proportion).
  namespace fs = std::filesystem;
  const fs::path root = fs::temp_directory_path() / "retarget_mesh_test";
  fs::remove_all(root);
  fs::create_directories(root / "feet_pkg/meshes");
  fs::create_directories(root / "feet_pkg/urdf");
  std::vector<Vector3> corners;  // the box 0.2 x 0.1 x 0.04 at (0.05, 0, -0.06), in metres
  for (int i = 0; i < 8; ++i)
    corners.push_back(Vector3(0.05, 0, -0.06) + Vector3((i & 1 ? 0.1 : -0.1),
                                                        (i & 2 ? 0.05 : -0.05),
                                                        (i & 4 ? 0.02 : -0.02)));
  {
    std::ofstream stl(root / "feet_pkg/meshes/foot.stl", std::ios::binary);
    const std::string header(80, ' ');
    stl.write(header.data(), 80);
    const std::uint32_t triangles = 4;  // 12 vertices, each corner at least once
    stl.write(reinterpret_cast<const char*>(&triangles), 4);
    for (std::uint32_t t = 0; t < triangles; ++t) {
      const float normal[3] = {0, 0, 1};
      stl.write(reinterpret_cast<const char*>(normal), 12);
      for (int v = 0; v < 3; ++v) {
        const Vector3 c = 1000.0 * corners[(3 * t + std::uint32_t(v)) % 8];  // millimetres
        const float xyz[3] = {float(c.x()), float(c.y()), float(c.z())};
        stl.write(reinterpret_cast<const char*>(xyz), 12);
      }
      const std::uint16_t attribute = 0;
      stl.write(reinterpret_cast<const char*>(&attribute), 2);
    }
    std::ofstream obj(root / "feet_pkg/urdf/foot.obj");
    obj << "# a box\n";
    for (const Vector3& c : corners) obj << "v " << c.x() << " " << c.y() << " " << c.z() << "\n";
    obj << "f 1 2 3\n";
  }
  struct Case {
    std::string collision;
    SoleGuess::Source source;
  };
  for (const Case& c : std::vector<Case>{
           {"<geometry><mesh filename='package://feet_pkg/meshes/foot.stl' scale='0.001 0.001 "
            "0.001'/></geometry>",
            SoleGuess::Source::Collision},
           {"<geometry><mesh filename='foot.obj'/></geometry>", SoleGuess::Source::Collision},
           {"<geometry><mesh filename='package://feet_pkg/meshes/absent.stl'/></geometry>",
            SoleGuess::Source::Proportion}}) {
    CAPTURE(c.collision);
    const fs::path urdf = root / "feet_pkg/urdf/biped.urdf";
    std::ofstream(urdf) << biped(c.collision);
    const Model model = loadUrdf(urdf.string(), Base::Floating);
    const RobotLayout layout = findRobotLayout(model);
    const SoleGuess sole = guessSole(
        model, layout.leftLeg, Eigen::VectorXd::Zero(model.variableCount()), Vector3::UnitX());
    CHECK(sole.source == c.source);
    if (c.source != SoleGuess::Source::Collision) continue;
    CHECK(sole.length == Approx(0.2).margin(1e-6));
    CHECK(sole.width == Approx(0.1).margin(1e-6));
    CHECK((sole.offset - Vector3(0.05, 0, -0.08)).norm() < 1e-6);
  }
  fs::remove_all(root);
}
