// Skeleton conventions of BVH files: the reader recognises LAFAN1 and Mixamo as it does the CMU
// exports, an unrecognised skeleton's error says what it is and how to name it, and a mapping's
// skeleton profile names it. Files are made from the shared CMU clip 02_01 by renaming its
// joints: the same motion under other names must retarget to the very same joints.

#include <catch2/catch.hpp>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>

#include "retarget/io/bvh.hpp"
#include "retarget/io/mapping.hpp"
#include "retarget/model/urdf.hpp"
#include "retarget/offline/retarget_motion.hpp"
#include "support.hpp"

using namespace retarget;

namespace {

/// The BVH text with its joints renamed (a name absent from `names` is kept).
std::string renameJoints(const std::string& bvh, const std::map<std::string, std::string>& names,
                         const std::string& prefix = "") {
  const std::regex joint(R"(^(\s*(?:ROOT|JOINT)\s+)(\S+))");
  std::istringstream in(bvh);
  std::ostringstream out;
  for (std::string line; std::getline(in, line);) {
    std::smatch m;
    if (std::regex_search(line, m, joint)) {
      const auto it = names.find(m[2]);
      line = m[1].str() + prefix + (it == names.end() ? m[2].str() : it->second) + m.suffix().str();
    }
    out << line << '\n';
  }
  return out.str();
}

std::string readText(const std::filesystem::path& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// The BVH text re-rested with its arms turned `degrees` down about BVH's z (an A-pose), the
/// motion unchanged: every bone below each upper arm (LeftArm, RightArm) has its offset turned
/// by Q, the upper arm's local rotation becomes L Qᵀ and each joint below it Q L Qᵀ, so that
/// every arm segment's world orientation is the original's times Qᵀ and every position the
/// original's. Needs the arm joints' channels to be Zrotation Yrotation Xrotation (CMU's).
std::string aPose(const std::string& bvh, double degrees) {
  std::vector<std::string> lines;
  {
    std::istringstream in(bvh);
    for (std::string line; std::getline(in, line);) lines.push_back(line);
  }
  struct Joint {
    std::string name;
    int parent = -1, offsetLine = -1, channel = -1;
    bool zyx = false;
  };
  std::vector<Joint> joints;
  std::vector<int> stack, endOffsets;  // End Site offset lines, with their joint
  std::vector<int> endJoint;
  int current = -1, columns = 0;
  bool inEnd = false;
  std::size_t motionLine = 0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    std::istringstream t(lines[i]);
    std::string word;
    t >> word;
    if (word == "ROOT" || word == "JOINT") {
      Joint j;
      t >> j.name;
      j.parent = stack.empty() ? -1 : stack.back();
      joints.push_back(j);
      current = int(joints.size()) - 1;
    } else if (word == "End") {
      inEnd = true;
    } else if (word == "{") {
      if (!inEnd) stack.push_back(current);
    } else if (word == "}") {
      if (inEnd)
        inEnd = false;
      else
        stack.pop_back();
    } else if (word == "OFFSET") {
      if (inEnd) {
        endOffsets.push_back(int(i));
        endJoint.push_back(current);
      } else {
        joints[std::size_t(current)].offsetLine = int(i);
      }
    } else if (word == "CHANNELS") {
      int n = 0;
      t >> n;
      std::string a, b, c;
      t >> a >> b >> c;
      joints[std::size_t(current)].channel = columns;
      joints[std::size_t(current)].zyx = a == "Zrotation" && b == "Yrotation" && c == "Xrotation";
      columns += n;
    } else if (word == "MOTION") {
      motionLine = i;
      break;
    }
  }
  // Which arm each joint is in (its upper arm, or -1), and whether it is that upper arm.
  std::vector<int> arm(joints.size(), -1);
  std::vector<Matrix3> turn(joints.size(), Matrix3::Identity());
  for (std::size_t j = 0; j < joints.size(); ++j)
    for (int a = int(j); a >= 0; a = joints[std::size_t(a)].parent)
      if (joints[std::size_t(a)].name == "LeftArm" || joints[std::size_t(a)].name == "RightArm") {
        arm[j] = a;
        const double sign = joints[std::size_t(a)].name == "LeftArm" ? -1.0 : 1.0;
        turn[j] = axisAngle(Vector3::UnitZ(), sign * degrees * kPi / 180.0);
      }
  const auto offset = [&](int line, const Matrix3& Q) {
    std::istringstream t(lines[std::size_t(line)]);
    std::string word;
    Vector3 o;
    t >> word >> o.x() >> o.y() >> o.z();
    const Vector3 n = Q * o;
    char text[160];
    std::snprintf(text, sizeof text, "OFFSET %.12f %.12f %.12f", n.x(), n.y(), n.z());
    lines[std::size_t(line)] = text;
  };
  for (std::size_t j = 0; j < joints.size(); ++j)
    if (arm[j] >= 0 && arm[j] != int(j)) offset(joints[j].offsetLine, turn[j]);
  for (std::size_t e = 0; e < endOffsets.size(); ++e)
    if (arm[std::size_t(endJoint[e])] >= 0) offset(endOffsets[e], turn[std::size_t(endJoint[e])]);
  const auto rad = kPi / 180.0;
  for (std::size_t i = motionLine + 3; i < lines.size(); ++i) {
    std::istringstream t(lines[i]);
    std::vector<double> v;
    for (double x; t >> x;) v.push_back(x);
    if (v.empty()) continue;
    for (std::size_t j = 0; j < joints.size(); ++j) {
      if (arm[j] < 0 || joints[j].channel < 0) continue;
      REQUIRE(joints[j].zyx);
      double* c = v.data() + joints[j].channel;
      const Matrix3 L = axisAngle(Vector3::UnitZ(), c[0] * rad) *
                        axisAngle(Vector3::UnitY(), c[1] * rad) *
                        axisAngle(Vector3::UnitX(), c[2] * rad);
      const Matrix3& Q = turn[j];
      const Matrix3 turned =
          arm[j] == int(j) ? Matrix3(L * Q.transpose()) : Matrix3(Q * L * Q.transpose());
      const Vector3 e = turned.eulerAngles(2, 1, 0);  // R = Rz(e0) Ry(e1) Rx(e2)
      for (int k = 0; k < 3; ++k) c[k] = e[k] / rad;
    }
    std::ostringstream row;
    row.precision(12);
    for (std::size_t k = 0; k < v.size(); ++k) row << (k ? " " : "") << v[k];
    lines[i] = row.str();
  }
  std::string out;
  for (const std::string& line : lines) out += line + "\n";
  return out;
}

/// The joints and base of every frame, retargeted onto the shipped humanoid.
std::vector<Eigen::VectorXd> retargeted(const Motion& motion, const MappingFile& file) {
  const Model model =
      loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), Base::Floating);
  const LinkMap map = resolveMapping(file, model, motion);
  std::vector<Eigen::VectorXd> out;
  retargetMotion<LogMap>(model, file, map, motion, 0.0,
                         [&](const HumanFrame&, const Pose& base, const Eigen::VectorXd& s) {
                           Eigen::VectorXd row(s.size() + 12);
                           row << s, base.p, Eigen::Map<const Eigen::VectorXd>(base.R.data(), 9);
                           out.push_back(row);
                         });
  return out;
}

