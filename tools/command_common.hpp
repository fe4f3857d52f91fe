#pragma once
// What the `retarget` commands share: reading a motion for a mapping, the summary's figures as
// printed and as the report shows them, writing a file atomically.

#include <retarget/io/bvh.hpp>
#include <retarget/io/mapping.hpp>
#include <retarget/io/mvnx.hpp>
#include <retarget/offline/options.hpp>
#include <retarget/retargeting/calibration_posture.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "report.hpp"

namespace retarget::tools {

inline constexpr double kDeg = 180.0 / kPi;

/// The motion, its segments named by the mapping's skeleton profile when it has one (which
/// names the file's own joints: the BVH reader's renaming is then off).
inline Motion loadMotion(const std::string& path, const MappingFile& file) {
  const std::string ext = std::filesystem::path(path).extension().string();
  Motion motion;
  if (ext == ".mvnx" || ext == ".MVNX") {
    motion = readMvnx(path);
  } else if (ext == ".bvh" || ext == ".BVH") {
    BvhOptions options;
    options.canonicalNames = file.skeleton.empty();
    motion = readBvh(path, options);
  } else {
    throw Error(path + ": unknown motion format (expected .mvnx or .bvh)");
  }
  applySkeletonProfile(motion, file);
  return motion;
}

/// The summary's figures, formatted once: printed by the command and shown by the report.
inline report::SummaryText summaryText(const Model& model, const LinkMap& map,
                                       const RetargetingSummary& s) {
  report::SummaryText t;
  t.frames = s.frames;
  double mean = 0;
  for (std::size_t i = 0; i < map.links.size(); ++i) {
    const double m = s.meanError(int(i)) * kDeg;
    mean += m / double(map.links.size());
    t.links.push_back({map.links[i].robotLink, map.segments[map.links[i].segment],
                       report::fixed(m, 3), report::fixed(s.errorMax[i] * kDeg, 3)});
  }
  t.meanOverLinks = report::fixed(mean, 3);
  std::vector<std::pair<long, std::string>> top;
  for (int v = 0; v < model.variableCount(); ++v) {
    t.contacts += s.limitContacts[v];
    if (s.limitContacts[v] > 0) top.push_back({s.limitContacts[v], model.variable(v).name});
  }
  std::sort(top.rbegin(), top.rend());
  for (std::size_t i = 0; i < std::min<std::size_t>(top.size(), 5); ++i)
    t.top.push_back({top[i].second, top[i].first});
  std::vector<double> times = s.stepMicros;
  std::sort(times.begin(), times.end());
  t.steps = times.size();
  if (!times.empty()) {
    t.median = report::fixed(times[times.size() / 2], 1);
    t.p99 = report::fixed(times[std::min(times.size() - 1, times.size() * 99 / 100)], 1);
    t.max = report::fixed(times.back(), 1);
  }
  t.notOk = s.notOk;
  return t;
}

inline void printSummary(const Model& model, const Motion& motion, const report::SummaryText& t,
                         const std::string& errorMap) {
  std::printf("retargeted %ld frames of %s (%s) onto '%s' (%d joints, %s base), error map %s\n",
              t.frames, motion.source.c_str(), motion.format.c_str(), model.name().c_str(),
              model.variableCount(), model.floatingBase() ? "floating" : "fixed", errorMap.c_str());
  std::printf("  %-22s %-22s %10s %10s\n", "robot link", "human segment", "mean deg", "max deg");
  for (const auto& l : t.links)
    std::printf("  %-22s %-22s %10s %10s\n", l.robot.c_str(), l.human.c_str(), l.mean.c_str(),
                l.max.c_str());
  std::printf("  mean over links: %s deg\n", t.meanOverLinks.c_str());
  std::printf("  joint-limit contacts: %ld joint-frames", t.contacts);
  for (std::size_t i = 0; i < t.top.size(); ++i)
    std::printf("%s %s (%ld)", i == 0 ? ":" : ",", t.top[i].first.c_str(), t.top[i].second);
  std::printf("\n");
  if (t.steps > 0)
    std::printf(
        "  step time: median %s us, p99 %s us, max %s us over %zu steps; %ld steps not ok\n",
        t.median.c_str(), t.p99.c_str(), t.max.c_str(), t.steps, t.notOk);
}

/// Frames on a limit per joint, as runs [first, last] (the same test as the summary's count).
inline std::vector<std::vector<std::pair<long, long>>> limitRuns(const Model& model,
                                                                 const report::Recording& r) {
  const int n = model.variableCount();
  std::vector<std::vector<std::pair<long, long>>> runs(n);
  const long frames = long(r.time.size());
  for (int v = 0; v < n; ++v) {
    const JointLimits& l = model.variable(v).limits;
    for (long k = 0; k < frames; ++k) {
      const double s = r.joints[std::size_t(k) * n + v];
      if (!l.touches(s)) continue;
      if (!runs[v].empty() && runs[v].back().second == k - 1)
        runs[v].back().second = k;
      else
        runs[v].push_back({k, k});
    }
  }
  return runs;
}

/// Writes `path` through a temporary beside it, renamed at the end: no partial file on failure.
template <class Write>
inline void writeAtomically(const std::string& path, Write&& write) {
  const std::string temporary = path + ".partial";
  try {
    std::ofstream out(temporary, std::ios::binary);
    if (!out) throw Error(path + ": cannot write");
    write(out);
    out.close();
    if (!out) throw Error(path + ": write failed");
    std::filesystem::rename(temporary, path);
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(temporary, ignored);
    throw;
  }
}

/// The calibration posture's departures from the mapping's listed joints.
inline void printCalibration(const Model& model, const CalibrationPosture& p) {
  if (!p.solved) return;
  std::printf(
      "  calibration: posture solved from the person's frame (limb directions %.1f deg "
      "off at the listed joints, %.1f deg solved)",
      p.worstBefore * kDeg, p.worstAfter * kDeg);
  int shown = 0;
  for (int v = 0; v < model.variableCount(); ++v)
    if (std::abs(p.joints[v] - p.listed[v]) > 0.01)
      std::printf("%s %s %+.2f rad", shown++ == 0 ? ":" : ",", model.variable(v).name.c_str(),
                  p.joints[v] - p.listed[v]);
  std::printf("\n");
}

}  // namespace retarget::tools
