#pragma once
// Mapping files (YAML, yaml-cpp): which robot link follows which human segment, and how.
//
//   floating_base: true            # false for a fixed-base robot such as Baxter
//   base: {human: Pelvis, robot: root_link}     # omitted when floating_base is false
//   links:
//     - {human: T8, robot: chest, rotation: {quaternion: [1, 0, 0, 0]}}   # H_R_R, w x y z
//     - {human: Head, robot: head, rotation: {rpy: [0, 0, 1.5708]}}
//     - {human: RightUpperArm, robot: r_upper_arm, weight: 2, gain: 50}
//     - {human: T12, robot: T12, optional: true}  # skipped when the motion lacks the segment
//                                                 # (BVH skeletons have fewer spine segments)
//   calibration:                   # for links without a rotation
//     frame: npose                 # a named calibration frame, or an index into the recording
//     window: 1                    # frames averaged from there (default 1, or 5 for an index)
//     joints: {r_elbow: 0.3}       # the robot's joint values in that pose (default 0): the
//                                  # initial guess of the posture solved from the person's
//                                  # frame (calibration_posture: solved, the default), or the
//                                  # posture itself (calibration_posture: listed)
//   # or a list of such poses; the first whose frame the motion has is used, so that one file
//   # serves recordings calibrated in different poses (MVNX npose/tpose, BVH rest poses):
//   # calibration: [{frame: npose}, {frame: tpose, joints: {r_shoulder_roll: 1.57}}]
//   joints:                        # overrides of the URDF's limits
//     r_elbow: {lower: 0.1, upper: 1.5, velocity: 3.0}
//   joint_velocity_limit: 12.0     # one velocity limit for every joint, replacing the URDF's
//                                  # (per-joint `joints` entries still win)
//   regularization: 1.0e-4
//   remove_turning: true           # fixed base: take the pelvis's turning out of every frame
//                                  # (default true; a fixed robot cannot turn with the person)
//   feet:                          # balance and contacts (retarget run --balance --contacts)
//     left:  {frame: l_sole, size: [0.12, 0.06]}         # sole frame, length × width (m)
//     right: {frame: r_foot, size: [0.2, 0.1], offset: [0.04, 0, -0.08], human: RightFoot}
//                                  # free_axis: the axis the ankle cannot turn the sole about,
//                                  # on which it may rest on an edge: auto (found from the
//                                  # joints, the default), none, roll or pitch
//   offline: {contacts: true, balance: true, base_position: true, smooth: 0.05}
//                                  # what `retarget run` turns on for this robot unasked
//                                  # (its flags add to these; all off by default)
//   robot_forward: [-1, 0, 0]      # the base link's forward axis (default +x, as REP 103 has it;
//                                  # iCub's root_link faces −x); calibration turns the person to
//                                  # face the same way
//   skeleton: {Hips: Pelvis, Chest: T8, L_UpArm: LeftUpperArm}
//                                  # a skeleton profile: the motion file's joint names → the
//                                  # segment names the links use, for a BVH skeleton the reader
//                                  # does not recognise (io/bvh.hpp); its other joints keep
//                                  # their names (applySkeletonProfile, io/mapping.hpp)
//
// Unknown keys, duplicate entries and bad values are errors naming the file, the line and the
// key; unknown robot links and human segments are reported when the map is resolved against a
// robot and a motion (resolveMapping, io/mapping.hpp).

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "retarget/core/error.hpp"
#include "retarget/io/detail/read_file.hpp"
#include "retarget/io/motion.hpp"
#include "retarget/lie/so3.hpp"
#include "retarget/retargeting/link_map.hpp"

