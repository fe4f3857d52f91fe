// The MJCF reader against an independent implementation: Debian's MuJoCo (2.2.2) loads the same
// file, both are put in the same random configurations, and every body's pose, mass, centre of
// mass and inertia, every site's pose and the robot's CoM must agree to 1e-10. MuJoCo 2.2.2
// predates some of what current models write (<frame>, gravcomp, actuatorfrcrange, ...): its copy
// is stripped of those, none of which moves a body or changes a mass (meshes go too: they are not
// shipped, and these models give every body an explicit inertial). What the copy loses (sites in
// frames) is checked by hand-computed poses.

#include <mujoco/mujoco.h>
#include <tinyxml2.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>

#include "retarget/io/bvh.hpp"
#include "retarget/io/mapping.hpp"
#include "retarget/kinematics/center_of_mass.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/model/load_robot.hpp"
#include "retarget/offline/retarget_motion.hpp"
#include "retarget/quality/motion_quality.hpp"
#include "support.hpp"

using namespace retarget;

namespace {

/// Removes from an MJCF document what MuJoCo 2.2.2 rejects and what it cannot load without the
/// meshes; sets autolimits, the default of every MuJoCo since 2.3.0.
void stripForMujoco222(tinyxml2::XMLElement* e) {
  static const std::set<std::string> attributes = {"gravcomp", "actuatorfrcrange",
                                                   "actuatorfrclimited", "content_type"};
  static const std::set<std::string> elements = {"frame",    "mesh",  "actuator", "option",
                                                 "position", "motor", "keyframe"};
  for (tinyxml2::XMLElement* c = e->FirstChildElement(); c;) {
    tinyxml2::XMLElement* next = c->NextSiblingElement();
    const std::string tag = c->Name();
    if (elements.count(tag) || (tag == "geom" && c->Attribute("mesh"))) {
      e->DeleteChild(c);
    } else {
      for (const std::string& a : attributes) c->DeleteAttribute(a.c_str());
      stripForMujoco222(c);
    }
    c = next;
  }
}

struct Mujoco {
  mjModel* m = nullptr;
  mjData* d = nullptr;
  explicit Mujoco(const std::string& xml, bool strip) {
    tinyxml2::XMLDocument doc;
    REQUIRE(doc.Parse(xml.c_str()) == tinyxml2::XML_SUCCESS);
    if (strip) {
      stripForMujoco222(doc.RootElement());
      tinyxml2::XMLElement* compiler = doc.RootElement()->FirstChildElement("compiler");
      if (!compiler) compiler = doc.RootElement()->InsertNewChildElement("compiler");
      compiler->SetAttribute("autolimits", "true");
    }
    const auto path = std::filesystem::temp_directory_path() / "retarget_mjcf_test.xml";
    REQUIRE(doc.SaveFile(path.c_str()) == tinyxml2::XML_SUCCESS);
    char error[1000] = "";
    m = mj_loadXML(path.c_str(), nullptr, error, sizeof error);
    INFO("MuJoCo: " << error);
    REQUIRE(m);
    d = mj_makeData(m);
  }
  ~Mujoco() {
    if (d) mj_deleteData(d);
    if (m) mj_deleteModel(m);
  }
  Mujoco(const Mujoco&) = delete;
  Mujoco& operator=(const Mujoco&) = delete;
};

// Measured: at most 1.3e-15 (m, rotation entries, kg, kg m²) over 50 configurations of each
// shared model; round-off of two sums of a dozen products.
constexpr double kAgree = 5e-15;

std::string readText(const std::filesystem::path& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

Matrix3 mujocoMatrix(const mjtNum* m) {
  Matrix3 R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = m[3 * r + c];
  return R;
}

/// The largest disagreements over the trials: body and site poses (m, and rotation entries),
/// body masses (kg), body CoMs (m), body inertias (kg m²), the robot's CoM (m).
struct Disagreement {
  double pose = 0, mass = 0, com = 0, inertia = 0, robotCom = 0;
  int bodies = 0, sites = 0;  // compared per trial
};

Disagreement compare(const Model& model, Mujoco& mj, int trials) {
  const mjModel* m = mj.m;
  mjData* d = mj.d;
  Data data(model);
  std::mt19937_64 rng(7);
  Disagreement out;
  const auto name = [&](mjtObj type, int id) -> std::string {
    const char* n = mj_id2name(m, type, id);
    return n ? n : "";
  };
  // MuJoCo's joints → our joint positions: the body our model gives each joint.
  std::vector<int> bodyOfJoint(m->njnt, -1);
  for (int j = 0; j < m->njnt; ++j) {
    if (m->jnt_type[j] == mjJNT_FREE) continue;
    const int b = m->jnt_bodyid[j];
    std::string jointName = name(mjOBJ_JOINT, j);
    if (jointName.empty()) {
      const std::string body =
          name(mjOBJ_BODY, b).empty() ? "body" + std::to_string(b) : name(mjOBJ_BODY, b);
      jointName = body + "_joint" + std::to_string(j - m->body_jntadr[b]);
    }
    for (int ours = 1; ours < model.bodyCount(); ++ours)
      if (model.body(ours).joint == jointName) bodyOfJoint[j] = ours;
    INFO("joint " << jointName);
    REQUIRE(bodyOfJoint[j] > 0);
  }
  for (int trial = 0; trial < trials; ++trial) {
    const Eigen::VectorXd s = test::randomJoints(model, rng);
    const Pose base{randomRotation(rng),
                    Vector3(uniformIn(rng, -1, 1), uniformIn(rng, -1, 1), uniformIn(rng, 0, 2))};
    forwardKinematics(model, data, base, s);
    updateFramePlacements(model, data);
    const Vector3 com = centerOfMass(model, data);
    for (int j = 0; j < m->njnt; ++j) {
      const int adr = m->jnt_qposadr[j];
      if (m->jnt_type[j] == mjJNT_FREE) {
        const Quaternion q(base.R);
        for (int k = 0; k < 3; ++k) d->qpos[adr + k] = base.p[k];
        d->qpos[adr + 3] = q.w();
        d->qpos[adr + 4] = q.x();
        d->qpos[adr + 5] = q.y();
        d->qpos[adr + 6] = q.z();
      } else {
        d->qpos[adr] = jointPosition(model.body(bodyOfJoint[j]), s);
      }
    }
    mj_kinematics(m, d);
    mj_comPos(m, d);
    out.bodies = out.sites = 0;
    for (int b = 1; b < m->nbody; ++b) {
      const std::string n =
          name(mjOBJ_BODY, b).empty() ? "body" + std::to_string(b) : name(mjOBJ_BODY, b);
      const int f = model.findFrame(n);
      if (f < 0) continue;  // scenery beside a floating robot
      ++out.bodies;
      const Pose& ours = data.oMf[f];
      const Inertial& in = model.frame(f).inertial;
      out.pose = std::max({out.pose, (ours.p - Vector3(d->xpos + 3 * b)).cwiseAbs().maxCoeff(),
                           (ours.R - mujocoMatrix(d->xmat + 9 * b)).cwiseAbs().maxCoeff()});
      out.mass = std::max(out.mass, std::abs(in.mass - m->body_mass[b]));
      if (m->body_mass[b] > 0) {
        out.com =
            std::max(out.com, (ours.act(in.com) - Vector3(d->xipos + 3 * b)).cwiseAbs().maxCoeff());
        const Matrix3 Ri = mujocoMatrix(d->ximat + 9 * b);
        const Matrix3 theirs = Ri * Vector3(m->body_inertia + 3 * b).asDiagonal() * Ri.transpose();
        out.inertia = std::max(
            out.inertia, (ours.R * in.inertia * ours.R.transpose() - theirs).cwiseAbs().maxCoeff());
      }
    }
    for (int i = 0; i < m->nsite; ++i) {
      const int f = model.findFrame(name(mjOBJ_SITE, i));
      if (f < 0) continue;
      ++out.sites;
      const Pose& ours = data.oMf[f];
      out.pose = std::max({out.pose, (ours.p - Vector3(d->site_xpos + 3 * i)).cwiseAbs().maxCoeff(),
                           (ours.R - mujocoMatrix(d->site_xmat + 9 * i)).cwiseAbs().maxCoeff()});
    }
    out.robotCom = std::max(out.robotCom, (com - Vector3(d->subtree_com)).cwiseAbs().maxCoeff());
  }
  return out;
}

}  // namespace

TEST_CASE("MJCF: poses, masses, inertias and the CoM agree with MuJoCo on the shared models",
          "[mjcf]") {
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: no MJCF models to compare");
    return;
  }
  const auto dir = test::sharedData() / "robots/mjcf";
  // Bodies and sites MuJoCo's copy keeps (the foot sites of Apollo are in <frame>s, checked by
  // hand below); floating bases: all three have a free joint.
  const std::vector<std::tuple<std::string, int, int>> robots = {
      {"apptronik_apollo/apptronik_apollo.xml", 35, 1},
      {"berkeley_humanoid/berkeley_humanoid.xml", 13, 3},
      {"fourier_n1/n1.xml", 29, 1}};
  for (const auto& [file, bodies, sites] : robots) {
    CAPTURE(file);
    const MjcfDescription description = mjcfDescriptionFromFile((dir / file).string());
    CHECK(description.base == Base::Floating);
    const Model model = buildModel(description.description, description.base);
    Mujoco mj(readText(dir / file), true);
    const Disagreement e = compare(model, mj, 50);
    CHECK(e.bodies == bodies);
    CHECK(e.sites == sites);
    CHECK(e.pose < kAgree);
    CHECK(e.mass < kAgree);
    CHECK(e.com < kAgree);
    CHECK(e.inertia < kAgree);
    CHECK(e.robotCom < kAgree);
    CHECK(std::abs(model.totalMass() - mj_getTotalmass(mj.m)) < kAgree * model.totalMass());
  }
}

