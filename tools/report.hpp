#pragma once
// The report page of `retarget run --report FILE.html`: one self-contained HTML file (no
// network, everything inlined) built from the template in tools/report/ — embedded at build
// time as report_assets.hpp — and the run's data as one JSON block: the robot's kinematic tree
// (the page computes its forward kinematics from the joint trajectory, which keeps the file
// small), the person's segment positions, per-link errors, limit contacts, step times and the
// summary, the last as the very strings the command prints.

#include <retarget/constraints/support_polygon.hpp>
#include <retarget/io/joint_csv.hpp>
#include <retarget/io/mapping.hpp>
#include <retarget/io/motion.hpp>
#include <retarget/kinematics/forward_kinematics.hpp>
#include <retarget/model/model.hpp>

#include <cmath>
#include <cstdio>
#include <ostream>
#include <string>
#include <vector>

#include "report_assets.hpp"

namespace retarget::report {

/// What the run produced, frame by frame (the rows of the CSV, plus the errors).
struct Recording {
  std::vector<double> time;
  std::vector<double> base;    // 7 per frame: x y z qw qx qy qz (floating base only)
  std::vector<double> joints;  // variableCount per frame
  std::vector<double> errors;  // mapped links per frame, degrees
  // Frames to mark on the timeline, per kind (a recovered jump, an artefact of docs/quality.md),
  // in order.
  std::vector<std::pair<std::string, std::vector<long>>> marks;
};

/// The summary as printed by the command (fixed decimals), shared by the terminal and the page.
struct SummaryText {
  struct Link {
    std::string robot, human, mean, max;
  };
  long frames = 0;
  std::vector<Link> links;
  std::string meanOverLinks;
  long contacts = 0;
  std::vector<std::pair<std::string, long>> top;  // the joints longest on a limit (≤ 5)
  std::string median, p99, max;
  std::size_t steps = 0;
  long notOk = 0;
};

inline std::string fixed(double v, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, v);
  return buffer;
}

namespace detail {

class Json {
 public:
  explicit Json(std::ostream& out) : out_(out) {}
  void string(const std::string& s) {
    out_ << '"';
    for (const char c : s) {
      if (c == '"' || c == '\\')
        out_ << '\\' << c;
      else if (c == '<')
        out_ << "\\u003c";  // never "</script>" inside the page's script block
      else if (static_cast<unsigned char>(c) < 0x20) {
        char buffer[8];
        std::snprintf(buffer, sizeof buffer, "\\u%04x", c);
        out_ << buffer;
      } else
        out_ << c;
    }
    out_ << '"';
  }
  /// `format` nullptr: the shortest form that reads back as the same double (joint values and
  /// their limits: a joint on its limit is on it in the page's data too).
  void number(double v, const char* format = "%.6g") {
    if (!std::isfinite(v)) {
      out_ << "null";
      return;
    }
    if (!format) {
      std::string s;
      appendShortest(s, v == 0.0 ? 0.0 : v);  // no "-0"
      out_ << s;
      return;
    }
    char buffer[64];
    std::snprintf(buffer, sizeof buffer, format, v);
    // Trim "1.2300" to "1.23" and "-0.000" to "0": the page's size is mostly numbers.
    std::string s = buffer;
    if (s.find('.') != std::string::npos && s.find('e') == std::string::npos) {
      while (s.back() == '0') s.pop_back();
      if (s.back() == '.') s.pop_back();
    }
    if (s == "-0") s = "0";
    out_ << s;
  }
  void numbers(const std::vector<double>& v, const char* format) {
    out_ << '[';
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (i) out_ << ',';
      number(v[i], format);
    }
    out_ << ']';
  }
  template <class T>
  void vector3(const T& v) {
    out_ << '[';
    for (int i = 0; i < 3; ++i) {
      if (i) out_ << ',';
      number(v[i], "%.9g");
    }
    out_ << ']';
  }
  std::ostream& raw() { return out_; }

 private:
  std::ostream& out_;
};