namespace retarget {

struct MappingFile {
  struct Link {
    std::string human, robot;
    std::optional<Matrix3> rotation;  // H_R_R when given; else found by calibration
    double weight = 1.0, gain = kDeadbeatGain;
    bool optional = false;
    int line = 0;
  };
  struct JointOverride {
    std::optional<double> lower, upper, velocity;
    int line = 0;
  };
  std::string source;
  bool floatingBase = true;
  int baseLink = -1;  // index in links of the `base` entry (floating base only)
  std::vector<Link> links;
  struct CalibrationPose {
    std::string frame;  // a named frame ...
    int index = -1;     // ... or an index into the recording
    int window = 0;     // 0: default
    std::map<std::string, double> joints;
    int line = 0;
  };
  std::vector<CalibrationPose> calibration;  // the first one the motion has is used
  /// `calibration_posture: solved` (default): the robot's calibration posture is solved from
  /// the person's calibration frame, the pose's `joints` the initial guess; `listed`: the
  /// pose's `joints` as they are.
  bool solveCalibrationPosture = true;
  std::map<std::string, JointOverride> joints;
  std::optional<double> jointVelocityLimit;
  std::optional<double> regularization;
  Vector3 robotForward = Vector3::UnitX();
  /// The feet for balance and contact (`feet: {left: {frame, size: [length, width], offset,
  /// human}, right: ...}`): the sole frame, its rectangle, the sole centre in that frame, and
  /// the human segment whose motion says when the foot is in stance.
  struct Foot {
    std::string side, frame, human;
    double length = 0, width = 0;
    Vector3 offset = Vector3::Zero();
    int line = 0;
    std::string freeAxis = "auto";  // auto, none, roll or pitch
  };
  std::vector<Foot> feet;
  bool removeTurning = true;  // fixed base only
  /// What `retarget run` turns on for this robot without being asked (`offline: {contacts,
  /// balance, base_position, smooth}`); the command's flags add to it.
  struct OfflineDefaults {
    bool contacts = false, balance = false, basePosition = false;
    double smooth = 0;  // s; 0: off
  };
  OfflineDefaults offline;
  /// `skeleton: {file joint: segment, ...}`, in file order; empty: the reader's own names.
  struct SkeletonName {
    std::string joint, segment;
    int line = 0;
  };
  std::vector<SkeletonName> skeleton;
};

namespace detail {

class YamlContext {
 public:
  explicit YamlContext(std::string file) : file_(std::move(file)) {}
  [[noreturn]] void fail(const YAML::Node& node, const std::string& message) const {
    const YAML::Mark m = node.Mark();
    throw Error(file_ + ":" + std::to_string(m.line + 1) + ": " + message);
  }
  int line(const YAML::Node& node) const { return node.Mark().line + 1; }
  void onlyKeys(const YAML::Node& map, const std::set<std::string>& allowed,
                const std::string& where) const {
    if (!map.IsMap()) fail(map, where + " must be a mapping");
    std::set<std::string> seen;
    for (const auto& kv : map) {
      if (!kv.first.IsScalar()) fail(kv.first, where + ": a key must be a name");
      const std::string key = kv.first.as<std::string>();
      if (!allowed.count(key)) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        fail(kv.first, where + ": unknown key '" + key + "' (expected one of: " + list + ")");
      }
      if (!seen.insert(key).second) fail(kv.first, where + ": duplicate key '" + key + "'");
    }
  }
  double number(const YAML::Node& node, const std::string& key) const {
    double v = 0;
    try {
      v = node.as<double>();
    } catch (const YAML::Exception&) {
      fail(node, "'" + key + "' must be a number");
    }
    if (!std::isfinite(v)) fail(node, "'" + key + "' must be finite");
    return v;
  }
  std::string text(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(node, "'" + key + "' must be a name");
    return node.as<std::string>();
  }
  bool boolean(const YAML::Node& node, const std::string& key) const {
    try {
      return node.as<bool>();
    } catch (const YAML::Exception&) {
      fail(node, "'" + key + "' must be true or false");
    }
  }
  std::vector<double> numbers(const YAML::Node& node, std::size_t count,
                              const std::string& key) const {
    if (!node.IsSequence() || node.size() != count)
      fail(node, "'" + key + "' must be a list of " + std::to_string(count) + " numbers");
    std::vector<double> out;
    for (const auto& v : node) out.push_back(number(v, key));
    return out;
  }
  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

inline Matrix3 parseRotation(const YamlContext& y, const YAML::Node& node) {
  y.onlyKeys(node, {"quaternion", "rpy", "matrix"}, "rotation");
  if (node.size() != 1) y.fail(node, "rotation: give exactly one of quaternion, rpy, matrix");
  if (node["quaternion"]) {
    const auto q = y.numbers(node["quaternion"], 4, "quaternion");
    const Quaternion quat(q[0], q[1], q[2], q[3]);
    if (!isUnitQuaternion(quat))
      y.fail(node["quaternion"], "quaternion [w, x, y, z] must have unit norm, got norm " +
                                     std::to_string(quat.norm()));
    return quat.normalized().toRotationMatrix();
  }
  if (node["rpy"]) {
    const auto r = y.numbers(node["rpy"], 3, "rpy");
    return rpy(r[0], r[1], r[2]);
  }
  const auto m = y.numbers(node["matrix"], 9, "matrix");
  Matrix3 R;
  R << m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8];
  if (!isRotation(R)) y.fail(node["matrix"], "matrix (row-major) is not a rotation");
  return R;
}

}  // namespace detail