namespace {

// Every feature the reader supports that MuJoCo 2.2.2 also reads: degrees and an extrinsic
// Euler sequence, axisangle, xyaxes, zaxis, unnormalised quats; nested default classes,
// childclass and class; a free joint; two joints in one body with anchors off its origin, a
// `ref`; a slide; an unlimited hinge; an equality as a mimic joint with offsets and refs; inertia
// from primitive geoms (box, sphere, capsule and cylinder by fromto, ellipsoid, a mass
// attribute, a density, a geom outside inertiagrouprange, a massless geom) and from an
// <inertial> with fullinertia; an unnamed body; sites.
const char* const kFeatures = R"(<mujoco model="features">
  <compiler angle="degree" eulerseq="ZYX" autolimits="true" inertiagrouprange="0 3"/>
  <default>
    <joint axis="0 1 0" range="-90 90"/>
    <geom density="500"/>
    <default class="limb">
      <joint axis="1 0 0" damping="1"/>
      <geom type="capsule" size="0.03"/>
      <default class="tip">
        <site size="0.01"/>
        <geom type="box" size="0.02 0.03 0.04"/>
      </default>
    </default>
  </default>
  <worldbody>
    <geom type="plane" size="1 1 0.1"/>
    <body name="base" pos="0 0 1" euler="10 20 30">
      <freejoint name="root"/>
      <geom type="box" size="0.1 0.2 0.3" euler="5 0 0"/>
      <geom type="sphere" size="0.05" pos="0 0 0.3" mass="2"/>
      <geom type="sphere" size="0.5" group="4"/>
      <geom type="sphere" size="0.5" mass="0"/>
      <body name="a" pos="0.1 0 0" axisangle="1 1 0 30" childclass="limb">
        <joint name="a1" pos="0.05 0 0"/>
        <joint name="a2" axis="0 0 1" pos="0 0.02 0.01" ref="10"/>
        <geom fromto="0 0 0 0 0.1 -0.3"/>
        <body name="b" pos="0 0 -0.3" xyaxes="0 1 0 -1 0.2 0">
          <joint name="b1" type="slide" axis="0 0 1" range="-0.1 0.1" ref="0.02"/>
          <inertial pos="0 0 -0.1" mass="0.7"
                    fullinertia="0.02 0.025 0.03 0.001 0.002 0.003"/>
          <body name="c" pos="0 0 -0.2" zaxis="0 1 1" childclass="tip">
            <joint name="c1" class="limb" limited="false"/>
            <geom/>
            <geom type="cylinder" size="0.02 0.05" quat="1 1 0 0"/>
            <geom type="ellipsoid" size="0.01 0.02 0.03" pos="0 0 -0.02"/>
            <site name="c_site" pos="0 0 -0.05" euler="0 90 0"/>
            <body pos="0.1 0 0" euler="0 0 45">
              <geom type="sphere" size="0.02"/>
              <site name="tip_site" zaxis="0 0 -1"/>
            </body>
          </body>
        </body>
      </body>
      <body name="m" pos="-0.1 0 0">
        <joint name="m1" axis="0 1 0" range="-45 45" ref="5"/>
        <geom type="cylinder" fromto="0 0 0 0.2 0 0.1" size="0.02"/>
        <body name="m2body" pos="0.2 0 0">
          <joint name="m2" axis="1 0 0" range="-90 90" ref="-3"/>
          <geom size="0.03"/>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <joint joint1="m2" joint2="m1" polycoef="0.1 -0.5 0 0 0"/>
  </equality>
</mujoco>)";

}  // namespace

