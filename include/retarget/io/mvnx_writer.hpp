#pragma once
// Writes a Motion as MVNX 4 (the subset the reader reads: segments, calibration frames,
// normal frames with orientation, position and angularVelocity). Used to ship procedural
// motions through the same path as recordings, and by the tests that retarget a robot onto
// itself from a file.

#include <ostream>

#include "retarget/io/motion.hpp"

namespace retarget {

inline void writeMvnx(std::ostream& out, const Motion& motion) {
  const auto old = out.precision(12);
  out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<mvnx version=\"4\">\n"
      << "<subject label=\"retarget\" frameRate=\"" << motion.frameRate << "\" segmentCount=\""
      << motion.segmentCount() << "\">\n<segments>\n";
  for (int i = 0; i < motion.segmentCount(); ++i)
    out << "<segment label=\"" << motion.segments[i] << "\" id=\"" << i + 1 << "\"/>\n";
  out << "</segments>\n<frames segmentCount=\"" << motion.segmentCount() << "\">\n";
  auto vectors = [&](const char* tag, const auto& values, auto write) {
    out << "<" << tag << ">";
    for (std::size_t i = 0; i < values.size(); ++i) write(values[i]);
    out << "</" << tag << ">\n";
  };
  auto frame = [&](const HumanFrame& f, const std::string& type, int index) {
    out << "<frame time=\"" << f.time * 1000.0 << "\"";
    if (index >= 0) out << " index=\"" << index << "\"";
    out << " type=\"" << type << "\">\n";
    vectors("orientation", f.orientations, [&](const Quaternion& q) {
      out << q.w() << " " << q.x() << " " << q.y() << " " << q.z() << " ";
    });
    vectors("position", f.positions,
            [&](const Vector3& p) { out << p.x() << " " << p.y() << " " << p.z() << " "; });
    if (type == "normal")
      vectors("angularVelocity", f.angularVelocities,
              [&](const Vector3& w) { out << w.x() << " " << w.y() << " " << w.z() << " "; });
    out << "</frame>\n";
  };
  for (const auto& [label, f] : motion.calibrationFrames) frame(f, label, -1);
  for (std::size_t k = 0; k < motion.frames.size(); ++k)
    frame(motion.frames[k], "normal", static_cast<int>(k));
  out << "</frames>\n</subject>\n</mvnx>\n";
  out.precision(old);
}

}  // namespace retarget
