// The `retarget` command: retargeting from files.
//   retarget run --robot R.{urdf,xml} --map M.yaml --motion FILE.{mvnx,bvh} --out joints.csv
//                [--error-map skewvee|log|quaternion] [--rate HZ] [--report report.html]
//                [--contacts] [--balance] [--base-position] [--smooth SECONDS]
//                [--max-jump RAD] [--converge] [--metrics quality.json] [--no-jump-recovery]
//                [--no-foot-levelling] [--no-limb-order] [--no-pivot]
//   retarget info R.{urdf,xml} [--fixed]
//   retarget demo [--out FILE.csv] [--report report.html]
//   retarget stream ..., retarget replay ...: the live commands (live.hpp)
// Exit code 0 on success; 1 with a one-line reason on bad input (no partial output left).

#include <retarget/init_map/mapping_draft.hpp>
#include <retarget/io/bvh.hpp>
#include <retarget/io/joint_csv.hpp>
#include <retarget/io/mapping.hpp>
#include <retarget/io/mvnx.hpp>
#include <retarget/io/mvnx_writer.hpp>
#include <retarget/kinematics/limbs.hpp>
#include <retarget/model/load_robot.hpp>
#include <retarget/offline/retarget_motion.hpp>
#include <retarget/retarget.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "command_common.hpp"
#include "live.hpp"
#include "quality_output.hpp"
#include "report.hpp"

using namespace retarget;
using namespace retarget::tools;