TEST_CASE("MJCF: every supported feature MuJoCo 2.2.2 also reads agrees with it", "[mjcf]") {
  const MjcfDescription description = mjcfDescriptionFromString(kFeatures, "features.xml");
  CHECK(description.base == Base::Floating);
  const Model model = buildModel(description.description, description.base);
  Mujoco mj(kFeatures, false);
  const Disagreement e = compare(model, mj, 100);
  CHECK(e.bodies == 7);  // base, a, b, c, the unnamed body, m, m2body
  CHECK(e.sites == 2);
  CHECK(e.pose < kAgree);
  CHECK(e.mass < kAgree * 10);  // densities times volumes of a few litres
  CHECK(e.com < kAgree);
  // MuJoCo diagonalises b's fullinertia iteratively (its principal axes to about 6e-9
  // relative; measured 1.7e-10 kg m² on moments of 0.03): compared within that, and ours
  // against the written matrix exactly.
  CHECK(e.inertia < 1e-9);
  Matrix3 full;
  full << 0.02, 0.001, 0.002, 0.001, 0.025, 0.003, 0.002, 0.003, 0.03;
  CHECK((model.frame(model.frameIndex("b")).inertial.inertia - full).cwiseAbs().maxCoeff() == 0.0);
  CHECK(e.robotCom < kAgree);
  // The mimic joint is not a variable; its motion satisfies MuJoCo's own equality residual.
  CHECK(model.findVariable("m2") < 0);
  CHECK(model.variable(model.variableIndex("c1")).type == JointType::Continuous);
  {
    Data data(model);
    std::mt19937_64 rng(3);
    double residual = 0;
    int equalityRows = 0;
    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::VectorXd s = test::randomJoints(model, rng);
      for (int j = 0; j < mj.m->njnt; ++j) {
        if (mj.m->jnt_type[j] == mjJNT_FREE) {
          for (int k = 0; k < 7; ++k) mj.d->qpos[mj.m->jnt_qposadr[j] + k] = k == 3 ? 1.0 : 0.0;
          continue;
        }
        const std::string n = mj_id2name(mj.m, mjOBJ_JOINT, j);
        for (int b = 1; b < model.bodyCount(); ++b)
          if (model.body(b).joint == n)
            mj.d->qpos[mj.m->jnt_qposadr[j]] = jointPosition(model.body(b), s);
      }
      mj_forward(mj.m, mj.d);
      for (int r = 0; r < mj.d->nefc; ++r)
        if (mj.d->efc_type[r] == mjCNSTR_EQUALITY) {
          ++equalityRows;
          residual = std::max(residual, std::abs(mj.d->efc_pos[r]));
        }
    }
    CHECK(equalityRows == 20);
    CHECK(residual < 1e-15);
  }
}