// CMU MotionBuilder-friendly → LAFAN1: LowerBack, Spine, Spine1 are LAFAN1's Spine, Spine1,
// Spine2; the toes lose "Base". Mixamo keeps the toes' names and prefixes every joint.
const std::map<std::string, std::string> kToLafan = {{"LowerBack", "Spine"},
                                                     {"Spine", "Spine1"},
                                                     {"Spine1", "Spine2"},
                                                     {"LeftToeBase", "LeftToe"},
                                                     {"RightToeBase", "RightToe"}};
const std::map<std::string, std::string> kToMixamo = {
    {"LowerBack", "Spine"}, {"Spine", "Spine1"}, {"Spine1", "Spine2"}};

const char* const kHumanoidMapping = "configs/retarget_humanoid.yaml";

}  // namespace

TEST_CASE("BVH skeletons: LAFAN1 and Mixamo names are recognised", "[io][skeleton]") {
  // Guards the detection and the canonical names, on a skeleton small enough to spell out.
  const auto bvh = [](const std::string& prefix, const std::string& toe) {
    std::string text = R"(HIERARCHY
ROOT @Hips
{ OFFSET 0 100 0
  CHANNELS 3 Zrotation Xrotation Yrotation
  JOINT @Spine
  { OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT @Spine1
    { OFFSET 0 10 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT @Spine2
      { OFFSET 0 10 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        JOINT @LeftArm
        { OFFSET 10 0 0
          CHANNELS 3 Zrotation Xrotation Yrotation
          End Site
          { OFFSET 10 0 0 }
        }
      }
    }
  }
  JOINT @LeftUpLeg
  { OFFSET 10 0 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT @LeftLeg
    { OFFSET 0 -40 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT @TOE
      { OFFSET 0 0 10
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        { OFFSET 0 0 5 }
      }
    }
  }
}
MOTION
Frames: 1
Frame Time: 0.01
)";
    text.replace(text.find("TOE"), 3, toe);
    for (std::size_t at = text.find('@'); at != std::string::npos; at = text.find('@'))
      text.replace(at, 1, prefix);
    for (int c = 0; c < 24; ++c) text += c ? " 0" : "0";
    return text + "\n";
  };
  const Motion lafan = readBvhString(bvh("", "LeftToe"), "lafan.bvh");
  CHECK(lafan.format == "BVH (LAFAN1)");
  CHECK(lafan.canonicalSkeleton);
  CHECK(lafan.segments == std::vector<std::string>{"Pelvis", "L3", "T12", "T8", "LeftUpperArm",
                                                   "LeftUpperLeg", "LeftLowerLeg", "LeftToe"});
  const Motion mixamo = readBvhString(bvh("mixamorig:", "LeftToeBase"), "mixamo.bvh");
  CHECK(mixamo.format == "BVH (Mixamo)");
  CHECK(mixamo.segments == lafan.segments);
  // Without the reader's renaming the file's names stay, and the skeleton is not canonical.
  BvhOptions raw;
  raw.canonicalNames = false;
  const Motion kept = readBvhString(bvh("mixamorig:", "LeftToeBase"), "mixamo.bvh", raw);
  CHECK(kept.segments[0] == "mixamorig:Hips");
  CHECK_FALSE(kept.canonicalSkeleton);
}

