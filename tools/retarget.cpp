// The `retarget` command: retargeting from files.
//   retarget run --robot R.urdf --map M.yaml --motion FILE.{mvnx,bvh} --out joints.csv
//                [--error-map skewvee|log|quaternion] [--rate HZ]
//   retarget info R.urdf [--fixed]
//   retarget demo [--out FILE.csv]
// Exit code 0 on success; 1 with a one-line reason on bad input (no partial output left).

#include <retarget/io/bvh.hpp>
#include <retarget/io/mapping.hpp>
#include <retarget/io/mvnx.hpp>
#include <retarget/io/mvnx_writer.hpp>
#include <retarget/model/urdf.hpp>
#include <retarget/retarget.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <vector>

using namespace retarget;

namespace {

constexpr double kDeg = 180.0 / kPi;

struct RunOptions {
  std::string robot, map, motion, out, errorMap = "log";
  double rate = 0.0;  // 0: one step per input frame
};

Motion loadMotion(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext == ".mvnx" || ext == ".MVNX") return readMvnx(path);
  if (ext == ".bvh" || ext == ".BVH") return readBvh(path);
  throw Error(path + ": unknown motion format (expected .mvnx or .bvh)");
}

struct Summary {
  std::vector<double> errorSum, errorMax;
  std::vector<long> limitContacts;
  std::vector<double> stepMicros;
  long frames = 0, notOk = 0;
};

/// Runs the retargeter over the motion, writing CSV rows to `csv`.
template <class ErrorMap>
Summary retargetMotion(const Model& model, const MappingFile& file, const LinkMap& map,
                       const Motion& motion, double rate, std::ostream& csv, bool progress) {
  RetargeterOptions options;
  if (file.regularization) options.regularization = *file.regularization;
  Retargeter<ErrorMap, ActiveSet, JointPositionLimits, JointVelocityLimits> rt(model, map, options);
  for (const auto& [joint, o] : file.joints) {
    const int v = model.findVariable(joint);
    if (v < 0)
      throw Error(file.source + ":" + std::to_string(o.line) + ": robot '" + model.name() +
                  "' has no independent joint '" + joint + "'");
    const JointLimits& l = model.variable(v).limits;
    if (o.lower || o.upper)
      rt.template constraint<JointPositionLimits>().setLimits(joint, o.lower.value_or(l.lower),
                                                              o.upper.value_or(l.upper));
    if (o.velocity) rt.template constraint<JointVelocityLimits>().setLimit(joint, *o.velocity);
  }
  rt.initialize(motion.frames.front());

  // Header: time, the base pose when floating, the joints as in the URDF.
  csv << "time";
  if (model.floatingBase()) csv << ",base_x,base_y,base_z,base_qw,base_qx,base_qy,base_qz";
  for (const Variable& v : model.variables()) csv << "," << v.name;
  csv << "\n";
  csv.precision(9);

  Summary sum;
  const int links = rt.linkCount();
  sum.errorSum.assign(links, 0.0);
  sum.errorMax.assign(links, 0.0);
  sum.limitContacts.assign(model.variableCount(), 0);
  HumanFrame between = motion.frames.front();
  const std::size_t total = motion.frames.size();
  int lastPercent = -1;
  for (std::size_t k = 0; k < total; ++k) {
    const HumanFrame& frame = motion.frames[k];
    if (k > 0) {
      const HumanFrame& previous = motion.frames[k - 1];
      const double interval = frame.time - previous.time;
      const int substeps = rate > 0 ? std::max(1, int(std::lround(interval * rate))) : 1;
      for (int j = 1; j <= substeps; ++j) {
        const double a = double(j) / substeps;
        const HumanFrame* target = &frame;
        if (substeps > 1) {
          for (int i = 0; i < frame.segmentCount(); ++i) {
            between.orientations[i] = previous.orientations[i].slerp(a, frame.orientations[i]);
            between.angularVelocities[i] =
                (1 - a) * previous.angularVelocities[i] + a * frame.angularVelocities[i];
            between.positions[i] = (1 - a) * previous.positions[i] + a * frame.positions[i];
          }
          target = &between;
        }
        const auto start = std::chrono::steady_clock::now();
        rt.setTargets(*target);
        const Status status = rt.step(interval / substeps);
        sum.stepMicros.push_back(
            std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start)
                .count());
        sum.notOk += status != Status::Ok;
      }
    }
    const Eigen::VectorXd& error = rt.trackingErrors();
    for (int i = 0; i < links; ++i) {
      sum.errorSum[i] += error[i];
      sum.errorMax[i] = std::max(sum.errorMax[i], error[i]);
    }
    const Eigen::VectorXd& s = rt.jointPositions();
    for (int v = 0; v < model.variableCount(); ++v) {
      const JointLimits& l = model.variable(v).limits;
      const double margin = 1e-9 * (1 + std::abs(s[v]));
      sum.limitContacts[v] += s[v] <= l.lower + margin || s[v] >= l.upper - margin;
    }
    csv << frame.time;
    if (model.floatingBase()) {
      const Pose& b = rt.basePose();
      const Quaternion q(b.R);
      csv << "," << b.p.x() << "," << b.p.y() << "," << b.p.z() << "," << q.w() << "," << q.x()
          << "," << q.y() << "," << q.z();
    }
    for (int v = 0; v < s.size(); ++v) csv << "," << s[v];
    csv << "\n";
    ++sum.frames;
    if (progress) {
      const int percent = int(100 * (k + 1) / total);
      if (percent != lastPercent && percent % 2 == 0) {
        std::fprintf(stderr, "\r  [%-50s] %3d%%", std::string(percent / 2, '#').c_str(), percent);
        lastPercent = percent;
      }
    }
  }
  if (progress) std::fprintf(stderr, "\n");
  return sum;
}