TEST_CASE("MJCF: frames and their childclass place what they hold, as computed by hand", "[mjcf]") {
  // MuJoCo 2.2.2 has no <frame>: the poses are worked out by hand. The world frame turns 90°
  // about z and lifts 1 m; in the arm, a frame 1 m along x gives its sites a class whose pos is
  // 0.5 m up, and a frame inside it turns 180° about x.
  const char* xml = R"(<mujoco model="frames">
    <compiler angle="radian"/>
    <default><default class="up"><site pos="0 0 0.5"/></default></default>
    <worldbody>
      <frame pos="0 0 1" euler="0 0 1.5707963267948966">
        <body name="arm">
          <joint name="j" axis="0 0 1"/>
          <frame pos="1 0 0" childclass="up">
            <site name="tip"/>
            <frame quat="0 1 0 0"><site name="under" pos="0 1 0"/></frame>
          </frame>
        </body>
      </frame>
    </worldbody>
  </mujoco>)";
  const MjcfDescription d = mjcfDescriptionFromString(xml, "frames.xml");
  CHECK(d.base == Base::Fixed);
  const Model model = buildModel(d.description, d.base);
  Data data(model);
  const auto placed = [&](double j, const char* frame) {
    forwardKinematics(model, data, Pose::identity(), Eigen::VectorXd::Constant(1, j));
    return updateFramePlacement(model, data, model.frameIndex(frame));
  };
  const Matrix3 Rz90 = Eigen::AngleAxisd(kPi / 2, Vector3::UnitZ()).toRotationMatrix();
  const Matrix3 Rx180 = Eigen::AngleAxisd(kPi, Vector3::UnitX()).toRotationMatrix();
  CHECK((placed(0, "tip").p - Vector3(0, 1, 1.5)).norm() < 1e-15);
  CHECK((placed(0, "tip").R - Rz90).norm() < 1e-15);
  CHECK((placed(0, "under").p - Vector3(1, 1, 1)).norm() < 1e-15);
  CHECK((placed(0, "under").R - Rz90 * Rx180).norm() < 1e-15);
  CHECK((placed(kPi / 2, "tip").p - Vector3(-1, 0, 1.5)).norm() < 1e-15);
  CHECK((placed(0, "world").p - Vector3::Zero()).norm() == 0.0);
}