namespace detail {

inline MappingFile mappingFromYaml(const YAML::Node& root, const std::string& file) {
  const YamlContext y(file);
  if (!root.IsMap())
    throw Error(file + ": a mapping file is a YAML mapping (floating_base, links, ...)");
  y.onlyKeys(root,
             {"floating_base", "base", "links", "calibration", "joints", "joint_velocity_limit",
              "regularization", "robot_forward", "remove_turning", "feet", "offline",
              "calibration_posture", "skeleton"},
             "mapping");
  MappingFile m;
  m.source = file;
  if (root["floating_base"]) m.floatingBase = y.boolean(root["floating_base"], "floating_base");
  auto parseLink = [&](const YAML::Node& node, bool base) {
    y.onlyKeys(
        node,
        base ? std::set<std::string>{"human", "robot", "rotation", "weight", "gain"}
             : std::set<std::string>{"human", "robot", "rotation", "weight", "gain", "optional"},
        base ? "base" : "link");
    MappingFile::Link link;
    link.line = y.line(node);
    if (!node["human"]) y.fail(node, std::string(base ? "base" : "link") + ": missing key 'human'");
    if (!node["robot"]) y.fail(node, std::string(base ? "base" : "link") + ": missing key 'robot'");
    link.human = y.text(node["human"], "human");
    link.robot = y.text(node["robot"], "robot");
    if (node["rotation"]) link.rotation = parseRotation(y, node["rotation"]);
    if (node["weight"]) {
      link.weight = y.number(node["weight"], "weight");
      if (link.weight < 0) y.fail(node["weight"], "'weight' must be ≥ 0");
    }
    if (node["optional"]) link.optional = y.boolean(node["optional"], "optional");
    if (node["gain"]) {
      link.gain = y.number(node["gain"], "gain");
      if (!(link.gain > 0)) y.fail(node["gain"], "'gain' must be > 0 (1/s)");
    }
    for (const auto& other : m.links) {
      if (other.robot == link.robot)
        y.fail(node, "robot link '" + link.robot + "' is mapped twice (also on line " +
                         std::to_string(other.line) + ")");
      if (other.human == link.human)
        y.fail(node, "human segment '" + link.human + "' is mapped twice (also on line " +
                         std::to_string(other.line) + ")");
    }
    m.links.push_back(link);
  };
  if (root["base"]) {
    if (!m.floatingBase)
      y.fail(root["base"], "'base' is for a floating base (floating_base: true)");
    parseLink(root["base"], true);
    m.baseLink = 0;
  } else if (m.floatingBase) {
    y.fail(root, "a floating-base mapping needs 'base: {human: ..., robot: ...}'");
  }
  if (!root["links"] || !root["links"].IsSequence() || root["links"].size() == 0)
    y.fail(root["links"] ? root["links"] : root, "'links' must be a non-empty list");
  for (const auto& node : root["links"]) parseLink(node, false);
  auto parseCalibration = [&](const YAML::Node& c) {
    y.onlyKeys(c, {"frame", "window", "joints"}, "calibration");
    MappingFile::CalibrationPose pose;
    pose.line = y.line(c);
    if (c["frame"]) {
      const YAML::Node f = c["frame"];
      int index = -1;
      try {
        index = f.as<int>();
      } catch (const YAML::Exception&) {
        index = -1;
      }
      if (index >= 0)
        pose.index = index;
      else
        pose.frame = y.text(f, "frame");
    } else {
      pose.index = 0;
    }
    if (c["window"]) {
      const double w = y.number(c["window"], "window");
      if (w < 1 || w != std::floor(w)) y.fail(c["window"], "'window' must be a whole number ≥ 1");
      pose.window = int(w);
    }
    if (c["joints"]) {
      if (!c["joints"].IsMap())
        y.fail(c["joints"], "calibration 'joints' must map joint names to values");
      for (const auto& kv : c["joints"])
        pose.joints[kv.first.as<std::string>()] = y.number(kv.second, kv.first.as<std::string>());
    }
    m.calibration.push_back(pose);
  };
  if (const YAML::Node c = root["calibration"]) {
    if (c.IsSequence()) {
      if (c.size() == 0) y.fail(c, "'calibration' lists no pose");
      for (const auto& pose : c) parseCalibration(pose);
    } else {
      parseCalibration(c);
    }
  }
  if (const YAML::Node j = root["joints"]) {
    if (!j.IsMap()) y.fail(j, "'joints' must map joint names to {lower, upper, velocity}");
    for (const auto& kv : j) {
      y.onlyKeys(kv.second, {"lower", "upper", "velocity"},
                 "joint '" + kv.first.as<std::string>() + "'");
      MappingFile::JointOverride o;
      o.line = y.line(kv.second);
      if (kv.second["lower"]) o.lower = y.number(kv.second["lower"], "lower");
      if (kv.second["upper"]) o.upper = y.number(kv.second["upper"], "upper");
      if (kv.second["velocity"]) {
        o.velocity = y.number(kv.second["velocity"], "velocity");
        if (!(*o.velocity > 0)) y.fail(kv.second["velocity"], "'velocity' must be > 0");
      }
      if (o.lower && o.upper && !(*o.lower <= *o.upper))
        y.fail(kv.second, "joint '" + kv.first.as<std::string>() + "': lower > upper");
      m.joints[kv.first.as<std::string>()] = o;
    }
  }
  if (const YAML::Node k = root["skeleton"]) {
    if (!k.IsMap() || k.size() == 0)
      y.fail(k, "'skeleton' must map the motion file's joint names to segment names");
    std::set<std::string> joints, segments;
    for (const auto& kv : k) {
      MappingFile::SkeletonName n{kv.first.as<std::string>(), y.text(kv.second, "skeleton"),
                                  y.line(kv.second)};
      if (!joints.insert(n.joint).second)
        y.fail(kv.first, "skeleton: joint '" + n.joint + "' is given twice");
      if (!segments.insert(n.segment).second)
        y.fail(kv.second, "skeleton: segment '" + n.segment + "' is given to two joints");
      m.skeleton.push_back(n);
    }
  }
  if (const YAML::Node c = root["calibration_posture"]) {
    const std::string v = y.text(c, "calibration_posture");
    if (v != "solved" && v != "listed")
      y.fail(c, "calibration_posture: expected 'solved' or 'listed', got '" + v + "'");
    m.solveCalibrationPosture = v == "solved";
  }
  if (root["remove_turning"]) {
    if (m.floatingBase) y.fail(root["remove_turning"], "'remove_turning' is for a fixed base");
    m.removeTurning = y.boolean(root["remove_turning"], "remove_turning");
  }
  if (root["robot_forward"]) {
    const auto f = y.numbers(root["robot_forward"], 3, "robot_forward");
    m.robotForward = Vector3(f[0], f[1], f[2]);
    if (std::hypot(m.robotForward.x(), m.robotForward.y()) < 1e-6)
      y.fail(root["robot_forward"], "'robot_forward' must not be vertical");
  }
  if (const YAML::Node feet = root["feet"]) {
    y.onlyKeys(feet, {"left", "right"}, "feet");
    for (const char* side : {"left", "right"}) {
      const YAML::Node f = feet[side];
      if (!f) continue;
      y.onlyKeys(f, {"frame", "size", "offset", "human", "free_axis"}, std::string("feet.") + side);
      MappingFile::Foot foot;
      foot.side = side;
      foot.line = y.line(f);
      if (!f["frame"]) y.fail(f, std::string("feet.") + side + ": missing key 'frame'");
      foot.frame = y.text(f["frame"], "frame");
      if (!f["size"]) y.fail(f, std::string("feet.") + side + ": missing key 'size'");
      const auto size = y.numbers(f["size"], 2, "size");
      if (!(size[0] > 0) || !(size[1] > 0)) y.fail(f["size"], "'size' must be > 0 (length, width)");
      foot.length = size[0];
      foot.width = size[1];
      if (f["offset"]) {
        const auto o = y.numbers(f["offset"], 3, "offset");
        foot.offset = Vector3(o[0], o[1], o[2]);
      }
      foot.human = f["human"] ? y.text(f["human"], "human")
                              : std::string(side == std::string("left") ? "LeftFoot" : "RightFoot");
      if (f["free_axis"]) {
        foot.freeAxis = y.text(f["free_axis"], "free_axis");
        if (foot.freeAxis != "auto" && foot.freeAxis != "none" && foot.freeAxis != "roll" &&
            foot.freeAxis != "pitch")
          y.fail(f["free_axis"],
                 "free_axis: expected auto, none, roll or pitch, got '" + foot.freeAxis + "'");
      }
      m.feet.push_back(foot);
    }
  }
  if (root["joint_velocity_limit"]) {
    m.jointVelocityLimit = y.number(root["joint_velocity_limit"], "joint_velocity_limit");
    if (!(*m.jointVelocityLimit > 0))
      y.fail(root["joint_velocity_limit"], "'joint_velocity_limit' must be > 0");
  }
  if (root["regularization"]) {
    m.regularization = y.number(root["regularization"], "regularization");
    if (!(*m.regularization > 0)) y.fail(root["regularization"], "'regularization' must be > 0");
  }
  if (const YAML::Node o = root["offline"]) {
    if (!o.IsMap()) y.fail(o, "'offline' must be a mapping (contacts, balance, ...)");
    y.onlyKeys(o, {"contacts", "balance", "base_position", "smooth"}, "offline");
    if (o["contacts"]) m.offline.contacts = y.boolean(o["contacts"], "contacts");
    if (o["balance"]) m.offline.balance = y.boolean(o["balance"], "balance");
    if (o["base_position"]) m.offline.basePosition = y.boolean(o["base_position"], "base_position");
    if (o["smooth"]) {
      m.offline.smooth = y.number(o["smooth"], "smooth");
      if (!(m.offline.smooth >= 0) || !std::isfinite(m.offline.smooth))
        y.fail(o["smooth"], "'smooth' must be a finite number of seconds >= 0");
    }
    if ((m.offline.contacts || m.offline.balance) && !root["feet"])
      y.fail(o, "'offline' turns on contacts or balance: the file needs 'feet'");
  }
  return m;
}

}  // namespace detail

/// Parses a mapping file's text; `file` names it in messages. Every failure is a retarget::Error
/// (a yaml-cpp exception from a structure the checks did not foresee is turned into one).
inline MappingFile parseMapping(const std::string& text, const std::string& file = "<mapping>") {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(file + ":" + std::to_string(e.mark.line + 1) + ": malformed YAML: " + e.msg);
  }
  try {
    return detail::mappingFromYaml(root, file);
  } catch (const YAML::Exception& e) {
    throw Error(file + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

inline MappingFile loadMapping(const std::string& path) {
  return parseMapping(detail::readTextFile(path), path);
}

}  // namespace retarget
