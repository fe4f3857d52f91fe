// `retarget stream` (an MVN stream retargeted live, joint references out) and `retarget replay`
// (a recording sent as an MVN stream). docs/io.md, "Live: the MVN stream", says how to use them.

#include "live.hpp"

#include <retarget/io/joint_csv.hpp>
#include <retarget/io/mvn_stream_writer.hpp>
#include <retarget/io/mvnx_writer.hpp>
#include <retarget/live/joint_datagram.hpp>
#include <retarget/live/mvn_receiver.hpp>
#include <retarget/live/stream_clock.hpp>
#include <retarget/model/load_robot.hpp>
#include <retarget/offline/retargeter_setup.hpp>
#include <retarget/retarget.hpp>
#include <retarget/retargeting/stream_recovery.hpp>

#include <poll.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <optional>
#include <thread>

#include "command_common.hpp"

namespace retarget::tools {
namespace {

using Clock = std::chrono::steady_clock;

volatile std::sig_atomic_t stopRequested = 0;
void onSignal(int) {
  stopRequested = 1;
}

double seconds(Clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

double number(const std::string& flag, const std::string& text, bool zeroAllowed) {
  char* end = nullptr;
  const double x = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || !std::isfinite(x) || x < 0 || (!zeroAllowed && x == 0))
    throw Error(flag + ": expected a " + (zeroAllowed ? "non-negative" : "positive") +
                " number, got '" + text + "'");
  return x;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(p * double(v.size())))];
}

struct StreamOptions {
  std::string listen = std::to_string(kMvnDefaultPort), robot, map, out, report, send;
  std::string calibration, calibrateAs;
  double rate = 0;             // Hz; 0: one step per sample, at the stream's rate
  double calibrateAfter = -1;  // s after the first sample; < 0: on Enter
  double duration = 0;         // s from the first retargeted sample; 0: until Ctrl-C
  double idleExit = 0;         // s of silence, once retargeting, that end the run; 0: never
  int character = -1;
  double positionScale = 1.0;
  bool basePosition = false;
};

/// The mapping's first calibration pose that names a frame (the person stands in it), or the
/// one asked for.
std::string calibrationPoseName(const MappingFile& file, const std::string& asked) {
  if (!asked.empty()) return asked;
  for (const auto& c : file.calibration)
    if (!c.frame.empty()) return c.frame;
  return "npose";
}

/// A frame whose head is not above the pelvis along z is not MVN's Z-up world.
void checkUpAxis(const HumanFrame& f, const std::string& where) {
  const Vector3 up = f.positions[6] - f.positions[0];  // Head − Pelvis
  if (up.norm() > 20.0)
    throw Error(where + ": the head is " + std::to_string(up.norm()) +
                " units from the pelvis: the stream is in centimetres (give --position-unit cm)");
  if (up.norm() > 0.05 && up.z() < 0.5 * up.norm())
    throw Error(where + ": the head is not above the pelvis along z: the stream is not Z-up " +
                "(choose Z-up in MVN's network streamer)");
}

/// The MVN segments of a calibration file, as the stream will carry them.
Motion calibrationFromFile(const std::string& path, const MappingFile& file) {
  const Motion c = loadMotion(path, file);
  const std::vector<int> sources = mvnSegmentSources(c);
  Motion person;
  person.source = path;
  person.format = c.format + ", as MVN's 23 segments";
  person.segments = mvnSegmentNames();
  person.frameRate = c.frameRate;
  for (const auto& [label, f] : c.calibrationFrames) {
    HumanFrame g(kMvnBodySegments);
    toMvnSegments(f, sources, g);
    person.calibrationFrames.emplace_back(label, g);
  }
  HumanFrame first(kMvnBodySegments);
  toMvnSegments(c.frames.front(), sources, first);
  person.frames.push_back(first);
  return person;
}