TEST_CASE("MJCF: <include> expanded as MuJoCo expands it", "[mjcf]") {
  // Guards the expansion: a scene that includes a robot file (its own <worldbody>), which
  // includes its defaults at the top and an arm inside a body, reads into what MuJoCo builds
  // from the same files (poses, masses, CoM within kAgree); an error inside an included file
  // names that file and line; a file included twice, and a missing one, are errors.
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "retarget_mjcf_include";
  fs::remove_all(dir);
  fs::create_directories(dir / "parts");
  std::ofstream(dir / "parts/defaults.xml")
      << "<mujoco><default><geom density=\"800\"/><joint range=\"-1 1\"/></default></mujoco>\n";
  std::ofstream(dir / "parts/arm.xml")
      << "<mujoco>\n<body name=\"arm\" pos=\"0 0.2 0.1\" euler=\"0.3 0 0\">\n"
         "<joint name=\"shoulder\" axis=\"0 1 0\"/>\n"
         "<geom type=\"capsule\" fromto=\"0 0 0 0 0 -0.3\" size=\"0.03\"/>\n"
         "<site name=\"hand\" pos=\"0 0 -0.3\"/>\n</body>\n</mujoco>\n";
  std::ofstream(dir / "robot.xml")
      << "<mujoco model=\"robot\">\n<compiler angle=\"radian\" autolimits=\"true\"/>\n"
         "<include file=\"retarget_mjcf_include/parts/defaults.xml\"/>\n<worldbody>\n"
         "<body name=\"torso\" pos=\"0 0 1\"><freejoint/>\n"
         "<geom type=\"box\" size=\"0.1 0.15 0.2\"/>\n"
         "<include file=\"retarget_mjcf_include/parts/arm.xml\"/>\n</body>\n</worldbody>\n"
         "</mujoco>\n";
  const std::string scene =
      "<mujoco model=\"scene\">\n<include file=\"retarget_mjcf_include/robot.xml\"/>\n"
      "<worldbody>\n<geom type=\"plane\" size=\"2 2 0.1\"/>\n</worldbody>\n</mujoco>\n";
  Mujoco mj(scene, false);  // saved as retarget_mjcf_test.xml beside the folder
  const fs::path scenePath = fs::temp_directory_path() / "retarget_mjcf_test.xml";
  const Model model = loadMjcf(scenePath.string());
  CHECK(model.floatingBase());
  CHECK(model.findVariable("shoulder") >= 0);
  CHECK(model.variable(model.variableIndex("shoulder")).limits.upper == 1.0);  // the default
  const Disagreement e = compare(model, mj, 50);
  CHECK(e.bodies == 2);
  CHECK(e.sites == 1);
  CHECK(e.pose < kAgree);
  CHECK(e.mass < kAgree * 10);
  CHECK(e.robotCom < kAgree);

  const auto fails = [&](const std::string& xml) {
    std::ofstream(dir / "main.xml") << xml;
    try {
      loadMjcf((dir / "main.xml").string());
    } catch (const Error& error) {
      return std::string(error.what());
    }
    return std::string("no error");
  };
  std::ofstream(dir / "parts/bad.xml") << "<mujoco>\n<body>\n<joint type=\"ball\"/>\n</body>\n"
                                          "</mujoco>\n";
  CHECK(fails("<mujoco><worldbody>\n<include file=\"parts/bad.xml\"/>\n</worldbody></mujoco>") ==
        (dir / "parts/bad.xml").string() +
            ":3: <joint>: ball joints are not supported (retarget's joints have one axis)");
  CHECK(fails("<mujoco>\n<include file=\"parts/defaults.xml\"/>\n"
              "<include file=\"parts/defaults.xml\"/>\n</mujoco>") ==
        (dir / "main.xml").string() + ":3: <include>: 'parts/defaults.xml' is included twice");
  CHECK(fails("<mujoco>\n<include file=\"parts/none.xml\"/>\n</mujoco>") ==
        (dir / "main.xml").string() + ":2: <include>: no file '" +
            (dir / "parts/none.xml").string() + "'");
  fs::remove_all(dir);
}