TEST_CASE("BVH skeletons: 02_01 renamed to LAFAN1 and Mixamo retargets as the CMU original",
          "[io][skeleton][data]") {
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping the renamed CMU clips");
    return;
  }
  const std::string cmu = readText(test::sharedData() / "motions/bvh/02_01.bvh");
  const MappingFile file = loadMapping((test::sourceDir() / kHumanoidMapping).string());
  const Motion original = readBvhString(cmu, "02_01.bvh");
  const Motion lafan = readBvhString(renameJoints(cmu, kToLafan), "02_01_lafan.bvh");
  const Motion mixamo =
      readBvhString(renameJoints(cmu, kToMixamo, "mixamorig:"), "02_01_mixamo.bvh");
  CHECK(lafan.format == "BVH (LAFAN1)");
  CHECK(mixamo.format == "BVH (Mixamo)");
  const auto expected = retargeted(original, file);
  REQUIRE(expected.size() == original.frames.size());
  CHECK(retargeted(lafan, file) == expected);
  CHECK(retargeted(mixamo, file) == expected);
}

TEST_CASE("BVH skeletons: an unrecognised skeleton is named as such, and a profile names it",
          "[io][skeleton][data]") {
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping the renamed CMU clip");
    return;
  }
  // Every joint renamed j0, j1, ... in file order: no convention matches.
  const std::string cmu = readText(test::sharedData() / "motions/bvh/02_01.bvh");
  const Motion original = readBvhString(cmu, "02_01.bvh");
  BvhOptions raw;
  raw.canonicalNames = false;
  const Motion rawOriginal = readBvhString(cmu, "02_01.bvh", raw);
  std::map<std::string, std::string> anonymous;
  for (std::size_t i = 0; i < rawOriginal.segments.size(); ++i)
    anonymous[rawOriginal.segments[i]] = "j" + std::to_string(i);
  const std::string renamed = renameJoints(cmu, anonymous);
  const Motion unknown = readBvhString(renamed, "anonymous.bvh");
  CHECK(unknown.format == "BVH (unrecognised skeleton)");
  CHECK_FALSE(unknown.canonicalSkeleton);

  const std::string mappingText = readText(test::sourceDir() / kHumanoidMapping);
  const MappingFile file = parseMapping(mappingText, "humanoid.yaml");
  const Model model =
      loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), Base::Floating);
  std::string joints;
  for (std::size_t i = 0; i < unknown.segments.size(); ++i)
    joints += (i ? ", j" : "j") + std::to_string(i);
  REQUIRE_THROWS_WITH(
      resolveMapping(file, model, unknown),
      "humanoid.yaml:5: human segment 'Pelvis' is not in anonymous.bvh: its BVH (unrecognised "
      "skeleton) was not recognised (the reader knows the CMU MotionBuilder-, 3dsMax- and "
      "DAZ-friendly exports, LAFAN1 and Mixamo), so its joints keep their names: " +
          joints +
          ". Name them in the mapping with a skeleton profile, e.g. skeleton: {j0: "
          "Pelvis, ...: T8, ...: LeftUpperArm}");

  // The profile: each renamed joint back to the segment the CMU reader gives it.
  std::string profile = "skeleton:\n";
  for (std::size_t i = 0; i < original.segments.size(); ++i)
    profile += "  j" + std::to_string(i) + ": " + original.segments[i] + "\n";
  const MappingFile profiled = parseMapping(mappingText + profile, "humanoid.yaml");
  Motion named = readBvhString(renamed, "anonymous.bvh", raw);
  applySkeletonProfile(named, profiled);
  CHECK(named.segments == original.segments);
  CHECK(named.canonicalSkeleton);
  CHECK(retargeted(named, profiled) == retargeted(original, file));

  // Profile mistakes name the mapping's line.
  const int profileLine = int(std::count(mappingText.begin(), mappingText.end(), '\n')) + 2;
  Motion again = readBvhString(renamed, "anonymous.bvh", raw);
  REQUIRE_THROWS_WITH(
      applySkeletonProfile(again, parseMapping(mappingText + "skeleton: {jj3: T8}\n", "m.yaml")),
      "m.yaml:" + std::to_string(profileLine - 1) +
          ": skeleton: joint 'jj3' is not in anonymous.bvh (nearest: j3, j13, j23)");
  REQUIRE_THROWS_WITH(
      applySkeletonProfile(again, parseMapping(mappingText + "skeleton: {j3: j4}\n", "m.yaml")),
      "m.yaml: skeleton: anonymous.bvh would have two segments 'j4' (its joints 'j3' and 'j4'); "
      "rename the other one too");
  REQUIRE_THROWS_WITH(parseMapping(mappingText + "skeleton: {j3: T8, j4: T8}\n", "m.yaml"),
                      "m.yaml:" + std::to_string(profileLine - 1) +
                          ": skeleton: segment 'T8' is given to two joints");
}