void printSummary(const Model& model, const LinkMap& map, const Motion& motion, const Summary& s,
                  const std::string& errorMap) {
  std::printf("retargeted %ld frames of %s (%s) onto '%s' (%d joints, %s base), error map %s\n",
              s.frames, motion.source.c_str(), motion.format.c_str(), model.name().c_str(),
              model.variableCount(), model.floatingBase() ? "floating" : "fixed", errorMap.c_str());
  std::printf("  %-22s %-22s %10s %10s\n", "robot link", "human segment", "mean deg", "max deg");
  double mean = 0;
  for (std::size_t i = 0; i < map.links.size(); ++i) {
    const double m = s.errorSum[i] / double(s.frames) * kDeg;
    mean += m / double(map.links.size());
    std::printf("  %-22s %-22s %10.3f %10.3f\n", map.links[i].robotLink.c_str(),
                map.segments[map.links[i].segment].c_str(), m, s.errorMax[i] * kDeg);
  }
  std::printf("  mean over links: %.3f deg\n", mean);
  long contacts = 0;
  std::vector<std::pair<long, std::string>> top;
  for (int v = 0; v < model.variableCount(); ++v) {
    contacts += s.limitContacts[v];
    if (s.limitContacts[v] > 0) top.push_back({s.limitContacts[v], model.variable(v).name});
  }
  std::sort(top.rbegin(), top.rend());
  std::printf("  joint-limit contacts: %ld joint-frames", contacts);
  for (std::size_t i = 0; i < std::min<std::size_t>(top.size(), 5); ++i)
    std::printf("%s %s (%ld)", i == 0 ? ":" : ",", top[i].second.c_str(), top[i].first);
  std::printf("\n");
  std::vector<double> t = s.stepMicros;
  std::sort(t.begin(), t.end());
  if (!t.empty())
    std::printf("  step time: median %.1f us, p99 %.1f us over %zu steps; %ld steps not ok\n",
                t[t.size() / 2], t[std::min(t.size() - 1, t.size() * 99 / 100)], t.size(), s.notOk);
}