inline void writeData(std::ostream& out, const Model& model, const MappingFile& file,
                      const LinkMap& map, const Motion& motion, const std::string& urdf,
                      const std::string& errorMap, const Recording& r, const SummaryText& s,
                      const std::vector<std::vector<std::pair<long, long>>>& contacts,
                      const std::vector<double>& stepMicros) {
  Json j(out);
  auto key = [&](const char* k) {
    j.string(k);
    out << ':';
  };
  out << '{';
  key("version");
  j.string("0.1");
  out << ',';
  key("robot");
  out << '{';
  key("name");
  j.string(model.name());
  out << ',';
  key("urdf");
  j.string(urdf);
  out << ',';
  key("floating");
  out << (model.floatingBase() ? "true" : "false") << ',';
  key("forward");
  j.vector3(file.robotForward);
  out << ',';
  key("joints");
  out << '[';
  for (int v = 0; v < model.variableCount(); ++v) {
    const Variable& var = model.variable(v);
    out << (v ? "," : "") << '{';
    key("name");
    j.string(var.name);
    out << ',';
    key("lower");
    j.number(var.limits.lower, nullptr);
    out << ',';
    key("upper");
    j.number(var.limits.upper, nullptr);
    out << '}';
  }
  out << "],";
  key("bodies");
  out << '[';
  for (int b = 0; b < model.bodyCount(); ++b) {
    const Body& body = model.body(b);
    out << (b ? "," : "") << '{';
    key("name");
    j.string(body.name);
    out << ',';
    key("parent");
    out << body.parent << ',';
    key("type");
    j.string(body.type == JointType::Prismatic ? "prismatic" : "revolute");
    out << ',';
    key("p");
    j.vector3(body.parent_M_joint.p);
    out << ',';
    key("R");
    out << '[';
    for (int i = 0; i < 9; ++i) {
      if (i) out << ',';
      j.number(body.parent_M_joint.R(i / 3, i % 3), "%.9g");
    }
    out << "],";
    key("axis");
    j.vector3(body.axis);
    out << ',';
    key("variable");
    out << std::max(body.variable, 0) << ',';
    key("multiplier");
    j.number(b == 0 ? 0.0 : body.multiplier, "%.9g");
    out << ',';
    key("offset");
    j.number(body.offset, "%.9g");
    out << '}';
  }
  out << "],";
  key("links");
  out << '[';
  for (std::size_t i = 0; i < map.links.size(); ++i) {
    const Frame& f = model.frame(model.frameIndex(map.links[i].robotLink));
    out << (i ? "," : "") << '{';
    key("name");
    j.string(f.name);
    out << ',';
    key("body");
    out << f.body << ',';
    key("p");
    j.vector3(f.body_M_frame.p);
    out << '}';
  }
  out << "],";
  // The mapping file's soles: each one's body and its corners in the body's frame.
  key("soles");
  out << '[';
  bool firstSole = true;
  for (const MappingFile::Foot& foot : file.feet) {
    const int frame = model.findFrame(foot.frame);
    if (frame < 0) continue;
    const Frame& f = model.frame(frame);
    out << (firstSole ? "" : ",") << '{';
    firstSole = false;
    key("body");
    out << f.body << ',';
    key("corners");
    out << '[';
    for (int c = 0; c < 4; ++c) {
      // Around the rectangle: (−,−), (+,−), (+,+), (−,+) in the sole's x, y.
      const double x = (c == 1 || c == 2 ? 0.5 : -0.5) * foot.length;
      const double y = (c >= 2 ? 0.5 : -0.5) * foot.width;
      if (c) out << ',';
      j.vector3(f.body_M_frame.act(foot.offset + Vector3(x, y, 0)));
    }
    out << "]}";
  }
  out << "],";
  // The library's body origins at the first frame: the browser test checks the page's own
  // forward kinematics against them.
  key("bodyOriginsAtFirstFrame");
  out << '[';
  if (!r.time.empty()) {
    const int n = model.variableCount();
    Pose base;
    if (model.floatingBase()) {
      base.p = Vector3(r.base[0], r.base[1], r.base[2]);
      base.R = Quaternion(r.base[3], r.base[4], r.base[5], r.base[6]).toRotationMatrix();
    }
    Data data(model);
    forwardKinematics(model, data, base,
                      Eigen::Map<const Eigen::VectorXd>(r.joints.data(), n).eval());
    for (int b = 0; b < model.bodyCount(); ++b) {
      if (b) out << ',';
      j.vector3(data.oMb[b].p);
    }
    out << "],";
    // ... and the soles' corners there (the outlines the page draws).
    key("soleCornersAtFirstFrame");
    out << '[';
    bool first = true;
    for (const MappingFile::Foot& foot : file.feet) {
      const int frame = model.findFrame(foot.frame);
      if (frame < 0) continue;
      const Sole sole = Sole::make(frame, foot.frame, foot.length, foot.width, foot.offset, "");
      const Pose pose = sole.pose(model, data);
      for (const int c : {0, 1, 3, 2}) {  // around the rectangle, as the page draws it
        out << (first ? "" : ",");
        first = false;
        j.vector3(sole.corner(pose, c));
      }
    }
  }
  out << "]},";

  // The person: positions turned into the robot's world; bones from the file's hierarchy, or
  // the MVN tree when the segments are MVN's.
  std::vector<int> parents = motion.segmentParents;
  if (parents.empty()) {
    parents.assign(motion.segments.size(), -1);
    const auto& names = mvnSegmentNames();
    const auto& mvnParents = mvnSegmentParents();
    for (std::size_t i = 0; i < motion.segments.size(); ++i)
      for (std::size_t m = 0; m < names.size(); ++m)
        if (motion.segments[i] == names[m] && mvnParents[m] >= 0) {
          const int p = motion.findSegment(names[mvnParents[m]]);
          parents[i] = p;
        }
  }
  bool positions = false;
  for (const HumanFrame& f : motion.frames)
    for (const Vector3& p : f.positions) positions = positions || p.squaredNorm() > 0;
  key("human");
  out << '{';
  key("segments");
  out << '[';
  for (std::size_t i = 0; i < motion.segments.size(); ++i) {
    if (i) out << ',';
    j.string(motion.segments[i]);
  }
  out << "],";
  key("parents");
  out << '[';
  for (std::size_t i = 0; i < parents.size(); ++i) out << (i ? "," : "") << parents[i];
  out << "],";
  key("R");
  out << '[';
  for (int i = 0; i < 9; ++i) {
    if (i) out << ',';
    j.number(map.robotWorld_R_humanWorld(i / 3, i % 3), "%.9g");
  }
  out << "]},";
  key("input");
  out << '{';
  key("file");
  j.string(motion.source);
  out << ',';
  key("format");
  j.string(motion.format);
  out << ',';
  key("rate");
  j.number(motion.frameRate, "%.6g");
  out << ',';
  key("errorMap");
  j.string(errorMap);
  out << "},";
  key("time");
  j.numbers(r.time, "%.4f");
  out << ',';
  key("base");
  j.numbers(r.base, nullptr);
  out << ',';
  key("joints");
  j.numbers(r.joints, nullptr);
  out << ',';
  key("errors");
  j.numbers(r.errors, "%.2f");
  out << ',';
  key("marks");
  out << '{';
  for (std::size_t m = 0; m < r.marks.size(); ++m) {
    if (m) out << ',';
    key(r.marks[m].first.c_str());
    out << '[';
    for (std::size_t i = 0; i < r.marks[m].second.size(); ++i)
      out << (i ? "," : "") << r.marks[m].second[i];
    out << ']';
  }
  out << "},";
  key("humanPositions");
  out << '[';
  if (positions) {
    bool first = true;
    for (const HumanFrame& f : motion.frames)
      for (const Vector3& p : f.positions)
        for (int k = 0; k < 3; ++k) {
          if (!first) out << ',';
          first = false;
          j.number(p[k], "%.3f");
        }
  }
  out << "],";
  key("contacts");
  out << '[';
  for (std::size_t v = 0; v < contacts.size(); ++v) {
    out << (v ? "," : "") << '[';
    for (std::size_t i = 0; i < contacts[v].size(); ++i)
      out << (i ? "," : "") << '[' << contacts[v][i].first << ',' << contacts[v][i].second << ']';
    out << ']';
  }
  out << "],";
  key("stepMicros");
  j.numbers(stepMicros, "%.2f");
  out << ',';
  key("summary");
  out << '{';
  key("frames");
  out << s.frames << ',';
  key("links");
  out << '[';
  for (std::size_t i = 0; i < s.links.size(); ++i) {
    out << (i ? "," : "") << '{';
    key("robot");
    j.string(s.links[i].robot);
    out << ',';
    key("human");
    j.string(s.links[i].human);
    out << ',';
    key("mean");
    j.string(s.links[i].mean);
    out << ',';
    key("max");
    j.string(s.links[i].max);
    out << '}';
  }
  out << "],";
  key("meanOverLinks");
  j.string(s.meanOverLinks);
  out << ',';
  key("contacts");
  out << s.contacts << ',';
  key("top");
  out << '[';
  for (std::size_t i = 0; i < s.top.size(); ++i) {
    out << (i ? "," : "") << '[';
    j.string(s.top[i].first);
    out << ',' << s.top[i].second << ']';
  }
  out << "],";
  key("median");
  j.string(s.median);
  out << ',';
  key("p99");
  j.string(s.p99);
  out << ',';
  key("max");
  j.string(s.max);
  out << ',';
  key("steps");
  out << s.steps << ',';
  key("notOk");
  out << s.notOk << "}}";
}

}  // namespace detail

/// Writes the page: the template with its style, script and data filled in.
inline void writeReport(std::ostream& out, const Model& model, const MappingFile& file,
                        const LinkMap& map, const Motion& motion, const std::string& urdf,
                        const std::string& errorMap, const Recording& recording,
                        const SummaryText& summary,
                        const std::vector<std::vector<std::pair<long, long>>>& contacts,
                        const std::vector<double>& stepMicros) {
  const std::string html = assets::html;
  auto emit = [&](std::size_t from, std::size_t to) { out.write(html.data() + from, to - from); };
  std::size_t at = 0;
  for (;;) {
    const std::size_t mark = html.find("/*@", at);
    if (mark == std::string::npos) break;
    const std::size_t end = html.find("@*/", mark);
    emit(at, mark);
    const std::string name = html.substr(mark + 3, end - mark - 3);
    if (name == "CSS")
      out << assets::css;
    else if (name == "JS")
      out << assets::js;
    else if (name == "DATA")
      detail::writeData(out, model, file, map, motion, urdf, errorMap, recording, summary, contacts,
                        stepMicros);
    at = end + 3;
  }
  emit(at, html.size());
}

}  // namespace retarget::report