TEST_CASE("MJCF: what the reader does not support is an error naming the element and line",
          "[mjcf]") {
  const auto body = [](const std::string& inside) {
    return "<mujoco>\n<worldbody>\n<body name=\"b\">\n" + inside + "\n</body>\n</worldbody>\n" +
           "</mujoco>";
  };
  const auto fails = [](const std::string& xml) {
    try {
      mjcfDescriptionFromString(xml, "robot.xml");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK(fails(body("<joint type=\"ball\"/>")) ==
        "robot.xml:4: <joint>: ball joints are not supported (retarget's joints have one axis)");
  CHECK(fails(body("<composite type=\"grid\"/>")) ==
        "robot.xml:4: <composite>: unsupported element in <body>");
  CHECK(fails(body("<geom class=\"missing\"/>")) ==
        "robot.xml:4: <geom>: class 'missing' is not defined in <default>");
  CHECK(fails(body("<joint/><geom type=\"mesh\" mesh=\"shin\"/>")) ==
        "robot.xml:4: <geom>: a mesh geom carries mass, and its inertia needs the mesh itself; "
        "give its body an <inertial>, or the geom mass=\"0\"");
  CHECK(fails(body("<joint pos=\"0 0 x\"/>")) ==
        "robot.xml:4: <joint>: attribute 'pos' is not a list of finite numbers: '0 0 x'");
  CHECK(fails(body("<joint axis=\"0 0 1 0\"/>")) ==
        "robot.xml:4: <joint>: attribute 'axis' needs 3 numbers, got 4: '0 0 1 0'");
  CHECK(fails(body("<joint/><inertial pos=\"0 0 0\" mass=\"1\" diaginertia=\"1 1 3\"/>")) ==
        "robot.xml:4: <inertial>: not the inertia of a body: its principal moments must be >= 0 "
        "and satisfy A + B >= C");
  CHECK(fails(body("<joint range=\"1 -1\"/>")) ==
        "robot.xml:4: <joint>: range has its lower end above its upper end");
  CHECK(fails(body("<freejoint/><body><freejoint/></body>")) ==
        "robot.xml:4: <freejoint>: a free joint on a body that is not top-level ('body2')");
  CHECK(fails("<mujoco>\n<worldbody>\n<body><freejoint/></body>\n<body><freejoint/></body>\n"
              "</worldbody>\n</mujoco>") ==
        "robot.xml:4: <body>: a second body with a free joint (the first at line 3): one "
        "floating robot per file");
  CHECK(fails("<mujoco>\n<include file=\"arm.xml\"/>\n</mujoco>") ==
        "robot.xml:2: <include>: MJCF text read without its directory cannot include files (load "
        "the file itself)");
  CHECK(fails("<mujoco>\n<worldbody>\n<body name=\"b\"><joint/></body>\n</worldbody>\n"
              "<equality>\n<weld body1=\"b\"/>\n</equality>\n</mujoco>") ==
        "robot.xml:6: <weld>: equality constraints of this kind close a kinematic loop and are "
        "not supported (joint equalities are: mimic joints)");
  CHECK(fails("<mujoco>\n<worldbody>\n<body name=\"b\"><joint name=\"j\"/></body>\n</worldbody>\n"
              "<equality>\n<joint joint1=\"j\" joint2=\"k\"/>\n</equality>\n</mujoco>") ==
        "robot.xml:6: <joint>: no hinge or slide joint named 'k'");
  CHECK(fails("<robot name=\"r\"/>") ==
        "robot.xml: not an MJCF file: the root element is not <mujoco>");
  CHECK(fails("<mujoco>\n<worldbody>\n</mujoco>") ==
        "robot.xml:2: not a valid MJCF: malformed XML (XML_ERROR_MISMATCHED_ELEMENT)");
}

TEST_CASE("MJCF robots retarget a CMU clip with their shipped mappings", "[mjcf][data]") {
  // Guards the MJCF robots end to end, the reader and each mapping file (links, calibration
  // joints, feet): 02_01 onto each, within its joint limits, no NaN, no crossed feet, and the
  // mean link error within 1.5× what was measured (Apollo 5.58°, Berkeley 3.01°, N1 4.60°).
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: no MJCF robots to run");
    return;
  }
  const auto mjcf = test::sharedData() / "robots/mjcf";
  const Motion motion = readBvh((test::sharedData() / "motions/bvh/02_01.bvh").string());
  const std::vector<std::tuple<std::string, std::string, double>> robots = {
      {"apptronik_apollo/apptronik_apollo.xml", "apollo.yaml", 5.58},
      {"berkeley_humanoid/berkeley_humanoid.xml", "berkeley_humanoid.yaml", 3.01},
      {"fourier_n1/n1.xml", "fourier_n1.yaml", 4.60}};
  for (const auto& [robot, config, measured] : robots) {
    CAPTURE(robot);
    const MappingFile file = loadMapping((test::sourceDir() / "configs" / config).string());
    const Model model = loadRobot((mjcf / robot).string(), Base::Floating);
    CalibrationPosture posture;
    const LinkMap map = resolveMapping(file, model, motion, &posture);
    std::vector<SoleRectangle> soles;
    for (const MappingFile::Foot& foot : file.feet)
      soles.push_back({model.frameIndex(foot.frame), foot.length, foot.width, foot.offset});
    REQUIRE(soles.size() == 2);
    MotionQuality quality(model, QualitySetup::from(model, map, soles));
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
    const double mean = summary.meanOverLinks() * 180.0 / kPi;
    std::printf("02_01 onto %s: mean link error %.3f deg\n", model.name().c_str(), mean);
    CHECK(summary.frames == long(motion.frames.size()));
    CHECK(summary.notOk == 0);
    CHECK(nonFinite == 0);
    CHECK(outside == 0);
    CHECK(quality.clip().feetCrossed == 0);
    CHECK(mean < 1.5 * measured);
  }
}