TEST_CASE("Mapping names: a mistyped link, segment or joint is answered with the nearest names",
          "[io][skeleton]") {
  const std::string mappingText = readText(test::sourceDir() / kHumanoidMapping);
  const Model model =
      loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), Base::Floating);
  const auto mapping = [&](const std::string& from, const std::string& to) {
    std::string text = mappingText;
    text.replace(text.find(from), from.size(), to);
    return parseMapping(text, "humanoid.yaml");
  };
  Motion motion;
  motion.source = "person.mvnx";
  motion.segments = mvnSegmentNames();
  motion.calibrationFrames.push_back({"npose", HumanFrame(motion.segmentCount())});
  CHECK_THROWS_WITH(
      resolveMapping(mapping("robot: l_upper_arm}", "robot: l_uper_arm}"), model, motion),
      "humanoid.yaml:12: robot 'retarget_humanoid' has no link 'l_uper_arm' (nearest: "
      "l_upper_arm, r_upper_arm, l_forearm)");
  CHECK_THROWS_WITH(
      resolveMapping(mapping("human: LeftForeArm", "human: LeftFore"), model, motion),
      "humanoid.yaml:13: human segment 'LeftFore' is not in person.mvnx (nearest: LeftFoot, "
      "LeftToe, LeftForeArm; mark the link 'optional: true' if it may be absent)");
  CHECK_THROWS_WITH(
      resolveMapping(mapping("{frame: npose}", "{frame: npose, joints: {l_elbo: 1}}"), model,
                     motion),
      "humanoid.yaml:22: calibration: robot 'retarget_humanoid' has no joint 'l_elbo' (nearest: "
      "l_elbow, r_elbow, l_knee)");
}

TEST_CASE("BVH skeletons: 02_01 re-rested in an A-pose retargets as the original",
          "[io][skeleton][data]") {
  // Guards the calibration of a rest pose that is neither a T- nor an N-pose: the same motion
  // with its arms' rest turned 40° down (every arm segment's orientation the original's times a
  // constant) calibrates by the mapping's `rest` entry, the posture solved from its T-pose
  // joints, and must give the original's joints to the solve's and the file's round-off.
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping the A-pose clip");
    return;
  }
  const std::string cmu = readText(test::sharedData() / "motions/bvh/02_01.bvh");
  const MappingFile file = loadMapping((test::sourceDir() / kHumanoidMapping).string());
  const Motion original = readBvhString(cmu, "02_01.bvh");
  const Motion apose = readBvhString(aPose(cmu, 40.0), "02_01_apose.bvh");
  REQUIRE(apose.findCalibrationFrame("tpose") == nullptr);  // it is not one any more
  REQUIRE(apose.findCalibrationFrame("npose") == nullptr);
  const Model model =
      loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), Base::Floating);
  CalibrationPosture posture;
  resolveMapping(file, model, apose, &posture);
  for (const char* roll : {"l_shoulder_roll", "r_shoulder_roll"}) {
    const double lowered =
        posture.listed[model.variableIndex(roll)] - posture.joints[model.variableIndex(roll)];
    std::printf("A-pose 02_01: %s solved %.4f rad below the T-pose\n", roll, lowered);
    CHECK(std::abs(lowered - 40.0 * kPi / 180.0) < 0.01);
  }
  const auto expected = retargeted(original, file), got = retargeted(apose, file);
  REQUIRE(got.size() == expected.size());
  double worst = 0;
  for (std::size_t k = 0; k < got.size(); ++k)
    worst = std::max(worst, (got[k] - expected[k]).cwiseAbs().maxCoeff());
  std::printf("A-pose 02_01: joints and base within %.3g of the original's\n", worst);
  CHECK(worst < 3e-4);  // measured 7.2e-5
}
