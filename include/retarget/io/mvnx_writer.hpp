#pragma once
// Writes a Motion as MVNX 4 (the subset the reader reads: segments, calibration frames,
// normal frames with orientation, position and angularVelocity). Used to ship procedural
// motions through the same path as recordings, by the tests that retarget a robot onto itself
// from a file, and by `retarget replay --save-sent` (what a stream carried, for `retarget run`).
// Every number is written in its shortest round-trip form: the reader gets the same doubles
// back. Frame times go in whole milliseconds when they are (MVNX's unit).

#include <charconv>
#include <cmath>
#include <ostream>

#include "retarget/io/motion.hpp"

namespace retarget {

inline void writeMvnx(std::ostream& out, const Motion& motion) {
  const auto number = [&](double v) {
    char buffer[32];
    const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, v);
    out.write(buffer, ec == std::errc() ? end - buffer : 0);
  };
  const auto milliseconds = [](double seconds) {
    const double ms = seconds * 1000.0;
    return std::abs(ms - std::round(ms)) < 1e-6 ? std::round(ms) : ms;
  };
  out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<mvnx version=\"4\">\n"
      << "<subject label=\"retarget\" frameRate=\"";
  number(motion.frameRate);
  out << "\" segmentCount=\"" << motion.segmentCount() << "\">\n<segments>\n";
  for (int i = 0; i < motion.segmentCount(); ++i)
    out << "<segment label=\"" << motion.segments[i] << "\" id=\"" << i + 1 << "\"/>\n";
  out << "</segments>\n<frames segmentCount=\"" << motion.segmentCount() << "\">\n";
  auto vectors = [&](const char* tag, const auto& values, auto write) {
    out << "<" << tag << ">";
    for (std::size_t i = 0; i < values.size(); ++i) write(values[i]);
    out << "</" << tag << ">\n";
  };
  auto frame = [&](const HumanFrame& f, const std::string& type, int index) {
    out << "<frame time=\"";
    number(milliseconds(f.time));
    out << "\"";
    if (index >= 0) out << " index=\"" << index << "\"";
    out << " type=\"" << type << "\">\n";
    vectors("orientation", f.orientations, [&](const Quaternion& q) {
      for (const double v : {q.w(), q.x(), q.y(), q.z()}) number(v), out << " ";
    });
    vectors("position", f.positions, [&](const Vector3& p) {
      for (const double v : {p.x(), p.y(), p.z()}) number(v), out << " ";
    });
    if (type == "normal")
      vectors("angularVelocity", f.angularVelocities, [&](const Vector3& w) {
        for (const double v : {w.x(), w.y(), w.z()}) number(v), out << " ";
      });
    out << "</frame>\n";
  };
  for (const auto& [label, f] : motion.calibrationFrames) frame(f, label, -1);
  for (std::size_t k = 0; k < motion.frames.size(); ++k)
    frame(motion.frames[k], "normal", static_cast<int>(k));
  out << "</frames>\n</subject>\n</mvnx>\n";
}

}  // namespace retarget