/// What the datagrams that came say when none gave a sample.
std::string whyNoSample(const MvnReceiver& suit) {
  const MvnReceiverStatistics s = suit.statistics();
  const MvnStreamDecoder& d = suit.decoder();
  const std::string got = std::to_string(s.received) + " datagrams came but no sample: ";
  if (s.foreign == s.received) return got + "none is an MVN stream's (no MXTP header)";
  if (s.malformed > 0 && d.characterCount() == 0)
    return got + std::to_string(s.malformed) + " are malformed (truncated, or NaN values)";
  for (int c = 0; c < d.characterCount(); ++c) {
    const int type = d.lastIgnoredType(d.characterId(c));
    const MvnStreamStatistics& st = d.statistics(d.characterId(c));
    if (type != 0 && st.datagrams == st.ignored) {
      const std::string what = type == 1    ? "Euler poses (type 01)"
                               : type == 5  ? "Unity3D poses (type 05)"
                               : type == 20 ? "joint angles (type 20)"
                                            : "message type " + std::to_string(type);
      return got + "the stream sends " + what +
             ": choose 'Position + Orientation (Quaternion)' in MVN's network streamer";
    }
  }
  return got + "their samples lack some of the 23 body segments (" +
         std::to_string(s.character.lost) + " dropped)";
}

/// Waits for the stream's first sample, then for the person to stand in the calibration pose
/// (`--calibrate-after` seconds, or Enter); returns that frame, or nothing when stopped.
std::optional<HumanFrame> calibrateFromStream(MvnReceiver& suit, const StreamOptions& o,
                                              const std::string& pose) {
  HumanFrame frame(kMvnBodySegments);
  std::fprintf(stderr, "listening on %s for an MVN stream (Ctrl-C to stop)\n",
               UdpEndpoint::parse(o.listen, "--listen").text().c_str());
  const Clock::time_point listening = Clock::now();
  bool told = false;
  while (!stopRequested) {
    suit.poll(std::chrono::milliseconds(100));
    if (suit.latest(frame)) break;
    if (!told && seconds(Clock::now() - listening) > 3.0 && suit.statistics().received > 0) {
      std::fprintf(stderr, "warning: %s\n", whyNoSample(suit).c_str());
      told = true;
    }
  }
  if (stopRequested) return std::nullopt;
  const std::string_view name = suit.decoder().name(suit.character());
  const bool enter = o.calibrateAfter < 0;
  std::fprintf(stderr, "receiving character %d%s%.*s%s; stand in the calibration pose '%s': %s\n",
               suit.character(), name.empty() ? "" : " '", int(name.size()), name.data(),
               name.empty() ? "" : "'", pose.c_str(),
               enter ? "press Enter when ready" : "calibrating shortly");
  if (enter && !isatty(STDIN_FILENO))
    throw Error(
        "stream: stdin is not a terminal: give --calibrate-after SECONDS or --calibration "
        "FILE");
  const Clock::time_point first = Clock::now();
  while (!stopRequested) {
    suit.poll(std::chrono::milliseconds(20));
    suit.latest(frame);
    if (!enter && seconds(Clock::now() - first) >= o.calibrateAfter) return frame;
    if (enter) {
      pollfd in{STDIN_FILENO, POLLIN, 0};
      if (::poll(&in, 1, 0) > 0) {
        char line[256];
        if (!std::fgets(line, sizeof line, stdin)) throw Error("stream: stdin closed");
        suit.poll();
        suit.latest(frame);
        return frame;
      }
    }
  }
  return std::nullopt;
}

