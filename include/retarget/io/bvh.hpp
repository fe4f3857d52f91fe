#pragma once
// BVH reader: the hierarchy (offsets, per-joint channel lists in any order), the motion block,
// segment world orientations by forward kinematics of the skeleton, angular velocities by
// central differences on SO(3), positions in metres, and BVH's Y-up world turned into the
// Z-up world of URDF robots (x ← z, y ← x, z ← y: a person facing BVH's +z faces +x).
//
// Skeleton profiles: the CMU conversions come in three conventions (MotionBuilder-, 3dsMax- and
// DAZ-friendly) that name the same bone differently ("LeftShoulder" is the clavicle in one and
// the upper arm in another); LAFAN1 (Ubisoft La Forge) and Mixamo (its joints prefixed
// "mixamorig:") name the spine Spine, Spine1, Spine2. The reader detects them and renames the
// joints it knows to the canonical Xsens segment names (Pelvis, T8, Head, LeftUpperArm, ...);
// other joints keep their names, as do all of an unrecognised skeleton's (a mapping's
// `skeleton:` profile then names them, io/mapping.hpp). The rest pose (every rotation zero) is kept
// as the calibration frame "rest", and also as "tpose" or "npose" when its arms are horizontal or
// hang down.
//
// Errors name the file and line: unbalanced braces, an unknown channel, a missing or
// non-numeric value, a frame row of the wrong length, a frame count that does not match.

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "retarget/io/detail/read_file.hpp"
#include "retarget/io/motion.hpp"
#include "retarget/lie/so3.hpp"

namespace retarget {

struct BvhOptions {
  /// Metres per BVH unit; 0 guesses it from the rest pose's height (metres, centimetres,
  /// inches, or else scaled to a 1.7 m person).
  double metresPerUnit = 0.0;
  /// Rename the joints of a recognised convention to the canonical segment names.
  bool canonicalNames = true;
};

namespace detail {

struct BvhJoint {
  std::string name;
  int parent = -1;
  Vector3 offset = Vector3::Zero();
  std::vector<int> channels;  // 0..2 position x y z, 3..5 rotation x y z
  int firstChannel = 0;
};

class BvhTokens {
 public:
  BvhTokens(const std::string& text, const std::string& file) : file_(file) {
    int line = 1;
    std::size_t i = 0;
    while (i < text.size()) {
      const char c = text[i];
      if (c == '\n') {
        ++line;
        ++i;
      } else if (std::isspace(static_cast<unsigned char>(c))) {  // the same test as below:
        // a blank the token loop stops at (\f, \v) must be skipped here (found by fuzzing:
        // an empty token and no progress)
        ++i;
      } else if (c == '{' || c == '}') {
        tokens_.push_back({std::string(1, c), line});
        ++i;
      } else {
        std::size_t j = i;
        while (j < text.size() && !std::isspace(static_cast<unsigned char>(text[j])) &&
               text[j] != '{' && text[j] != '}')
          ++j;
        tokens_.push_back({text.substr(i, j - i), line});
        i = j;
      }
    }
  }
  bool done() const { return next_ >= tokens_.size(); }
  std::size_t remaining() const { return done() ? 0 : tokens_.size() - next_; }
  int line() const {
    return done() ? (tokens_.empty() ? 1 : tokens_.back().line) : tokens_[next_].line;
  }
  const std::string& peek() const {
    static const std::string end;
    return done() ? end : tokens_[next_].text;
  }
  std::string take(const char* what) {
    if (done())
      throw Error(file_ + ":" + std::to_string(line()) + ": unexpected end of file, expected " +
                  what);
    return tokens_[next_++].text;
  }
  void expect(const std::string& word) {
    const int l = line();
    const std::string t = take(word.c_str());
    if (t != word)
      throw Error(file_ + ":" + std::to_string(l) + ": expected '" + word + "', found '" + t + "'");
  }
  double number(const char* what) {
    const int l = line();
    const std::string t = take(what);
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (end == t.c_str() || *end != '\0' || !std::isfinite(v))
      throw Error(file_ + ":" + std::to_string(l) + ": " + what + ": '" + t +
                  "' is not a finite number");
    return v;
  }
  const std::string& file() const { return file_; }