namespace {

struct RunOptions {
  std::string robot, map, motion, out, report, metrics, errorMap = "log";
  double rate = 0.0;  // 0: one step per input frame
  OfflineOptions offline;
};

/// Runs the retargeter over the motion, writing CSV rows to `csv` and keeping every frame's
/// outputs in `recording` (for the report).
template <class ErrorMap>
RetargetingSummary retargetToCsv(const Model& model, const MappingFile& file, const LinkMap& map,
                                 const Motion& motion, double rate, std::ostream& csv,
                                 bool progress, report::Recording& recording,
                                 MotionQuality& quality, const OfflineOptions& offline) {
  JointCsvWriter writer(csv, model);
  Eigen::VectorXd written(model.variableCount());
  const std::size_t total = motion.frames.size();
  std::size_t done = 0;
  int lastPercent = -1;
  auto summary = retargetMotion<ErrorMap>(
      model, file, map, motion, rate,
      [&](const HumanFrame& frame, const Pose& base, const Eigen::VectorXd& s,
          const Eigen::VectorXd& errors, const FrameEvents& events) {
        // What the file holds (clamped joints, the base from its quaternion), for the report
        // and the quality figures alike.
        for (int v = 0; v < s.size(); ++v) {
          const JointLimits& l = model.variable(v).limits;
          written[v] = std::min(std::max(s[v], l.lower), l.upper);
        }
        const Quaternion q = JointCsvWriter::baseQuaternion(base.R);
        writer.write(frame.time, base, written);
        quality.add(frame.time, Pose{q.normalized().toRotationMatrix(), base.p}, written, frame,
                    events.recovered);
        recording.time.push_back(frame.time);
        if (model.floatingBase())
          recording.base.insert(recording.base.end(),
                                {base.p.x(), base.p.y(), base.p.z(), q.w(), q.x(), q.y(), q.z()});
        recording.joints.insert(recording.joints.end(), written.begin(), written.end());
        for (int i = 0; i < errors.size(); ++i) recording.errors.push_back(errors[i] * kDeg);
        ++done;
        const int percent = int(100 * done / total);
        if (progress && percent != lastPercent && percent % 2 == 0) {
          std::fprintf(stderr, "\r  [%-50s] %3d%%", std::string(percent / 2, '#').c_str(), percent);
          lastPercent = percent;
        }
      },
      offline);
  if (progress) std::fprintf(stderr, "\n");
  return summary;
}

int run(const RunOptions& options) {
  for (const auto& [flag, value] : {std::pair{"--robot", options.robot},
                                    {"--map", options.map},
                                    {"--motion", options.motion},
                                    {"--out", options.out}})
    if (value.empty()) throw Error(std::string("missing ") + flag);
  const MappingFile file = loadMapping(options.map);
  RunOptions o = options;  // the mapping file's offline defaults, then the flags on top
  o.offline.contacts = o.offline.contacts || file.offline.contacts;
  o.offline.balance = o.offline.balance || file.offline.balance;
  o.offline.basePosition = o.offline.basePosition || file.offline.basePosition;
  if (!(o.offline.smooth > 0)) o.offline.smooth = file.offline.smooth;
  if (std::isfinite(o.offline.maxJump) && !(o.offline.smooth > 0))
    throw Error("--max-jump is the smoothing filter's spike rejection: give --smooth too");
  const Model model = loadRobot(o.robot, file.floatingBase ? Base::Floating : Base::Fixed);
  const Motion motion = loadMotion(o.motion, file);
  CalibrationPosture posture;
  std::vector<std::string> warnings;
  const LinkMap map = resolveMapping(file, model, motion, &posture, &warnings);
  for (const std::string& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  if (o.errorMap != "log" && o.errorMap != "skewvee" && o.errorMap != "quaternion")
    throw Error("--error-map: expected skewvee, log or quaternion, got '" + o.errorMap + "'");
  RetargetingSummary summary;
  report::Recording recording;
  std::vector<SoleRectangle> soles;
  for (const MappingFile::Foot& foot : file.feet)
    soles.push_back({model.frameIndex(foot.frame), foot.length, foot.width, foot.offset});
  MotionQuality quality(
      model, QualitySetup::from(model, map, soles, enforcedVelocityLimits(model, file).limits()));
  writeAtomically(o.out, [&](std::ostream& csv) {
    // Carriage-return updates only on a terminal: redirected to a file they are noise.
    const bool progress = motion.frames.size() > 1000 && isatty(fileno(stderr));
    if (o.errorMap == "log")
      summary = retargetToCsv<LogMap>(model, file, map, motion, o.rate, csv, progress, recording,
                                      quality, o.offline);
    else if (o.errorMap == "skewvee")
      summary = retargetToCsv<SkewVee>(model, file, map, motion, o.rate, csv, progress, recording,
                                       quality, o.offline);
    else
      summary = retargetToCsv<QuaternionError>(model, file, map, motion, o.rate, csv, progress,
                                               recording, quality, o.offline);
  });
  const report::SummaryText text = summaryText(model, map, summary);
  printSummary(model, motion, text, o.errorMap);
  if (summary.feet)
    std::printf(
        "  feet (contacts %s, balance %s): CoM over the stance soles on %.1f%% of %ld "
        "frames; stance-foot slip %.1f mm at most per stance phase; deepest sole corner "
        "%.1f mm below the ground\n",
        o.offline.contacts ? "on" : "off", o.offline.balance ? "on" : "off",
        summary.supportedFrames ? 100.0 * summary.comInside / summary.supportedFrames : 0.0,
        summary.supportedFrames, 1000 * summary.worstSlip, 1000 * summary.worstPenetration);
  if (o.offline.balance && summary.feet)
    std::printf(
        "  weight shifts: %ld lift-offs waited for the CoM to be over the other foot (longest "
        "%.2f s), %ld lifted before it was; %ld steps to turn a foot, %ld pivots on one; %ld "
        "flights of the person bridged on the foot they land on; %ld touchdowns waited for "
        "the foot to part from the other, %ld steps to part crossed feet\n",
        summary.delayedLiftOffs, summary.longestHold, summary.forcedLiftOffs, summary.turnSteps,
        summary.pivots, summary.bridgedFlights, summary.delayedTouchdowns, summary.partingSteps);
  if (o.offline.basePosition)
    std::printf("  base: follows the pelvis, scaled by the leg-length ratio %.3f\n",
                summary.baseScale);
  if (o.offline.converge)
    std::printf(
        "  converge: every frame solved to convergence, %.1f iterations per frame on average, "
        "%ld frames stopped at the cap of %d\n",
        summary.frames > 1 ? double(summary.settleIterations) / double(summary.frames - 1) : 0.0,
        summary.unsettled, RetargeterOptions{}.settleIterations);
  std::printf("  joint velocity limits: exceeded between %ld of %ld frames%s%s\n",
              summary.velocityExceeded, summary.frames > 0 ? summary.frames - 1 : 0,
              summary.velocityExceeded > 0 && o.offline.converge
                  ? " (--converge: the closest fit, not what the robot can follow in time)"
                  : "",
              summary.recoveredFrames.empty() ? "" : " (the recovered jumps not counted)");
  if (!summary.jumpFrames.empty()) {
    std::printf(
        "  jumps: %zu frames where a segment turned more than %.0f deg (the base's %.0f deg) "
        "since the frame before; solved afresh on %zu",
        summary.jumpFrames.size(), o.offline.jumpAngle * kDeg, o.offline.baseJumpAngle * kDeg,
        summary.recoveredFrames.size());
    for (std::size_t i = 0; i < std::min<std::size_t>(summary.recoveredFrames.size(), 10); ++i)
      std::printf("%s %ld", i == 0 ? " (frames" : ",", summary.recoveredFrames[i]);
    std::printf("%s\n", summary.recoveredFrames.empty()       ? ""
                        : summary.recoveredFrames.size() > 10 ? ", ...)"
                                                              : ")");
  }
  std::string levelling;
  for (std::size_t i = 0; i < summary.footLevelling.size() && i < file.feet.size(); ++i)
    if (summary.footLevelling[i] > 0) {
      char part[96];
      std::snprintf(part, sizeof part, "%s %s %.1f deg over %ld frames",
                    levelling.empty() ? "" : ",", file.feet[i].side.c_str(),
                    summary.footLevelling[i] * kDeg, summary.footLevellingFrames[i]);
      levelling += part;
    }
  if (!levelling.empty())
    std::printf("  feet levelled where the person stands:%s of weight\n", levelling.c_str());
  for (std::size_t i = 0; i < summary.footOffLevel.size() && i < file.feet.size(); ++i)
    if (summary.footOffLevel[i] > kMaxLevelling)
      std::printf(
          "  %s foot left as calibrated: over its %ld frames of weight the person's foot is "
          "%.1f deg off level on average (levelling turns at most %.0f deg: that is no foot "
          "standing flat)\n",
          file.feet[i].side.c_str(), summary.footLevellingFrames[i], summary.footOffLevel[i] * kDeg,
          kMaxLevelling * kDeg);
  for (std::size_t i = 0; i < summary.soleFreeAxes.size() && i < file.feet.size(); ++i)
    if (summary.soleFreeAxes[i] != SoleFreeAxis::None && (o.offline.contacts || o.offline.balance))
      std::printf(
          "  %s sole: the ankle does not %s it; it rests on an edge while the other foot "
          "is down, flat when it bears the weight alone\n",
          file.feet[i].side.c_str(),
          summary.soleFreeAxes[i] == SoleFreeAxis::Roll ? "roll" : "pitch");
  if (o.offline.smooth > 0)
    std::printf("  smoothing: minimum jerk over %.3f s; %ld joint references spike-limited\n",
                o.offline.smooth, summary.spikes);
  printCalibration(model, posture);
  tools::printQuality(quality);
  std::printf("  wrote %s\n", o.out.c_str());
  if (!o.metrics.empty()) {
    writeAtomically(o.metrics, [&](std::ostream& json) { tools::writeQualityJson(json, quality); });
    std::printf("  wrote %s\n", o.metrics.c_str());
  }
  if (!o.report.empty()) {
    recording.marks = tools::timelineMarks(quality, summary.recoveredFrames, summary.bridgedFrames,
                                           o.offline.contacts || o.offline.balance);
    try {
      writeAtomically(o.report, [&](std::ostream& page) {
        report::writeReport(page, model, file, map, motion, o.robot, o.errorMap, recording, text,
                            limitRuns(model, recording), summary.stepMicros);
      });
    } catch (...) {  // no half-finished run: the CSV goes too
      std::error_code ignored;
      std::filesystem::remove(o.out, ignored);
      throw;
    }
    std::printf("  wrote %s\n", o.report.c_str());
  }
  return 0;
}

Model loadForInfo(const std::string& path, bool fixed) {
  // A URDF does not say whether its root floats (floating unless --fixed); an MJCF file does.
  return fixed                                    ? loadRobot(path, Base::Fixed)
         : robotFormat(path) == RobotFormat::Mjcf ? loadMjcf(path)
                                                  : loadUrdf(path, Base::Floating);
}

int info(const std::string& urdf, bool fixed) {
  const Model model = loadForInfo(urdf, fixed);
  std::printf("robot '%s' (%s): %d links, %d independent joints, nv = %d, %s base, mass %.3f kg\n",
              model.name().c_str(), urdf.c_str(), model.frameCount(), model.variableCount(),
              model.nv(), model.floatingBase() ? "floating" : "fixed", model.totalMass());
  // The zero posture, in the base frame: what a mapping's calibration joints start from.
  Data data(model);
  forwardKinematics(model, data, Pose::identity(), Eigen::VectorXd::Zero(model.variableCount()));
  updateFramePlacements(model, data);
  const Limbs limbs = findLimbs(model);
  std::printf(
      "joints (independent coordinates; mimic joints follow them; axis in the base frame "
      "at zero; the limb, from the tree and where its ends sit at zero):\n");
  std::printf("  %-28s %-10s %9s %9s %9s %9s  %-20s %s\n", "name", "type", "lower", "upper",
              "velocity", "effort", "axis", "limb");
  for (const Variable& v : model.variables()) {
    const Vector3& a = data.axis[v.body];
    std::printf("  %-28s %-10s %9.4f %9.4f %9.4f %9.4f  %+.3f %+.3f %+.3f  %s\n", v.name.c_str(),
                toString(v.type), v.limits.lower, v.limits.upper, v.limits.velocity,
                v.limits.effort, a.x(), a.y(), a.z(), toString(limbs.ofBody[std::size_t(v.body)]));
  }
  std::printf("links (mass kg; moved by joint; position in the base frame at zero, m):\n");
  for (int i = 0; i < model.frameCount(); ++i) {
    const Frame& f = model.frame(i);
    const Vector3& p = data.oMf[i].p;
    std::printf("  %-32s %8.3f  %-28s %+.3f %+.3f %+.3f\n", f.name.c_str(), f.inertial.mass,
                f.body == 0 ? "(base)" : model.body(f.body).joint.c_str(), p.x(), p.y(), p.z());
  }
  // Rigid bodies: links merged through fixed joints. Two mapped links on one are an error.
  std::printf("rigid bodies of several links (a mapping maps one link per body):\n");
  for (int b = 0; b < model.bodyCount(); ++b) {
    std::string names;
    int count = 0;
    for (const Frame& f : model.frames())
      if (f.body == b && count++ < 8) names += (count > 1 ? ", " : "") + f.name;
    if (count > 8) names += ", and " + std::to_string(count - 8) + " more";
    if (count > 1) std::printf("  %s: %s\n", model.body(b).name.c_str(), names.c_str());
  }
  // Sole candidates: the frames of each leg's lowest body, lowest first, with their tilt at zero.
  std::printf(
      "sole candidates (frames on each leg's lowest body, lowest first; tilt of their z "
      "from vertical at zero):\n");
  for (const Limb leg : {Limb::LeftLeg, Limb::RightLeg}) {
    int end = -1;
    for (int b = 1; b < model.bodyCount(); ++b)
      if (limbs.ofBody[std::size_t(b)] == leg &&
          (end < 0 || data.oMb[std::size_t(b)].p.z() <= data.oMb[std::size_t(end)].p.z()))
        end = b;
    if (end < 0) continue;
    std::vector<int> frames;
    for (int f = 0; f < model.frameCount(); ++f)
      if (model.frame(f).body == end) frames.push_back(f);
    std::sort(frames.begin(), frames.end(), [&](int a, int b) {
      return data.oMf[std::size_t(a)].p.z() < data.oMf[std::size_t(b)].p.z();
    });
    for (std::size_t k = 0; k < frames.size() && k < 6; ++k) {
      const int f = frames[k];
      const Pose& o = data.oMf[std::size_t(f)];
      const double tilt = std::acos(std::clamp(o.R(2, 2), -1.0, 1.0)) * 180.0 / kPi;
      std::printf("  %-9s %-32s z %+.3f m, tilt %5.1f deg\n", toString(leg),
                  model.frame(f).name.c_str(), o.p.z(), tilt);
    }
    if (frames.size() > 6) std::printf("  %-9s and %zu more\n", toString(leg), frames.size() - 6);
  }
  return 0;
}

int initMap(const std::string& robotPath, bool fixed, const std::string& out) {
  const auto start = std::chrono::steady_clock::now();
  const Model model = loadForInfo(robotPath, fixed);
  const MappingDraft draft = draftMapping(model);
  std::ostringstream text;
  writeMappingDraft(text, model, draft);
  // The draft must run: read it back and resolve it against the robot and a person in the
  // poses it lists, as `retarget run` will.
  const MappingFile file = parseMapping(text.str(), out.empty() ? "<init-map>" : out);
  ProceduralHumanMotion person;
  std::vector<std::string> warnings;
  resolveMapping(file, model, person.record(0.1, 60.0), nullptr, &warnings);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (out.empty()) {
    std::fputs(text.str().c_str(), stdout);
  } else {
    writeAtomically(out, [&](std::ostream& f) { f << text.str(); });
    std::printf("wrote %s: %zu links%s, feet %s, in %.2f s\n", out.c_str(),
                draft.links.size() + (draft.base ? 1 : 0), draft.base ? " with the base" : "",
                draft.feet.empty() ? "none" : "found", seconds);
  }
  for (const std::string& c : draft.checks) std::fprintf(stderr, "check: %s\n", c.c_str());
  for (const std::string& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  return 0;
}

int demo(const std::string& out, const std::string& reportPath) {
  // The shipped humanoid, its shipped mapping, a procedural person written as MVNX.
  const std::filesystem::path root = RETARGET_SOURCE_DIR;
  ProceduralHumanMotion person;
  const std::filesystem::path mvnx = std::filesystem::temp_directory_path() / "retarget_demo.mvnx";
  {
    std::ofstream f(mvnx);
    writeMvnx(f, person.record(8.0, 120.0));
  }
  RunOptions o;
  o.robot = (root / "models/retarget_humanoid.urdf").string();
  o.map = (root / "configs/retarget_humanoid.yaml").string();
  o.motion = mvnx.string();
  o.out = out;
  o.report = reportPath;
  return run(o);
}

void usage() {
  std::fprintf(
      stderr,
      "usage:\n"
      "  retarget run --robot R.{urdf,xml} --map M.yaml --motion FILE.{mvnx,bvh} --out joints.csv\n"
      "               [--error-map skewvee|log|quaternion] [--rate HZ] [--report page.html]\n"
      "               [--contacts] [--balance] [--base-position] [--smooth SECONDS]\n"
      "               [--max-jump RAD] [--converge] [--metrics quality.json]\n"
      "               [--no-jump-recovery] [--no-foot-levelling] [--no-limb-order]\n"
      "               [--no-pivot]\n"
      "  retarget info R.{urdf,xml} [--fixed]\n"
      "  retarget init-map R.{urdf,xml} [--fixed] [--out mapping.yaml]\n"
      "  retarget demo [--out joints.csv] [--report page.html]\n"
      "  retarget stream --robot R --map M [--listen [ADDR:]PORT] [--out joints.csv]\n"
      "                  [--report page.html] [--send HOST:PORT] [--rate HZ]\n"
      "                  [--calibrate-after SECONDS | --calibration FILE] [--calibrate-as POSE]\n"
      "                  [--duration S] [--idle-exit S] [--character ID] [--base-position]\n"
      "                  [--position-unit m|cm]\n"
      "  retarget replay FILE.{mvnx,bvh} --to HOST:PORT [--speed X] [--loop] [--character ID]\n"
      "                  [--no-angular] [--max-datagram BYTES] [--save-sent FILE.mvnx]\n");
}

}  // namespace

int main(int argc, char** argv) {
  try {
    if (argc < 2) {
      usage();
      return 1;
    }
    const std::string command = argv[1];
    std::vector<std::string> args(argv + 2, argv + argc);
    auto value = [&](std::size_t& i) {
      if (i + 1 >= args.size()) throw Error(args[i] + " needs a value");
      return args[++i];
    };
    if (command == "run") {
      RunOptions o;
      for (std::size_t i = 0; i < args.size(); ++i) {
        if (args[i] == "--robot")
          o.robot = value(i);
        else if (args[i] == "--map")
          o.map = value(i);
        else if (args[i] == "--motion")
          o.motion = value(i);
        else if (args[i] == "--out")
          o.out = value(i);
        else if (args[i] == "--error-map")
          o.errorMap = value(i);
        else if (args[i] == "--report")
          o.report = value(i);
        else if (args[i] == "--metrics")
          o.metrics = value(i);
        else if (args[i] == "--contacts")
          o.offline.contacts = true;
        else if (args[i] == "--balance")
          o.offline.balance = true;
        else if (args[i] == "--converge")
          o.offline.converge = true;
        else if (args[i] == "--no-jump-recovery")
          o.offline.recoverJumps = false;
        else if (args[i] == "--no-foot-levelling")
          o.offline.levelFeet = false;
        else if (args[i] == "--no-limb-order")
          o.offline.limbOrder = false;
        else if (args[i] == "--no-pivot")
          o.offline.pivots = false;
        else if (args[i] == "--base-position")
          o.offline.basePosition = true;
        else if (args[i] == "--smooth" || args[i] == "--max-jump") {
          const std::string flag = args[i], v = value(i);
          char* end = nullptr;
          const double x = std::strtod(v.c_str(), &end);
          if (end == v.c_str() || *end != '\0' || !(x > 0) || !std::isfinite(x))
            throw Error(flag + ": expected a positive number, got '" + v + "'");
          (flag == "--smooth" ? o.offline.smooth : o.offline.maxJump) = x;
        } else if (args[i] == "--rate") {
          const std::string v = value(i);
          o.rate = std::atof(v.c_str());
          if (!(o.rate > 0)) throw Error("--rate: expected a positive rate in Hz, got '" + v + "'");
        } else
          throw Error("run: unknown option '" + args[i] + "'");
      }
      return run(o);
    }
    if (command == "info") {
      if (args.empty()) throw Error("info: give a URDF file");
      return info(args[0], args.size() > 1 && args[1] == "--fixed");
    }
    if (command == "init-map") {
      std::string robot, out;
      bool fixed = false;
      for (std::size_t i = 0; i < args.size(); ++i)
        if (args[i] == "--out")
          out = value(i);
        else if (args[i] == "--fixed")
          fixed = true;
        else if (robot.empty() && args[i].rfind("--", 0) != 0)
          robot = args[i];
        else
          throw Error("init-map: unknown option '" + args[i] + "'");
      if (robot.empty()) throw Error("init-map: give a robot file (URDF or MJCF)");
      return initMap(robot, fixed, out);
    }
    if (command == "stream") return streamCommand(args);
    if (command == "replay") return replayCommand(args);
    if (command == "demo") {
      std::string out = "retarget_demo.csv", page;
      for (std::size_t i = 0; i < args.size(); ++i)
        if (args[i] == "--out")
          out = value(i);
        else if (args[i] == "--report")
          page = value(i);
        else
          throw Error("demo: unknown option '" + args[i] + "'");
      return demo(out, page);
    }
    usage();
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "retarget: %s\n", e.what());
    return 1;
  }
}