int stream(const StreamOptions& o) {
  for (const auto& [flag, value] : {std::pair{"--robot", o.robot}, {"--map", o.map}})
    if (value.empty()) throw Error(std::string("stream: missing ") + flag);
  const MappingFile file = loadMapping(o.map);
  const Model model = loadRobot(o.robot, file.floatingBase ? Base::Floating : Base::Fixed);
  MvnStreamOptions streamOptions;
  streamOptions.positionScale = o.positionScale;
  const UdpEndpoint listen = UdpEndpoint::parse(o.listen, "--listen");
  MvnReceiver suit(listen, streamOptions, o.character);
  std::optional<UdpSocket> sender;
  sockaddr_in destination{};
  if (!o.send.empty()) {
    destination = UdpEndpoint::parse(o.send, "--send").address(false);
    sender.emplace();
  }
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);

  // The calibration: from a file, or the person standing in the pose on the stream.
  Motion person;
  if (!o.calibration.empty()) {
    person = calibrationFromFile(o.calibration, file);
  } else {
    const std::string pose = calibrationPoseName(file, o.calibrateAs);
    const std::optional<HumanFrame> frame = calibrateFromStream(suit, o, pose);
    if (!frame) {
      std::fprintf(stderr, "stopped before calibration: nothing written\n");
      return 1;
    }
    checkUpAxis(*frame, "the MVN stream on " + listen.text());
    person.source = "the MVN stream on " + listen.text();
    person.format = "MVN network stream";
    person.segments = mvnSegmentNames();
    person.calibrationFrames.emplace_back(pose, *frame);
    person.frames.push_back(*frame);
  }
  CalibrationPosture posture;
  std::vector<std::string> warnings;
  const LinkMap map = resolveMapping(file, model, person, &posture, &warnings);
  for (const std::string& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  if (file.offline.contacts || file.offline.balance)
    std::fprintf(stderr,
                 "note: the mapping asks for contacts or balance: they need the motion ahead "
                 "(retarget run); the stream is retargeted without them\n");

  // The retargeter as `retarget run` sets it up without contacts: the same steps, the same
  // joints for the same samples.
  OfflineOptions offline;
  offline.basePosition = o.basePosition || file.offline.basePosition;
  double baseScale = 0;
  const RetargeterOptions options =
      offlineRetargeterOptions(model, file, person, offline, baseScale);
  const OfflineFeet feet(model, file, map, person, offline);
  const OfflineLimbs limbs(model, map, person, offline);
  using R = OfflineRetargeter<LogMap>;
  R rt(model, map, options, JointPositionLimits(model), JointVelocityLimits(model), feet.contact,
       feet.support, limbs.order);
  applyJointOverrides(rt, model, file);
  std::optional<StreamRecovery<R>> recovery;

  const int n = model.variableCount();
  const std::string partial = o.out + ".partial";
  std::ofstream csv;
  std::optional<JointCsvWriter> writer;
  if (!o.out.empty()) {
    csv.open(partial, std::ios::binary);
    if (!csv) throw Error(o.out + ": cannot write");
    writer.emplace(csv, model);
  }
  RetargetingSummary sum;
  sum.errorSum.assign(map.links.size(), 0.0);
  sum.errorMax.assign(map.links.size(), 0.0);
  sum.limitContacts.assign(std::size_t(n), 0);
  report::Recording recording;
  std::vector<HumanFrame> received;
  Eigen::VectorXd written(n);
  JointReferences refs;
  refs.positions.resize(n);
  refs.velocities.resize(n);
  std::vector<std::uint8_t> datagram(jointDatagramSize(n, model.floatingBase()));
  std::vector<double> latencies, recent(512);  // all, for the summary; the last, for the status
  std::size_t recentCount = 0;

  const auto emit = [&](double t, std::uint8_t flags, Status status) {
    if (!sender) return;
    refs.time = t;
    refs.flags = std::uint8_t(flags | (model.floatingBase() ? JointDatagramFlag::FloatingBase : 0));
    refs.status = status;
    refs.basePosition = rt.basePose().p;
    refs.baseOrientation = JointCsvWriter::baseQuaternion(rt.basePose().R);
    refs.positions = written;
    refs.velocities = rt.jointVelocities();
    const std::size_t size = encodeJointDatagram(refs, datagram);
    sender->sendTo(destination, datagram.data(), size);
    ++refs.sequence;
  };
  // What goes out (the CSV, the datagram): the joints clamped to the model's limits.
  const auto clampWritten = [&] {
    for (int v = 0; v < n; ++v) {
      const JointLimits& l = model.variable(v).limits;
      written[v] = std::min(std::max(rt.jointPositions()[v], l.lower), l.upper);
    }
  };
  const auto record = [&](double t, const HumanFrame& frame, Status status, double micros) {
    for (int v = 0; v < n; ++v)
      sum.limitContacts[std::size_t(v)] += model.variable(v).limits.touches(written[v]);
    const Eigen::VectorXd& errors = rt.trackingErrors();
    for (int i = 0; i < errors.size(); ++i) {
      sum.errorSum[std::size_t(i)] += errors[i];
      sum.errorMax[std::size_t(i)] = std::max(sum.errorMax[std::size_t(i)], errors[i]);
    }
    ++sum.frames;
    sum.notOk += status != Status::Ok;
    sum.stepMicros.push_back(micros);
    if (writer) writer->write(t, rt.basePose(), written);
    if (!o.report.empty()) {
      const Quaternion q = JointCsvWriter::baseQuaternion(rt.basePose().R);
      recording.time.push_back(t);
      if (model.floatingBase())
        recording.base.insert(recording.base.end(),
                              {rt.basePose().p.x(), rt.basePose().p.y(), rt.basePose().p.z(), q.w(),
                               q.x(), q.y(), q.z()});
      recording.joints.insert(recording.joints.end(), written.begin(), written.end());
      for (int i = 0; i < errors.size(); ++i) recording.errors.push_back(errors[i] * kDeg);
      received.push_back(frame);
      received.back().time = t;
    }
  };

  std::fprintf(stderr, "retargeting the MVN stream on %s onto '%s'%s%s (Ctrl-C to stop)\n",
               listen.text().c_str(), model.name().c_str(), sender ? ", references to " : "",
               sender ? o.send.c_str() : "");

  // The loop. Time: the samples' time codes from the first one retargeted (StreamClock), so
  // that a stream of a recording steps as `retarget run` steps the file.
  constexpr double kHoldAfter = 0.25;
  HumanFrame frame(kMvnBodySegments);
  bool started = false;
  StreamClock clock;
  long tick = 0, jumps = 0, recoveries = 0, heldTicks = 0;
  Clock::time_point startedAt{}, lastSample = Clock::now(), lastStatus = Clock::now(), lastHeld{},
                                 nextTick = Clock::now();
  const bool terminal = isatty(STDERR_FILENO);
  double worst = 0;
  std::string worstLink;
  while (!stopRequested) {
    const Clock::time_point now = Clock::now();
    if (started && o.duration > 0 && seconds(now - startedAt) >= o.duration) break;
    if (started && o.idleExit > 0 && seconds(now - lastSample) >= o.idleExit) break;
    bool fresh = false;
    if (o.rate > 0) {  // a step every 1/rate towards the newest sample
      const auto wait = std::chrono::duration_cast<std::chrono::microseconds>(nextTick - now);
      suit.poll(std::max(wait, std::chrono::microseconds(0)));
      if (Clock::now() < nextTick) continue;
      nextTick +=
          std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / o.rate));
      fresh = suit.latest(frame);
      if (!started && !fresh) continue;
    } else {
      // Every sample in turn, as `retarget run` steps every frame of a file.
      fresh = suit.next(frame);
      if (!fresh) {
        suit.poll(std::chrono::milliseconds(20));
        fresh = suit.next(frame);
      }
      if (!fresh && seconds(now - lastSample) > kHoldAfter && suit.flush())
        fresh = suit.next(frame);
    }
    const Clock::time_point arrived = Clock::now();
    if (fresh) lastSample = arrived;
    if (!started) {
      if (!fresh) continue;
      clock.start(frame.time);
      limbs.applyNow(rt, frame);
      rt.initialize(frame);
      placeOnGround(rt, model, feet.soles, offline.basePosition);
      recovery.emplace(rt);
      started = true;
      startedAt = arrived;
      clampWritten();
      emit(0.0, 0, Status::Ok);
      record(0.0, frame, Status::Ok, 0.0);
      continue;
    }
    double t = 0, dt = 0;
    if (o.rate > 0) {
      ++tick;
      t = double(tick) / o.rate;
      dt = 1.0 / o.rate;
    } else {
      if (!fresh) {  // silent: the last posture held, said so to the receiver
        if (sender && seconds(arrived - lastSample) > kHoldAfter &&
            seconds(arrived - lastHeld) > 0.1) {
          emit(clock.time(), JointDatagramFlag::Held, Status::Ok);
          lastHeld = arrived;
          ++heldTicks;
        }
      } else {
        t = clock.advance(frame.time);
        dt = clock.dt();
      }
    }
    if (fresh || o.rate > 0) {
      limbs.applyNow(rt, frame);
      const Clock::time_point begin = Clock::now();
      const Status status = recovery->tick(rt, frame, dt);
      const double micros = std::chrono::duration<double, std::micro>(Clock::now() - begin).count();
      jumps += recovery->jumped();
      recoveries += recovery->jumped() && recovery->recovering();
      std::uint8_t flags = 0;
      if (recovery->jumped()) flags |= JointDatagramFlag::Jumped;
      if (recovery->recovering()) flags |= JointDatagramFlag::Recovering;
      if (!fresh) flags |= JointDatagramFlag::Held;
      clampWritten();
      emit(t, flags, status);
      const double latency =
          std::chrono::duration<double, std::micro>(Clock::now() - arrived).count();
      latencies.push_back(latency);
      recent[recentCount++ % recent.size()] = latency;
      record(t, frame, status, micros);
      const Eigen::VectorXd& e = rt.trackingErrors();
      Eigen::Index w = 0;
      worst = e.size() ? e.maxCoeff(&w) * kDeg : 0.0;
      worstLink = e.size() ? map.links[std::size_t(w)].robotLink : "";
    }
    if (seconds(arrived - lastStatus) >= (terminal ? 0.25 : 2.0)) {
      lastStatus = arrived;
      const MvnReceiverStatistics s = suit.statistics();
      const double span = seconds(arrived - startedAt);
      const long expected = s.character.samples + s.character.lost;
      std::fprintf(
          stderr,
          "%s  %6.1f s  %5.1f Hz  latency %4.0f us  lost %ld (%.1f %%) late %ld  "
          "worst link %5.1f deg (%s)%s%s",
          terminal ? "\r" : "", span, span > 0 ? double(sum.frames) / span : 0.0,
          percentile({recent.begin(),
                      recent.begin() + std::ptrdiff_t(std::min(recentCount, recent.size()))},
                     0.5),
          s.character.lost, expected ? 100.0 * double(s.character.lost) / double(expected) : 0.0,
          s.character.late, worst, worstLink.c_str(),
          seconds(arrived - lastSample) > kHoldAfter ? "  silent: holding" : "",
          terminal ? "   " : "\n");
    }
  }
  if (terminal) std::fprintf(stderr, "\n");
  if (!started) {
    if (writer) {
      csv.close();
      std::filesystem::remove(partial);
    }
    std::fprintf(stderr, "no sample was retargeted: nothing written\n");
    return 1;
  }
  if (writer) {
    csv.close();
    if (!csv) throw Error(o.out + ": write failed");
    std::filesystem::rename(partial, o.out);
  }

  const report::SummaryText text = summaryText(model, map, sum);
  printSummary(model, person, text, "log");
  const MvnReceiverStatistics s = suit.statistics();
  const MvnStreamStatistics& c = s.character;
  std::printf(
      "  stream: %ld datagrams (%ld foreign, %ld malformed), character %d: %ld samples, %ld "
      "lost, %ld late datagrams (reordered), %ld incomplete, %ld restarts\n",
      s.received, s.foreign, s.malformed, suit.character(), c.samples, c.lost, c.late, c.incomplete,
      c.restarts);
  std::printf(
      "  latency, sample in to references out: median %.0f us, p99 %.0f us; jumps %ld "
      "(recovered %ld)%s\n",
      percentile(latencies, 0.5), percentile(latencies, 0.99), jumps, recoveries,
      heldTicks ? ", the posture held while the stream was silent" : "");
  printCalibration(model, posture);
  if (writer) std::printf("  wrote %s\n", o.out.c_str());
  if (!o.report.empty()) {
    person.frames = std::move(received);
    person.frameRate = sum.frames > 1 ? double(sum.frames - 1) / recording.time.back() : 0.0;
    writeAtomically(o.report, [&](std::ostream& page) {
      report::writeReport(page, model, file, map, person, o.robot, "log", recording, text,
                          limitRuns(model, recording), sum.stepMicros);
    });
    std::printf("  wrote %s\n", o.report.c_str());
  }
  return 0;
}