 private:
  struct Token {
    std::string text;
    int line;
  };
  std::string file_;
  std::vector<Token> tokens_;
  std::size_t next_ = 0;
};

inline void parseBvhJoint(BvhTokens& t, std::vector<BvhJoint>& joints, int parent, int& channels) {
  BvhJoint joint;
  joint.name = t.take("a joint name");
  joint.parent = parent;
  t.expect("{");
  t.expect("OFFSET");
  for (int k = 0; k < 3; ++k) joint.offset[k] = t.number("OFFSET");
  t.expect("CHANNELS");
  const int line = t.line();
  const double count = t.number("CHANNELS count");
  if (count < 0 || count > 6 || count != std::floor(count))
    throw Error(t.file() + ":" + std::to_string(line) + ": joint '" + joint.name +
                "': bad channel count");
  static const std::map<std::string, int> names = {{"Xposition", 0}, {"Yposition", 1},
                                                   {"Zposition", 2}, {"Xrotation", 3},
                                                   {"Yrotation", 4}, {"Zrotation", 5}};
  for (int k = 0; k < int(count); ++k) {
    const int l = t.line();
    const std::string c = t.take("a channel name");
    const auto it = names.find(c);
    if (it == names.end())
      throw Error(t.file() + ":" + std::to_string(l) + ": joint '" + joint.name +
                  "': unknown channel '" + c + "'");
    joint.channels.push_back(it->second);
  }
  joint.firstChannel = channels;
  channels += int(count);
  const int self = static_cast<int>(joints.size());
  joints.push_back(joint);
  while (true) {
    const std::string& next = t.peek();
    if (next == "}") {
      t.take("}");
      return;
    }
    if (next == "JOINT") {
      t.take("JOINT");
      parseBvhJoint(t, joints, self, channels);
    } else if (next == "End") {
      t.take("End");
      t.expect("Site");
      t.expect("{");
      t.expect("OFFSET");
      for (int k = 0; k < 3; ++k) t.number("OFFSET");
      t.expect("}");
    } else {
      throw Error(t.file() + ":" + std::to_string(t.line()) + ": joint '" + joint.name +
                  "': expected JOINT, End Site or '}', found '" + next + "'");
    }
  }
}

/// Canonical names of the skeleton conventions the reader knows: the three CMU exports
/// (MotionBuilder-, 3dsMax- and DAZ-friendly, which name the same bones differently), LAFAN1
/// and Mixamo. A namespace prefix shared by every joint ("mixamorig:Hips") is looked through.
inline std::map<std::string, std::string> bvhProfile(const std::vector<BvhJoint>& joints,
                                                     std::string& convention) {
  std::string prefix = joints.empty() ? "" : joints[0].name;
  prefix = prefix.substr(0, prefix.rfind(':') == std::string::npos ? 0 : prefix.rfind(':') + 1);
  for (const BvhJoint& j : joints)
    if (j.name.compare(0, prefix.size(), prefix) != 0) prefix.clear();
  auto has = [&](const char* name) {
    for (const BvhJoint& j : joints)
      if (j.name == prefix + name) return true;
    return false;
  };
  std::map<std::string, std::string> m;
  const char* sides[2][2] = {{"Left", "l"}, {"Right", "r"}};
  // The limbs as MotionBuilder names them, which LAFAN1 and Mixamo share (LAFAN1's toe is
  // "Toe", the others' "ToeBase").
  const auto limbsAsMotionBuilder = [&](const std::string& S, bool toe) {
    m[S + "Shoulder"] = S + "Shoulder";
    m[S + "Arm"] = S + "UpperArm";
    m[S + "ForeArm"] = S + "ForeArm";
    m[S + "Hand"] = S + "Hand";
    m[S + "UpLeg"] = S + "UpperLeg";
    m[S + "Leg"] = S + "LowerLeg";
    m[S + "Foot"] = S + "Foot";
    m[S + (toe ? "Toe" : "ToeBase")] = S + "Toe";
  };
  if (has("LeftUpLeg") && has("LeftArm") && has("Spine2") && !has("LowerBack")) {
    const bool mixamo = prefix.rfind("mixamorig", 0) == 0;
    convention = mixamo ? "Mixamo" : has("LeftToe") ? "LAFAN1" : "Mixamo-style";
    m = {{"Hips", "Pelvis"}, {"Spine", "L3"},  {"Spine1", "T12"},
         {"Spine2", "T8"},   {"Neck", "Neck"}, {"Head", "Head"}};
    for (auto& s : sides) limbsAsMotionBuilder(s[0], has((std::string(s[0]) + "Toe").c_str()));
  } else if (has("LeftUpLeg") && has("LeftArm")) {
    convention = "CMU MotionBuilder-friendly";
    m = {{"Hips", "Pelvis"}, {"LowerBack", "L5"}, {"Spine", "L3"},
         {"Spine1", "T8"},   {"Neck", "Neck"},    {"Head", "Head"}};
    for (auto& s : sides) limbsAsMotionBuilder(s[0], false);
  } else if (has("LeftCollar") && has("LeftHip")) {
    convention = "CMU 3dsMax-friendly";
    m = {{"Hips", "Pelvis"}, {"lowerback", "L5"},   {"Chest", "L3"},
         {"Chest2", "T8"},   {"lowerneck", "Neck"}, {"Head", "Head"}};
    for (auto& s : sides) {
      const std::string S = s[0];
      m[S + "Collar"] = S + "Shoulder";
      m[S + "Shoulder"] = S + "UpperArm";
      m[S + "Elbow"] = S + "ForeArm";
      m[S + "Wrist"] = S + "Hand";
      m[S + "Hip"] = S + "UpperLeg";
      m[S + "Knee"] = S + "LowerLeg";
      m[S + "Ankle"] = S + "Foot";
      m[S + "Toe"] = S + "Toe";
    }
  } else if (has("lThigh") && has("lShldr")) {
    convention = "CMU DAZ-friendly";
    m = {{"hip", "Pelvis"}, {"abdomen", "L5"}, {"chest", "T8"}, {"neck", "Neck"}, {"head", "Head"}};
    for (auto& s : sides) {
      const std::string S = s[0], l = s[1];
      m[l + "Collar"] = S + "Shoulder";
      m[l + "Shldr"] = S + "UpperArm";
      m[l + "ForeArm"] = S + "ForeArm";
      m[l + "Hand"] = S + "Hand";
      m[l + "Thigh"] = S + "UpperLeg";
      m[l + "Shin"] = S + "LowerLeg";
      m[l + "Foot"] = S + "Foot";
    }
  } else {
    convention = "unrecognised skeleton";
    return m;
  }
  if (prefix.empty()) return m;
  std::map<std::string, std::string> prefixed;
  for (const auto& [name, segment] : m) prefixed[prefix + name] = segment;
  return prefixed;
}

}  // namespace detail

/// Reads a BVH document from memory; `file` names it in messages.
inline Motion readBvhString(const std::string& text, const std::string& file = "<bvh>",
                            const BvhOptions& options = {}) {
  detail::BvhTokens t(text, file);
  t.expect("HIERARCHY");
  t.expect("ROOT");
  std::vector<detail::BvhJoint> joints;
  int channels = 0;
  detail::parseBvhJoint(t, joints, -1, channels);
  t.expect("MOTION");
  t.expect("Frames:");
  const int framesLine = t.line();
  const double frameCount = t.number("Frames");
  if (frameCount < 1 || frameCount != std::floor(frameCount))
    throw Error(file + ":" + std::to_string(framesLine) + ": Frames: must be a positive integer");
  // Checked before anything is sized from it (and before the conversion to int): the rows
  // must be there. Three tokens (Frame Time: value) precede them.
  const double available = double(t.remaining()) - 3.0;
  if (frameCount > available / std::max(channels, 1) + 1.0)  // (a short last row: below)
    throw Error(file + ":" + std::to_string(framesLine) +
                ": Frames: " + std::to_string(static_cast<long long>(std::min(frameCount, 9e18))) +
                " but the file holds only " + std::to_string(static_cast<long long>(available)) +
                " channel values (truncated file, or Frames: too large)");
  t.expect("Frame");
  t.expect("Time:");
  const double dt = t.number("Frame Time");
  if (!(dt > 0)) throw Error(file + ": Frame Time must be > 0");
  const int frames = int(frameCount);
  std::vector<double> values(static_cast<std::size_t>(frames) * channels);
  for (int k = 0; k < frames; ++k) {
    for (int c = 0; c < channels; ++c) {
      if (t.done())
        throw Error(file + ":" + std::to_string(t.line()) + ": frame " + std::to_string(k) +
                    " of " + std::to_string(frames) + " has " + std::to_string(c) +
                    " values, expected " + std::to_string(channels) +
                    " (missing channel or truncated file)");
      values[std::size_t(k) * channels + c] = t.number("a channel value");
    }
  }
  if (!t.done())
    throw Error(file + ":" + std::to_string(t.line()) + ": more values than " +
                std::to_string(frames) + " frames of " + std::to_string(channels) +
                " channels (a row too long, or Frames: too small)");

  Motion motion;
  motion.source = file;
  std::string convention;
  const auto profile = detail::bvhProfile(joints, convention);
  motion.format = "BVH (" + convention + ")";
  motion.canonicalSkeleton = !profile.empty() && options.canonicalNames;
  motion.frameRate = 1.0 / dt;
  for (const detail::BvhJoint& j : joints) {
    const auto it = profile.find(j.name);
    motion.segments.push_back(options.canonicalNames && it != profile.end() ? it->second : j.name);
    motion.segmentParents.push_back(j.parent);
  }
  const int n = static_cast<int>(joints.size());
  Matrix3 C;  // BVH (x right, y up, z forward) → URDF (x forward, y left, z up)
  C << 0, 0, 1, 1, 0, 0, 0, 1, 0;

  std::vector<Matrix3> Rw(n);
  std::vector<Vector3> pw(n);
  auto pose = [&](const double* v, HumanFrame& out) {  // v == nullptr: the rest pose
    for (int j = 0; j < n; ++j) {
      const detail::BvhJoint& joint = joints[j];
      Matrix3 R = Matrix3::Identity();
      Vector3 translation = joint.offset;
      for (std::size_t c = 0; c < joint.channels.size(); ++c) {
        const double value = v ? v[joint.firstChannel + c] : 0.0;
        const int type = joint.channels[c];
        if (type < 3)
          translation[type] += value;  // position channels add to the offset
        else
          // fmod first: exact for degrees, and 1e308° · π would overflow to ∞ (found by
          // fuzz_bvh: NaN orientations out of a finite file)
          R = R * axisAngle(Vector3::Unit(type - 3), std::fmod(value, 360.0) * (kPi / 180.0));
      }
      if (joint.parent < 0) {
        Rw[j] = R;
        pw[j] = translation;
      } else {
        Rw[j] = Rw[joint.parent] * R;
        pw[j] = pw[joint.parent] + Rw[joint.parent] * translation;
      }
    }
    for (int j = 0; j < n; ++j) {
      out.orientations[j] = Quaternion(C * Rw[j] * C.transpose()).normalized();
      out.positions[j] = C * pw[j];
    }
  };
  HumanFrame rest(n);
  pose(nullptr, rest);
  double scale = options.metresPerUnit;
  if (!(scale > 0)) {
    double lo = 1e300, hi = -1e300;
    for (const Vector3& p : rest.positions) {
      lo = std::min(lo, p.z());
      hi = std::max(hi, p.z());
    }
    const double h = hi - lo;
    scale = h >= 1.0 && h <= 2.5 ? 1.0 : h >= 100 && h <= 250 ? 0.01 : h > 0 ? 1.7 / h : 1.0;
  }
  for (Vector3& p : rest.positions) p *= scale;
  motion.calibrationFrames.emplace_back("rest", rest);
  nameRestPoseByArms(motion);
  motion.frames.assign(static_cast<std::size_t>(frames), HumanFrame(n));
  for (int k = 0; k < frames; ++k) {
    HumanFrame& f = motion.frames[k];
    pose(&values[std::size_t(k) * channels], f);
    f.time = k * dt;
    for (Vector3& p : f.positions) p *= scale;
  }
  for (int k = 0; k < frames; ++k) {
    const int a = std::max(k - 1, 0), b = std::min(k + 1, frames - 1);
    const double span = (b - a) * dt;
    for (int j = 0; j < n; ++j)
      motion.frames[k].angularVelocities[j] =
          span > 0 ? Vector3(log(motion.frames[b].orientations[j].toRotationMatrix() *
                                 motion.frames[a].orientations[j].toRotationMatrix().transpose()) /
                             span)
                   : Vector3::Zero();
  }
  // Finite channel values can still sum past the largest double (offsets and positions of
  // 1e308) or give rates past it (a tiny Frame Time): no such value leaves the reader.
  for (int k = 0; k < frames; ++k)
    for (int j = 0; j < n; ++j)
      if (!motion.frames[k].positions[j].allFinite() ||
          !motion.frames[k].angularVelocities[j].allFinite())
        throw Error(file + ": frame " + std::to_string(k) + ", joint '" + joints[j].name +
                    "': position or rotation rate out of range");
  for (const Vector3& p : rest.positions)
    if (!p.allFinite()) throw Error(file + ": the skeleton's offsets are out of range");
  return motion;
}

inline Motion readBvh(const std::string& path, const BvhOptions& options = {}) {
  return readBvhString(detail::readTextFile(path), path, options);
}

}  // namespace retarget
