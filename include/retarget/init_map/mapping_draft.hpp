#pragma once
// A mapping file drafted from a robot model alone: what `retarget init-map` writes
// (docs/new_robot.md). The links come from findRobotLayout, the calibration joints from
// solveIdealPose, the soles from guessSole; each entry carries a note that says what it was
// found from and how sure that is, and the draft lists what to check by eye.
// Set-up code: allocates, never called per tick.

#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "retarget/init_map/ideal_poses.hpp"
#include "retarget/init_map/sole_guess.hpp"

namespace retarget {

struct MappingDraft {
  struct Link {
    std::string human, robot, note;
    double weight = 1.0;  // the mapping's `weight`, written when not 1
  };
  struct Foot {
    std::string side, frame;
    double length = 0, width = 0;
    Vector3 offset = Vector3::Zero();
    SoleGuess::Source source = SoleGuess::Source::Proportion;
  };
  std::string robot, source;
  bool floatingBase = true;
  std::optional<Link> base;
  std::vector<Link> links;
  Vector3 forward = Vector3::UnitX();
  bool forwardFromKnees = false;
  IdealPoseSolution npose, tpose;
  std::vector<Foot> feet;
  std::optional<double> jointVelocityLimit;  // every joint (none has a usable one)
  std::vector<std::string> slowJoints;       // joints given kDraftVelocity, the rest kept
  std::vector<std::string> checks;           // what to look at by eye
};

/// rad/s: the velocity limit given to joints whose model has none or a placeholder.
inline constexpr double kDraftVelocity = 12.0;

/// The weight of an upper arm (or leg) twisted by a joint at the elbow (NAO's elbow yaw). That
/// joint gives the upper arm its twist and the bent forearm its aim, so where the two cannot both
/// be met (NAO's elbow stops at 88.5° of flexion, a person's goes past 140°) the upper arm's twist,
/// at full weight, holds the forearm and the hand back. At half weight the forearm and the hand
/// follow and the upper arm takes the difference: on NAO's 16_36_daz, upper arm +7.5°, forearm
/// −7.3°, hand −5.7° (mean −0.82°), and lower or within 0.35° on the other shared clips but 05_06,
/// a clip of jumps that no robot follows (+3.0°, where its legs land in another basin); 0.3 to 0.6
/// measure alike.
inline constexpr double kUpperArmTwistedAtElbowWeight = 0.5;

namespace detail {

/// A model's velocity limit that cannot be the joint's: absent, or beyond 100 rad/s.
inline bool placeholderVelocity(double v) {
  return !std::isfinite(v) || v > 100.0;
}

inline std::string bodyLink(const Model& model, int body) {
  return model.body(body).name;
}

}  // namespace detail

inline MappingDraft draftMapping(const Model& model) {
  MappingDraft d;
  d.robot = model.name();
  d.source = model.source();
  d.floatingBase = model.floatingBase();
  const RobotLayout layout = findRobotLayout(model);
  d.forward = layout.limbs.forward;
  d.forwardFromKnees = layout.limbs.forwardFromKnees;
  const auto add = [&](const std::string& human, int body, const std::string& note,
                       double weight = 1.0) {
    if (body >= 0) d.links.push_back({human, detail::bodyLink(model, body), note, weight});
  };
  // The trunk: the pelvis is the body the legs hang from; the chest the one the arms hang from.
  const bool legs = layout.pelvis >= 0;
  const int root = 0;
  if (d.floatingBase) {
    if (!legs || layout.pelvis == root) {
      d.base = MappingDraft::Link{
          "Pelvis", detail::bodyLink(model, root),
          legs ? "the floating root; the legs hang from it" : "the floating root (no legs found)"};
      if (layout.chest > root) add("T8", layout.chest, "the arms hang from it");
    } else {
      d.base =
          MappingDraft::Link{"T8", detail::bodyLink(model, root),
                             "the floating root is the trunk: the legs hang from a body below it"};
      add("Pelvis", layout.pelvis, "the legs hang from it");
      if (layout.chest > root)
        d.checks.push_back("the arms hang from '" + detail::bodyLink(model, layout.chest) +
                           "', above the root: the trunk between is not mapped");
    }
  } else if (layout.chest > root) {
    add("T8", layout.chest, "the arms hang from it");
  }
  if (layout.head >= 0 && layout.head != layout.chest && layout.head != root)
    add("Head", layout.head, "the end of the neck's chain");
  else
    d.checks.push_back("no head that a joint moves: Head is not mapped");
  const auto limbNames = [](Limb limb) -> std::array<const char*, 3> {
    switch (limb) {
      case Limb::LeftArm:
        return {"LeftUpperArm", "LeftForeArm", "LeftHand"};
      case Limb::RightArm:
        return {"RightUpperArm", "RightForeArm", "RightHand"};
      case Limb::LeftLeg:
        return {"LeftUpperLeg", "LeftLowerLeg", "LeftFoot"};
      default:
        return {"RightUpperLeg", "RightLowerLeg", "RightFoot"};
    }
  };
  for (const LimbChain* chain : layout.chains()) {
    const auto names = limbNames(chain->limb);
    if (!chain->found()) {
      if (!chain->path.empty())
        d.checks.push_back(std::string(toString(chain->limb)) +
                           ": no elbow or knee found halfway along it: not mapped");
      continue;
    }
    const std::string hinge = model.body(chain->hinge).joint;
    const bool arm = chain->limb == Limb::LeftArm || chain->limb == Limb::RightArm;
    if (chain->upperTwist >= 0)
      add(names[0], chain->upper,
          "after '" + model.body(chain->upperTwist).joint +
              "', the only joint that twists it; at half weight, as that joint also aims the " +
              (arm ? "forearm" : "lower leg"),
          kUpperArmTwistedAtElbowWeight);
    else
      add(names[0], chain->upper,
          std::string("the body the ") + (arm ? "elbow" : "knee") + " '" + hinge + "' hangs from");
    add(names[1], chain->lower,
        chain->lowerAfterHinge
            ? "the last body above the wrist's joints, moved by '" +
                  model.body(chain->lower).joint + "'"
            : std::string("moved by the ") + (arm ? "elbow" : "knee") +
                  (chain->hingeOneSided ? "" : " (its range is not one-sided: check)"));
    if (chain->end >= 0 && chain->end != chain->lower)
      add(names[2], chain->end,
          arm ? "the first branch below the elbow, or the arm's end"
              : "the last ankle joint's body");
  }
  // Calibration poses.
  d.npose = solveIdealPose(model, layout, IdealPose::NPose);
  d.tpose = solveIdealPose(model, layout, IdealPose::TPose);
  // Soles, with the robot standing in its N-pose.
  for (const LimbChain* leg : {&layout.leftLeg, &layout.rightLeg}) {
    if (!leg->found() || leg->end < 0) continue;
    const SoleGuess s = guessSole(model, *leg, d.npose.joints, d.forward);
    if (s.frame < 0) continue;
    d.feet.push_back({leg == &layout.leftLeg ? "left" : "right", model.frame(s.frame).name,
                      s.length, s.width, s.offset, s.source});
  }
  if (d.feet.size() != 2) d.feet.clear();
  // Velocity limits: one for all when no joint has a usable one, else per joint.
  int placeholders = 0;
  for (const Variable& v : model.variables())
    if (detail::placeholderVelocity(v.limits.velocity)) {
      ++placeholders;
      d.slowJoints.push_back(v.name);
    }
  // Every joint with the same velocity limit: a placeholder too (a model generated without its
  // actuators' figures; the human models give every joint 1 rad/s).
  bool allSame = model.variableCount() >= 6;
  for (const Variable& v : model.variables())
    allSame = allSame && v.limits.velocity == model.variable(0).limits.velocity;
  if (allSame) placeholders = model.variableCount();
  if (placeholders == model.variableCount() && placeholders > 0) {
    d.jointVelocityLimit = kDraftVelocity;
    d.slowJoints.clear();
  }
  if (!d.forwardFromKnees) d.checks.push_back("robot_forward: no knees to tell, +x assumed");
  return d;
}

namespace detail {

inline std::string yamlName(const std::string& name) {
  bool plain = !name.empty();
  for (const char c : name)
    plain = plain && (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' ||
                      c == '.' || c == '/');
  if (plain) return name;
  std::string quoted = "\"";
  for (const char c : name)
    quoted += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
  return quoted + "\"";
}

inline std::string draftNumber(double x, const char* format = "%.4f") {
  char text[48];
  std::snprintf(text, sizeof text, format, x + 0.0);
  std::string s = text;
  // Trailing zeros are noise in a file a person reads.
  if (s.find('.') != std::string::npos) {
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
  }
  return s == "-0" ? "0" : s;
}

inline std::string draftVector(const Vector3& v) {
  return "[" + draftNumber(v.x()) + ", " + draftNumber(v.y()) + ", " + draftNumber(v.z()) + "]";
}

inline void writePose(std::ostream& out, const Model& model, const char* frame,
                      const IdealPoseSolution& pose, const std::string& comment) {
  out << "  - frame: " << frame << "   # " << comment << "\n";
  std::string joints;
  for (int v = 0; v < model.variableCount(); ++v)
    if (std::abs(pose.joints[v]) >= 5e-5)
      joints +=
          "      " + yamlName(model.variable(v).name) + ": " + draftNumber(pose.joints[v]) + "\n";
  if (!joints.empty()) out << "    joints:\n" << joints;
}

}  // namespace detail

/// The draft as a commented mapping file that `retarget run` reads unedited.
inline void writeMappingDraft(std::ostream& out, const Model& model, const MappingDraft& d) {
  const double deg = 180.0 / kPi;
  out << "# " << d.robot << " (" << d.source << "): a mapping drafted by `retarget init-map`\n"
      << "# from the kinematic tree alone. Each entry says what it was found from. Before "
         "trusting\n"
      << "# it, run a clip with --report and look at the page's front and side views\n"
      << "# (docs/new_robot.md): the feet and hands on their own sides, the elbows and knees\n"
      << "# bending the way the person's do.\n";
  if (!d.checks.empty()) {
    out << "# To check:\n";
    for (const std::string& c : d.checks) out << "#   - " << c << "\n";
  }
  out << "floating_base: " << (d.floatingBase ? "true" : "false") << "\n";
  out << "robot_forward: " << detail::draftVector(d.forward) << "   # "
      << (d.forwardFromKnees ? "the way the knees bend the feet away from (sure)"
                             : "no knees to tell: +x assumed (check)")
      << "\n";
  if (d.base)
    out << "base: {human: " << d.base->human << ", robot: " << detail::yamlName(d.base->robot)
        << "}   # " << d.base->note << "\n";
  out << "links:\n";
  for (const MappingDraft::Link& l : d.links)
    out << "  - {human: " << l.human << ", robot: " << detail::yamlName(l.robot)
        << (l.weight != 1.0 ? ", weight: " + detail::draftNumber(l.weight) : "") << "}   # "
        << l.note << "\n";
  // The calibration poses, the one nearer the robot's zero posture first.
  const bool nFirst = d.npose.joints.lpNorm<1>() <= d.tpose.joints.lpNorm<1>();
  const auto fit = [&](const IdealPoseSolution& p) {
    return "limbs within " + detail::draftNumber(p.worstDirection * deg, "%.1f") +
           " deg of it, hinges " + detail::draftNumber(p.worstFlexion * deg, "%.1f") + " deg";
  };
  out << "# The robot's joints in each calibration pose the person may stand in: the initial\n"
      << "# guess of the posture solved from the recording's own calibration frame. The first\n"
      << "# one the motion has is used.\n"
      << "calibration:\n";
  const std::string n = "arms down, elbows folding forward; " + fit(d.npose);
  const std::string t = "arms out sideways, palms down; " + fit(d.tpose);
  const std::string identity = "MVN's identity pose (every segment world-aligned): as the T-pose";
  if (nFirst) {
    detail::writePose(out, model, "npose", d.npose, n);
    detail::writePose(out, model, "tpose", d.tpose, t);
    detail::writePose(out, model, "identity", d.tpose, identity);
  } else {
    detail::writePose(out, model, "identity", d.tpose, identity);
    detail::writePose(out, model, "tpose", d.tpose, t);
    detail::writePose(out, model, "npose", d.npose, n);
  }
  detail::writePose(out, model, "rest", d.tpose,
                    "any other BVH rest pose: solved from the T-pose's joints");
  if (d.jointVelocityLimit)
    out << "joint_velocity_limit: " << detail::draftNumber(*d.jointVelocityLimit)
        << "   # the model gives no joint a usable velocity limit (none, or one for all)\n";
  if (!d.slowJoints.empty()) {
    out << "joints:   # the model's velocity limit is absent or a placeholder (> 100 rad/s)\n";
    for (const std::string& j : d.slowJoints)
      out << "  " << detail::yamlName(j) << ": {velocity: " << detail::draftNumber(kDraftVelocity)
          << "}\n";
  }
  if (!d.feet.empty()) {
    out << "# Balance and contacts (retarget run --contacts --balance): each sole's frame, its\n"
        << "# length × width (m) and its centre in that frame.\n"
        << "feet:\n";
    for (const MappingDraft::Foot& f : d.feet)
      out << "  " << f.side << ": {frame: " << detail::yamlName(f.frame) << ", size: ["
          << detail::draftNumber(f.length, "%.3f") << ", " << detail::draftNumber(f.width, "%.3f")
          << "], offset: " << detail::draftVector(f.offset) << "}   # from " << toString(f.source)
          << (f.source == SoleGuess::Source::Corners || f.source == SoleGuess::Source::Collision
                  ? ""
                  : " (check)")
          << "\n";
  }
}

}  // namespace retarget