struct ReplayOptions {
  std::string motion, to, saveSent;
  double speed = 1.0;
  bool loop = false, angular = true;
  int character = 0;
  std::size_t maxDatagram = 1472;
};

/// A value as a 32-bit float carries it. Through a volatile: GCC 12's vectoriser at -O2 folds
/// double(float(v)) to v in a loop over an Eigen vector.
double asFloat(double v) {
  const volatile float f = float(v);
  return double(f);
}

void roundToFloats(HumanFrame& f) {
  for (auto& q : f.orientations) q.coeffs() = q.coeffs().unaryExpr(&asFloat);
  for (auto& p : f.positions) p = p.unaryExpr(&asFloat);
  for (auto& w : f.angularVelocities) w = w.unaryExpr(&asFloat);
}

int replay(const ReplayOptions& o) {
  if (o.motion.empty()) throw Error("replay: give a motion file (MVNX or BVH)");
  if (o.to.empty() && o.saveSent.empty()) throw Error("replay: missing --to HOST:PORT");
  const MappingFile none;
  const Motion motion = loadMotion(o.motion, none);
  const std::vector<int> sources = mvnSegmentSources(motion);
  const UdpEndpoint to = o.to.empty() ? UdpEndpoint{} : UdpEndpoint::parse(o.to, "--to");
  const sockaddr_in destination = to.address(false);
  UdpSocket socket;
  MvnDatagramWriter writer(o.maxDatagram);
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  const std::string name = std::filesystem::path(o.motion).stem().string();

  if (!o.saveSent.empty()) {  // the motion as the stream carries it, for `retarget run`
    Motion sent;
    sent.source = o.motion;
    sent.segments = mvnSegmentNames();
    sent.frameRate = motion.frameRate;
    for (const auto& [label, f] : motion.calibrationFrames) {
      HumanFrame g(kMvnBodySegments);
      toMvnSegments(f, sources, g);
      roundToFloats(g);
      sent.calibrationFrames.emplace_back(label, g);
    }
    for (const HumanFrame& f : motion.frames) {
      HumanFrame g(kMvnBodySegments);
      toMvnSegments(f, sources, g);
      roundToFloats(g);
      g.time = double(std::llround(f.time * 1000.0)) / 1000.0;
      sent.frames.push_back(g);
    }
    writeAtomically(o.saveSent, [&](std::ostream& out) { writeMvnx(out, sent); });
    if (o.to.empty()) {  // saved only
      std::printf("wrote %s: %zu frames as an MVN stream carries them\n", o.saveSent.c_str(),
                  sent.frames.size());
      return 0;
    }
  }

  HumanFrame frame(kMvnBodySegments);
  std::uint32_t sample = 0;
  long datagrams = 0, failed = 0;
  const double period = motion.frameRate > 0 ? 1.0 / motion.frameRate : 1.0 / 60.0;
  const double length = motion.frames.back().time + period;  // one loop, s
  const Clock::time_point start = Clock::now();
  double lastMeta = -1;
  const auto send = [&](const std::uint8_t* data, std::size_t size) {
    ++datagrams;
    failed += !socket.sendTo(destination, data, size);
  };
  for (long round = 0; !stopRequested && (round == 0 || o.loop); ++round) {
    for (std::size_t k = 0; k < motion.frames.size() && !stopRequested; ++k) {
      const double t = double(round) * length + motion.frames[k].time;  // s of the recording
      std::this_thread::sleep_until(start + std::chrono::duration_cast<Clock::duration>(
                                                std::chrono::duration<double>(t / o.speed)));
      toMvnSegments(motion.frames[k], sources, frame);
      const MvnSampleInfo info{sample++, std::uint32_t(std::llround(t * 1000.0)), o.character};
      if (lastMeta < 0 || t - lastMeta >= 1.0) {
        writer.writeMetaData(name, info, send);
        lastMeta = t;
      }
      writer.write(MvnMessage::PoseQuaternion, frame, info, send);
      if (o.angular) writer.write(MvnMessage::AngularKinematics, frame, info, send);
    }
  }
  std::printf("sent %u samples (%ld datagrams%s) of %s to %s in %.2f s\n", sample, datagrams,
              failed ? (", " + std::to_string(failed) + " refused by the kernel").c_str() : "",
              o.motion.c_str(), to.text().c_str(), seconds(Clock::now() - start));
  if (!o.saveSent.empty()) std::printf("  wrote %s\n", o.saveSent.c_str());
  return 0;
}

