#pragma once
// What every motion a reader returns must satisfy, whatever the file held: the fuzz targets
// trap (a finding) when a reader lets a non-finite or non-unit value through instead of
// rejecting the file with retarget::Error.
#include <cmath>
#include <cstdlib>

#include "retarget/io/motion.hpp"

namespace retarget::fuzz {

inline void requireSound(const HumanFrame& frame, int segments) {
  if (frame.segmentCount() != segments || !std::isfinite(frame.time)) std::abort();
  for (const Quaternion& q : frame.orientations)
    if (!q.coeffs().allFinite() || std::abs(q.norm() - 1.0) > 1e-6) std::abort();
  for (const Vector3& w : frame.angularVelocities)
    if (!w.allFinite()) std::abort();
  for (const Vector3& p : frame.positions)
    if (!p.allFinite()) std::abort();
}

inline void requireSound(const Motion& motion) {
  if (!(motion.frameRate > 0.0) || !std::isfinite(motion.frameRate)) std::abort();
  for (const HumanFrame& f : motion.frames) requireSound(f, motion.segmentCount());
  for (const auto& [name, f] : motion.calibrationFrames) requireSound(f, motion.segmentCount());
}

}  // namespace retarget::fuzz
