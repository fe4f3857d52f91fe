#pragma once
// The quality figures of `retarget run` (quality/motion_quality.hpp): the summary's lines and
// the `--metrics FILE.json` file (the clip's figures, then each frame's as columns).

#include <retarget/quality/motion_quality.hpp>

#include <cstdio>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "report.hpp"

namespace retarget::tools {

inline void printQuality(const MotionQuality& q) {
  constexpr double deg = 180.0 / kPi;
  const ClipQuality& c = q.clip();
  if (q.hasSoles())
    std::printf(
        "  ground (from the written postures): CoM over the sole corners on the ground on "
        "%.1f%% of %ld frames (%ld with no corner down, %ld on a point or an edge); skating "
        "%.1f mm (at most %.0f mm/s); stance tilt %.1f deg; penetration %.1f mm; base %.3f to "
        "%.3f m over the lowest corner\n",
        c.frames ? 100.0 * double(c.supported) / double(c.frames) : 0.0, c.frames, c.flight,
        c.pointOrEdge, 1000 * c.skate, 1000 * c.skateSpeed, c.stanceTilt * deg,
        1000 * c.penetration, c.baseHeightMin, c.baseHeightMax);
  std::printf(
      "  crossed where the person's are not: feet on %ld frames, hands on %ld; base tilt "
      "against the pelvis %.1f deg at most (mean %.1f); joint velocity over its limit on %ld "
      "frames, acceleration spikes on %ld\n",
      c.feetCrossed, c.handsCrossed, c.baseTiltMax * deg, c.baseTiltMean * deg, c.velocityExceeded,
      c.accelerationSpikes);
  if (c.discontinuities > 0)
    std::printf("  (%ld recovered jumps of the recording: nothing above is measured across them)\n",
                c.discontinuities);
}

/// The report's timeline marks: the recovered jumps and the person's flights bridged on the
/// landing foot, then the frames of each artefact; those of the ground only when the run held
/// the robot to it (`ground`: contacts or balance), since a floating base that is not is off
/// the ground on every frame.
inline std::vector<std::pair<std::string, std::vector<long>>> timelineMarks(
    const MotionQuality& q, const std::vector<long>& recoveredFrames,
    const std::vector<long>& bridgedFrames, bool ground) {
  constexpr double kTilted = 2.0 * kPi / 180;  // rad: a stance sole tilted further
  constexpr double kSkating = 0.02;            // m/s: a corner down sliding faster
  std::vector<std::pair<std::string, std::vector<long>>> marks;
  marks.push_back({"recovered jump", recoveredFrames});
  marks.push_back({"flight bridged", bridgedFrames});
  const std::vector<FrameQuality>& f = q.frames();
  const auto add = [&](const char* kind, auto test) {
    std::vector<long> frames;
    for (std::size_t k = 0; k < f.size(); ++k)
      if (test(f[k])) frames.push_back(long(k));
    marks.push_back({kind, std::move(frames)});
  };
  if (ground && q.hasSoles()) {
    add("CoM off the soles", [](const FrameQuality& x) { return !x.supported; });
    add("skating", [&](const FrameQuality& x) { return x.skateSpeed > kSkating; });
    add("sole tilted", [&](const FrameQuality& x) { return x.stanceTilt > kTilted; });
  }
  add("feet crossed", [](const FrameQuality& x) { return x.feetCrossed; });
  add("hands crossed", [](const FrameQuality& x) { return x.handsCrossed; });
  add("faster than a limit", [](const FrameQuality& x) { return x.speedRatio > 1.0 + 1e-9; });
  return marks;
}

inline void writeQualityJson(std::ostream& out, const MotionQuality& q) {
  report::detail::Json j(out);
  const ClipQuality& c = q.clip();
  const auto key = [&](const char* k) {
    j.string(k);
    out << ':';
  };
  out << '{';
  key("units");
  out << R"({"length":"m","angle":"rad","speed":"m/s"},)";
  key("clip");
  out << '{';
  const std::pair<const char*, double> figures[] = {
      {"frames", double(c.frames)},
      {"supported", double(c.supported)},
      {"flight", double(c.flight)},
      {"pointOrEdge", double(c.pointOrEdge)},
      {"skate", c.skate},
      {"skateSpeed", c.skateSpeed},
      {"discontinuities", double(c.discontinuities)},
      {"penetration", c.penetration},
      {"stanceTilt", c.stanceTilt},
      {"feetCrossed", double(c.feetCrossed)},
      {"handsCrossed", double(c.handsCrossed)},
      {"baseHeightMin", c.baseHeightMin},
      {"baseHeightMax", c.baseHeightMax},
      {"baseTiltMax", c.baseTiltMax},
      {"baseTiltMean", c.baseTiltMean},
      {"velocityExceeded", double(c.velocityExceeded)},
      {"accelerationSpikes", double(c.accelerationSpikes)}};
  bool first = true;
  for (const auto& [name, value] : figures) {
    if (!first) out << ',';
    first = false;
    key(name);
    j.number(value, nullptr);
  }
  out << "},";
  key("frames");
  out << '{';
  const std::vector<FrameQuality>& f = q.frames();
  const auto column = [&](const char* name, auto get, bool last = false) {
    key(name);
    out << '[';
    for (std::size_t k = 0; k < f.size(); ++k) {
      if (k) out << ',';
      j.number(double(get(f[k])), nullptr);
    }
    out << ']' << (last ? "" : ",");
  };
  column("time", [](const FrameQuality& x) { return x.time; });
  column("cornersDown", [](const FrameQuality& x) { return x.cornersDown; });
  column("supported", [](const FrameQuality& x) { return x.supported; });
  column("penetration", [](const FrameQuality& x) { return x.penetration; });
  column("stanceTilt", [](const FrameQuality& x) { return x.stanceTilt; });
  column("skateSpeed", [](const FrameQuality& x) { return x.skateSpeed; });
  column("feetCrossed", [](const FrameQuality& x) { return x.feetCrossed; });
  column("handsCrossed", [](const FrameQuality& x) { return x.handsCrossed; });
  column("baseHeight", [](const FrameQuality& x) { return x.baseHeight; });
  column("baseTilt", [](const FrameQuality& x) { return x.baseTilt; });
  column("speedRatio", [](const FrameQuality& x) { return x.speedRatio; });
  column("accelerationSpike", [](const FrameQuality& x) { return x.accelerationSpike; });
  column(
      "discontinuity", [](const FrameQuality& x) { return x.discontinuity; }, true);
  out << "}}\n";
}

}  // namespace retarget::tools