/// The value after option `i` (which it moves past).
std::string valueOf(const std::vector<std::string>& args, std::size_t& i) {
  if (i + 1 >= args.size()) throw Error(args[i] + " needs a value");
  return args[++i];
}

}  // namespace

int streamCommand(const std::vector<std::string>& args) {
  StreamOptions o;
  const auto value = [&](std::size_t& i) { return valueOf(args, i); };
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--listen")
      o.listen = value(i);
    else if (a == "--robot")
      o.robot = value(i);
    else if (a == "--map")
      o.map = value(i);
    else if (a == "--out")
      o.out = value(i);
    else if (a == "--report")
      o.report = value(i);
    else if (a == "--send")
      o.send = value(i);
    else if (a == "--calibration")
      o.calibration = value(i);
    else if (a == "--calibrate-as")
      o.calibrateAs = value(i);
    else if (a == "--calibrate-after")
      o.calibrateAfter = number(a, value(i), true);
    else if (a == "--rate")
      o.rate = number(a, value(i), false);
    else if (a == "--duration")
      o.duration = number(a, value(i), false);
    else if (a == "--idle-exit")
      o.idleExit = number(a, value(i), false);
    else if (a == "--character")
      o.character = int(number(a, value(i), true));
    else if (a == "--base-position")
      o.basePosition = true;
    else if (a == "--position-unit") {
      const std::string u = value(i);
      if (u != "m" && u != "cm") throw Error("--position-unit: expected m or cm, got '" + u + "'");
      o.positionScale = u == "m" ? 1.0 : 0.01;
    } else
      throw Error("stream: unknown option '" + a + "'");
  }
  if (!o.calibration.empty() && o.calibrateAfter >= 0)
    throw Error("stream: --calibration takes the calibration from a file: no --calibrate-after");
  return stream(o);
}

int replayCommand(const std::vector<std::string>& args) {
  ReplayOptions o;
  const auto value = [&](std::size_t& i) { return valueOf(args, i); };
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--to")
      o.to = value(i);
    else if (a == "--speed")
      o.speed = number(a, value(i), false);
    else if (a == "--loop")
      o.loop = true;
    else if (a == "--no-angular")
      o.angular = false;
    else if (a == "--character")
      o.character = int(number(a, value(i), true));
    else if (a == "--max-datagram")
      o.maxDatagram = std::size_t(number(a, value(i), false));
    else if (a == "--save-sent")
      o.saveSent = value(i);
    else if (o.motion.empty() && a.rfind("--", 0) != 0)
      o.motion = a;
    else
      throw Error("replay: unknown option '" + a + "'");
  }
  if (o.character > 255) throw Error("--character: an MVN character ID is 0 to 255");
  return replay(o);
}

}  // namespace retarget::tools
