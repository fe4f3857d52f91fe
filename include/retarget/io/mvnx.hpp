#pragma once
// Xsens MVNX reader (versions 3 and 4; tinyxml2). Reads the segment labels of <segments>, and
// per <frame>: `orientation` (quaternions, scalar first), `position`, `angularVelocity` and,
// when present, `footContacts`. Frames of type `normal` form the recording; the calibration
// frames (`identity`, `tpose`, `tpose-isb`, `npose`) are kept apart by name. A frame without
// angular velocities gets them by central differences on SO(3) of its neighbours.
//
// Errors name the file and the line: malformed XML, a missing element, a vector of the wrong
// length, a non-finite number, a quaternion whose norm is off unit by more than 1e-3.

#include <tinyxml2.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "retarget/io/detail/read_file.hpp"
#include "retarget/io/motion.hpp"
#include "retarget/lie/so3.hpp"

namespace retarget {

namespace detail {

/// Parses exactly `count` numbers from an element's text; errors name file, line and element.
inline std::vector<double> mvnxNumbers(const tinyxml2::XMLElement* e, std::size_t count,
                                       const std::string& file) {
  const std::string where = file + ":" + std::to_string(e->GetLineNum()) + ": <" + e->Name() + ">";
  std::vector<double> values;
  values.reserve(count);
  const char* text = e->GetText();
  const char* p = text ? text : "";
  while (true) {
    while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r') ++p;
    if (*p == '\0') break;
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(p, &end);
    if (end == p)
      throw Error(where + ": '" + std::string(p, std::min<std::size_t>(12, std::strlen(p))) +
                  "' is not a number");
    if (!std::isfinite(v)) throw Error(where + ": non-finite value");
    values.push_back(v);
    p = end;
  }
  if (values.size() != count)
    throw Error(where + ": expected " + std::to_string(count) + " numbers, got " +
                std::to_string(values.size()));
  return values;
}

}  // namespace detail

/// Reads an MVNX document from memory; `file` names it in messages.
inline Motion readMvnxString(const std::string& xml, const std::string& file = "<mvnx>") {
  using namespace tinyxml2;
  XMLDocument doc;
  if (doc.Parse(xml.c_str(), xml.size()) != XML_SUCCESS)
    throw Error(file + ":" + std::to_string(doc.ErrorLineNum()) +
                ": malformed XML: " + doc.ErrorStr());
  const XMLElement* root = doc.FirstChildElement("mvnx");
  if (!root) throw Error(file + ": not an MVNX file (no <mvnx> element)");
  const XMLElement* subject = root->FirstChildElement("subject");
  if (!subject) throw Error(file + ": <mvnx> has no <subject>");
  Motion motion;
  motion.source = file;
  motion.format =
      std::string("MVNX ") + (root->Attribute("version") ? root->Attribute("version") : "?");
  if (subject->Attribute("frameRate") &&
      (subject->QueryDoubleAttribute("frameRate", &motion.frameRate) != tinyxml2::XML_SUCCESS ||
       !(motion.frameRate > 0.0) || !std::isfinite(motion.frameRate)))
    throw Error(file + ":" + std::to_string(subject->GetLineNum()) + ": <subject> frameRate '" +
                subject->Attribute("frameRate") + "' is not a positive number");
  const XMLElement* segments = subject->FirstChildElement("segments");
  if (!segments)
    throw Error(file + ":" + std::to_string(subject->GetLineNum()) +
                ": <subject> has no <segments>");
  for (const XMLElement* s = segments->FirstChildElement("segment"); s;
       s = s->NextSiblingElement("segment")) {
    const char* label = s->Attribute("label");
    if (!label)
      throw Error(file + ":" + std::to_string(s->GetLineNum()) + ": <segment> without a label");
    motion.segments.push_back(label);
  }
  const std::size_t n = motion.segments.size();
  if (n == 0) throw Error(file + ": <segments> lists no segment");
  const XMLElement* frames = subject->FirstChildElement("frames");
  if (!frames) throw Error(file + ": <subject> has no <frames>");

  double firstTime = std::nan("");
  std::vector<char> haveVelocity;
  for (const XMLElement* f = frames->FirstChildElement("frame"); f;
       f = f->NextSiblingElement("frame")) {
    const std::string type = f->Attribute("type") ? f->Attribute("type") : "normal";
    const std::string line = file + ":" + std::to_string(f->GetLineNum());
    const XMLElement* orientation = f->FirstChildElement("orientation");
    if (!orientation) throw Error(line + ": <frame> has no <orientation>");
    HumanFrame frame(static_cast<int>(n));
    const std::vector<double> q = detail::mvnxNumbers(orientation, 4 * n, file);
    for (std::size_t i = 0; i < n; ++i) {
      const Quaternion quat(q[4 * i], q[4 * i + 1], q[4 * i + 2], q[4 * i + 3]);
      if (!isUnitQuaternion(quat))
        throw Error(file + ":" + std::to_string(orientation->GetLineNum()) +
                    ": <orientation>: segment '" + motion.segments[i] +
                    "' has a quaternion of norm " + std::to_string(quat.norm()));
      frame.orientations[i] = quat.normalized();
    }
    if (const XMLElement* position = f->FirstChildElement("position")) {
      const std::vector<double> p = detail::mvnxNumbers(position, 3 * n, file);
      for (std::size_t i = 0; i < n; ++i)
        frame.positions[i] = Vector3(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
    }
    bool velocity = false;
    if (const XMLElement* w = f->FirstChildElement("angularVelocity")) {
      const std::vector<double> v = detail::mvnxNumbers(w, 3 * n, file);
      for (std::size_t i = 0; i < n; ++i)
        frame.angularVelocities[i] = Vector3(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
      velocity = true;
    }
    if (type != "normal") {
      frame.time = 0.0;
      motion.calibrationFrames.emplace_back(type, std::move(frame));
      continue;
    }
    const double ms = f->DoubleAttribute("time", std::nan(""));
    if (!std::isfinite(ms)) throw Error(line + ": <frame> has no valid time attribute");
    if (std::isnan(firstTime)) firstTime = ms;
    frame.time = (ms - firstTime) / 1000.0;
    if (!std::isfinite(frame.time))
      throw Error(line + ": frame time " + std::to_string(ms) + " ms is out of range");
    if (!motion.frames.empty() && !(frame.time > motion.frames.back().time))
      throw Error(line + ": frame time " + std::to_string(ms) + " ms does not increase");
    if (const XMLElement* c = f->FirstChildElement("footContacts")) {
      const std::vector<double> v = detail::mvnxNumbers(c, 4, file);
      motion.footContacts.push_back({v[0] != 0, v[1] != 0, v[2] != 0, v[3] != 0});
    }
    motion.frames.push_back(std::move(frame));
    haveVelocity.push_back(velocity);
  }
  if (motion.frames.empty()) throw Error(file + ": no frame of type 'normal'");
  if (!motion.footContacts.empty() && motion.footContacts.size() != motion.frames.size())
    throw Error(file + ": footContacts are given on some frames only");
  // Missing angular velocities: central differences on SO(3) (one-sided at the ends).
  for (std::size_t k = 0; k < motion.frames.size(); ++k) {
    if (haveVelocity[k]) continue;
    const std::size_t a = k > 0 ? k - 1 : k, b = k + 1 < motion.frames.size() ? k + 1 : k;
    const double dt = motion.frames[b].time - motion.frames[a].time;
    for (std::size_t i = 0; i < n; ++i)
      motion.frames[k].angularVelocities[i] =
          dt > 0 ? Vector3(log(motion.frames[b].orientations[i].toRotationMatrix() *
                               motion.frames[a].orientations[i].toRotationMatrix().transpose()) /
                           dt)
                 : Vector3::Zero();
  }
  for (std::size_t k = 0; k < motion.frames.size(); ++k)
    for (const Vector3& w : motion.frames[k].angularVelocities)
      if (!w.allFinite())
        throw Error(file + ": frame " + std::to_string(k) +
                    ": angular velocity out of range (frame times too close together)");
  if (!(motion.frameRate > 0)) {  // no frameRate attribute: from the frame times
    if (motion.frames.size() < 2)
      throw Error(file +
                  ": <subject> has no frameRate and there is one frame: the rate is unknown");
    motion.frameRate = double(motion.frames.size() - 1) / motion.frames.back().time;
  }
  return motion;
}

inline Motion readMvnx(const std::string& path) {
  return readMvnxString(detail::readTextFile(path), path);
}

}  // namespace retarget
