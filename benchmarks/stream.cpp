// stream/latency/<robot>: from an MVN sample arriving on loopback to its joint references sent on
// loopback and received: a sender's two datagrams (pose, angular kinematics) → MvnReceiver::poll
// and next → one retargeting tick (StreamClock, StreamRecovery) → the joint datagram encoded,
// sent, and read by a third socket. The kernel's loopback path is part of what is timed (two
// send/receive pairs), as a host on the same machine as the streamer would see it. The person
// is the project's procedural one at 240 Hz (MVN's fastest rate), precomputed as datagrams;
// median and p99 as p50_ns and p99_ns.

#include <optional>
#include <vector>

#include "retarget/generators/human_motion.hpp"
#include "retarget/io/mapping.hpp"
#include "retarget/io/mvn_stream_writer.hpp"
#include "retarget/live/joint_datagram.hpp"
#include "retarget/live/mvn_receiver.hpp"
#include "retarget/live/stream_clock.hpp"
#include "retarget/model/urdf.hpp"
#include "retarget/retargeting/retargeter.hpp"
#include "retarget/retargeting/stream_recovery.hpp"
#include "support.hpp"

namespace retarget::bench {
namespace {

void streamLatency(benchmark::State& state, const std::string& urdf, const std::string& config) {
  const Model model = loadUrdf(urdf, Base::Floating);
  ProceduralHumanMotion person;
  const Motion motion = person.record(60.0, 240.0);
  const LinkMap map = resolveMapping(loadMapping(config), model, motion);
  const std::vector<int> sources = mvnSegmentSources(motion);
  // The samples as datagrams, beforehand.
  std::vector<std::vector<std::vector<std::uint8_t>>> samples;
  MvnDatagramWriter writer;
  HumanFrame segments(kMvnBodySegments);
  for (std::size_t k = 0; k < motion.frames.size(); ++k) {
    toMvnSegments(motion.frames[k], sources, segments);
    const MvnSampleInfo info{std::uint32_t(k),
                             std::uint32_t(std::llround(motion.frames[k].time * 1000)), 0};
    std::vector<std::vector<std::uint8_t>> sample;
    const auto keep = [&](const std::uint8_t* d, std::size_t n) { sample.emplace_back(d, d + n); };
    writer.write(MvnMessage::PoseQuaternion, segments, info, keep);
    writer.write(MvnMessage::AngularKinematics, segments, info, keep);
    samples.push_back(sample);
  }

  MvnReceiver suit(UdpEndpoint::parse("127.0.0.1:0", "bench"));
  UdpSocket streamer, controller, out;
  controller.bind(UdpEndpoint::parse("127.0.0.1:0", "bench"));
  const sockaddr_in toSuit = UdpEndpoint{"127.0.0.1", suit.port()}.address(false);
  const sockaddr_in toController = UdpEndpoint{"127.0.0.1", controller.port()}.address(false);
  DefaultRetargeter rt(model, map);
  std::optional<StreamRecovery<DefaultRetargeter>> recovery;
  StreamClock clock;
  HumanFrame frame(kMvnBodySegments);
  JointReferences refs;
  std::vector<std::uint8_t> datagram(jointDatagramSize(model.variableCount(), true)), inbox(65536);
  std::size_t k = 0;
  const auto sendSample = [&] {
    for (const auto& g : samples[k % samples.size()]) streamer.sendTo(toSuit, g.data(), g.size());
    ++k;
  };
  // The first two samples: the first is published when the second begins.
  sendSample();
  sendSample();
  while (!suit.next(frame)) suit.poll(std::chrono::milliseconds(100));
  clock.start(frame.time);
  rt.initialize(frame);
  recovery.emplace(rt);
  timePerCall(state, [&] {
    sendSample();
    while (!suit.next(frame)) suit.poll(std::chrono::milliseconds(100));
    clock.advance(frame.time);
    refs.status = recovery->tick(rt, frame, clock.dt());
    refs.time = clock.time();
    refs.flags = JointDatagramFlag::FloatingBase;
    refs.basePosition = rt.basePose().p;
    refs.baseOrientation = Quaternion(rt.basePose().R);
    refs.positions = rt.jointPositions();
    refs.velocities = rt.jointVelocities();
    const std::size_t size = encodeJointDatagram(refs, datagram);
    out.sendTo(toController, datagram.data(), size);
    ++refs.sequence;
    while (controller.receive(inbox.data(), inbox.size()) < 0)
      controller.wait(std::chrono::milliseconds(100));
    benchmark::DoNotOptimize(inbox.data());
  });
}

const bool registered = [] {
  std::vector<std::pair<std::string, std::pair<std::string, std::string>>> robots = {
      {"humanoid",
       {(test::sourceDir() / "models/retarget_humanoid.urdf").string(),
        (test::sourceDir() / "configs/retarget_humanoid.yaml").string()}}};
  if (test::haveSharedData())
    robots.push_back({"icub",
                      {(test::sharedData() / "robots/icub/iCubGazeboV2_5.urdf").string(),
                       (test::sourceDir() / "configs/icub.yaml").string()}});
  for (const auto& [name, files] : robots)
    benchmark::RegisterBenchmark(
        ("stream/latency/" + name).c_str(),
        [files = files](benchmark::State& s) { streamLatency(s, files.first, files.second); })
        ->UseManualTime()
        ->Unit(benchmark::kMicrosecond);
  return true;
}();

}  // namespace
}  // namespace retarget::bench
