#pragma once
// A human motion in memory: what every motion reader produces (MVNX, BVH) and what the
// retargeter consumes frame by frame. Segments are named; when a reader recognises the input's
// skeleton convention, the segments it knows carry the canonical Xsens names
// (mvnSegmentNames(): Pelvis, T8, Head, RightUpperArm, ...), so that a robot's mapping is
// written once for every input.

#include <array>
#include <string>
#include <utility>
#include <vector>

#include "retarget/core/error.hpp"
#include "retarget/retargeting/human_frame.hpp"

namespace retarget {

struct Motion {
  std::string source;  // the file it was read from (for messages)
  std::string format;  // e.g. "MVNX 4", "BVH (CMU MotionBuilder-friendly)"
  /// Whether the reader knew the skeleton's convention and gave its segments the canonical
  /// names (false: a BVH skeleton it did not recognise, whose joints keep the file's names).
  bool canonicalSkeleton = true;
  double frameRate = 0.0;             // Hz
  std::vector<std::string> segments;  // HumanFrame segment i is segments[i]
  /// The segment each one hangs from (−1: a root), when the file says (BVH's hierarchy); empty
  /// otherwise (MVNX: the 23 segments' tree is fixed, see mvnSegmentParents()).
  std::vector<int> segmentParents;
  std::vector<HumanFrame> frames;  // the recording; time in seconds from its first frame
  /// Named calibration poses kept apart from the recording (MVNX: identity, tpose, tpose-isb,
  /// npose; BVH: rest, the skeleton with every rotation zero).
  std::vector<std::pair<std::string, HumanFrame>> calibrationFrames;
  /// MVNX footContacts per frame when the file has them (LeftHeel, LeftToe, RightHeel,
  /// RightToe), else empty.
  std::vector<std::array<bool, 4>> footContacts;

  int segmentCount() const { return static_cast<int>(segments.size()); }
  int findSegment(const std::string& name) const {
    for (int i = 0; i < segmentCount(); ++i)
      if (segments[i] == name) return i;
    return -1;
  }
  int segmentIndex(const std::string& name) const {
    const int i = findSegment(name);
    if (i < 0) throw Error(source + ": the motion has no segment named '" + name + "'");
    return i;
  }
  const HumanFrame* findCalibrationFrame(const std::string& name) const {
    for (const auto& [label, frame] : calibrationFrames)
      if (label == name) return &frame;
    return nullptr;
  }
};

/// Names the "rest" calibration frame after its arms too, "npose" when the left upper arm hangs
/// down and "tpose" when it is horizontal, so that mapping files written for MVNX's npose and
/// tpose calibrate BVH input as well (the CMU MotionBuilder and DAZ rest poses are T-poses, the
/// 3dsMax one an N-pose). Needs the canonical segment names; a name already there is kept.
inline void nameRestPoseByArms(Motion& motion) {
  const HumanFrame* rest = motion.findCalibrationFrame("rest");
  const int upper = motion.findSegment("LeftUpperArm"), fore = motion.findSegment("LeftForeArm");
  if (!rest || upper < 0 || fore < 0 || rest->positions.size() != motion.segments.size()) return;
  const HumanFrame pose = *rest;  // the vector below may grow
  const Vector3 arm = (pose.positions[fore] - pose.positions[upper]).normalized();
  if (arm.z() < -0.9 && !motion.findCalibrationFrame("npose"))
    motion.calibrationFrames.emplace_back("npose", pose);
  if (std::abs(arm.y()) > 0.9 && !motion.findCalibrationFrame("tpose"))
    motion.calibrationFrames.emplace_back("tpose", pose);
}

}  // namespace retarget