int run(const RunOptions& o) {
  for (const auto& [flag, value] :
       {std::pair{"--robot", o.robot}, {"--map", o.map}, {"--motion", o.motion}, {"--out", o.out}})
    if (value.empty()) throw Error(std::string("missing ") + flag);
  const MappingFile file = loadMapping(o.map);
  const Model model = loadUrdf(o.robot, file.floatingBase ? Base::Floating : Base::Fixed);
  const Motion motion = loadMotion(o.motion);
  const LinkMap map = resolveMapping(file, model, motion);
  // Write beside the target, then rename: a failure leaves no partial output.
  const std::string temporary = o.out + ".partial";
  Summary summary;
  try {
    std::ofstream csv(temporary);
    if (!csv) throw Error(o.out + ": cannot write");
    const bool progress = motion.frames.size() > 1000;
    if (o.errorMap == "log")
      summary = retargetMotion<LogMap>(model, file, map, motion, o.rate, csv, progress);
    else if (o.errorMap == "skewvee")
      summary = retargetMotion<SkewVee>(model, file, map, motion, o.rate, csv, progress);
    else if (o.errorMap == "quaternion")
      summary = retargetMotion<QuaternionError>(model, file, map, motion, o.rate, csv, progress);
    else
      throw Error("--error-map: expected skewvee, log or quaternion, got '" + o.errorMap + "'");
    csv.close();
    if (!csv) throw Error(o.out + ": write failed");
    std::filesystem::rename(temporary, o.out);
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(temporary, ignored);
    throw;
  }
  printSummary(model, map, motion, summary, o.errorMap);
  std::printf("  wrote %s\n", o.out.c_str());
  return 0;
}

int info(const std::string& urdf, bool fixed) {
  const Model model = loadUrdf(urdf, fixed ? Base::Fixed : Base::Floating);
  std::printf("robot '%s' (%s): %d links, %d independent joints, nv = %d, %s base, mass %.3f kg\n",
              model.name().c_str(), urdf.c_str(), model.frameCount(), model.variableCount(),
              model.nv(), model.floatingBase() ? "floating" : "fixed", model.totalMass());
  std::printf("joints (independent coordinates; mimic joints follow them):\n");
  std::printf("  %-28s %-10s %10s %10s %10s %10s\n", "name", "type", "lower", "upper", "velocity",
              "effort");
  for (const Variable& v : model.variables())
    std::printf("  %-28s %-10s %10.4f %10.4f %10.4f %10.4f\n", v.name.c_str(), toString(v.type),
                v.limits.lower, v.limits.upper, v.limits.velocity, v.limits.effort);
  std::printf("links (mass kg; moved by joint):\n");
  for (const Frame& f : model.frames())
    std::printf("  %-32s %8.3f  %s\n", f.name.c_str(), f.inertial.mass,
                f.body == 0 ? "(base)" : model.body(f.body).joint.c_str());
  return 0;
}

int demo(const std::string& out) {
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
  return run(o);
}

void usage() {
  std::fprintf(
      stderr,
      "usage:\n"
      "  retarget run --robot R.urdf --map M.yaml --motion FILE.{mvnx,bvh} --out joints.csv\n"
      "               [--error-map skewvee|log|quaternion] [--rate HZ]\n"
      "  retarget info R.urdf [--fixed]\n"
      "  retarget demo [--out joints.csv]\n");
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
        else if (args[i] == "--rate") {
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
    if (command == "demo") {
      std::string out = "retarget_demo.csv";
      for (std::size_t i = 0; i < args.size(); ++i)
        if (args[i] == "--out")
          out = value(i);
        else
          throw Error("demo: unknown option '" + args[i] + "'");
      return demo(out);
    }
    usage();
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "retarget: %s\n", e.what());
    return 1;
  }
}
