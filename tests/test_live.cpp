// The MVN stream (io/mvn_stream.hpp, io/mvn_stream_writer.hpp, live/). What each test guards:
//  - a recording written as datagrams and decoded gives back the same doubles as the file holds
//    (values a float carries): the byte order, the item layout, the segment IDs, the scalar-first
//    quaternion, the split of a sample across datagrams; checked against bytes laid out by hand;
//  - loss, reordering, duplicates, foreign traffic, malformed datagrams, a restarted sender and
//    several characters are counted as an independent count of the delivered sequence says;
//  - angular velocities by differences on SO(3) when the stream has no type 22;
//  - the receiver over loopback, the joint datagram's round trip, and zero allocations per
//    datagram and per tick.

#include <catch2/catch.hpp>
#include <cstring>
#include <iomanip>
#include <map>
#include <random>

#include "allocation_counter.hpp"
#include "retarget/generators/human_motion.hpp"
#include "retarget/io/mapping.hpp"
#include "retarget/io/mvn_stream.hpp"
#include "retarget/io/mvn_stream_writer.hpp"
#include "retarget/io/mvnx.hpp"
#include "retarget/lie/random.hpp"
#include "retarget/live/joint_datagram.hpp"
#include "retarget/live/mvn_receiver.hpp"
#include "retarget/live/stream_clock.hpp"
#include "retarget/model/urdf.hpp"
#include "retarget/retargeting/retargeter.hpp"
#include "retarget/retargeting/stream_recovery.hpp"
#include "support.hpp"

using namespace retarget;

namespace {

using Datagram = std::vector<std::uint8_t>;

/// A procedural person (the project's own), its values rounded to what a float carries.
Motion floatMotion(double seconds = 2.0, double rate = 60.0) {
  ProceduralHumanMotion person;
  Motion m = person.record(seconds, rate);
  const auto f = [](double v) {
    const volatile float x = float(v);  // GCC 12 at -O2 folds double(float(v)) in a loop
    return double(x);
  };
  for (HumanFrame& frame : m.frames) {
    for (auto& q : frame.orientations) q.coeffs() = q.coeffs().unaryExpr(f);
    for (auto& p : frame.positions) p = p.unaryExpr(f);
    for (auto& w : frame.angularVelocities) w = w.unaryExpr(f);
    frame.time = std::round(frame.time * 1000.0) / 1000.0;
  }
  return m;
}

/// Every datagram of each sample of `m` (types 02 and, with `angular`, 22).
std::vector<std::vector<Datagram>> datagramsOf(const Motion& m, bool angular,
                                               std::size_t maxDatagram = 1472, int character = 0,
                                               std::uint32_t firstSample = 0) {
  const std::vector<int> sources = mvnSegmentSources(m);
  MvnDatagramWriter writer(maxDatagram);
  std::vector<std::vector<Datagram>> samples;
  HumanFrame frame(kMvnBodySegments);
  for (std::size_t k = 0; k < m.frames.size(); ++k) {
    toMvnSegments(m.frames[k], sources, frame);
    const MvnSampleInfo info{firstSample + std::uint32_t(k),
                             std::uint32_t(std::llround(m.frames[k].time * 1000)), character};
    std::vector<Datagram> sample;
    const auto keep = [&](const std::uint8_t* d, std::size_t n) { sample.emplace_back(d, d + n); };
    writer.write(MvnMessage::PoseQuaternion, frame, info, keep);
    if (angular) writer.write(MvnMessage::AngularKinematics, frame, info, keep);
    samples.push_back(sample);
  }
  return samples;
}

MvnFeed feed(MvnStreamDecoder& d, const Datagram& g) {
  return d.feed(g.data(), g.size());
}

bool sameBits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

void requireSameFrame(const HumanFrame& got, const HumanFrame& want, const std::vector<int>& src,
                      bool velocities) {
  for (std::size_t s = 0; s < src.size(); ++s) {
    const std::size_t i = std::size_t(src[s]);
    const Quaternion q = want.orientations[i].normalized();
    for (int c = 0; c < 4; ++c) REQUIRE(sameBits(got.orientations[s].coeffs()[c], q.coeffs()[c]));
    for (int c = 0; c < 3; ++c) {
      INFO("segment " << s << " position " << c << ": " << std::setprecision(17)
                      << got.positions[s][c] << " against " << want.positions[i][c]);
      REQUIRE(sameBits(got.positions[s][c], want.positions[i][c]));
    }
    if (velocities)
      for (int c = 0; c < 3; ++c)
        REQUIRE(sameBits(got.angularVelocities[s][c], want.angularVelocities[i][c]));
  }
}

}  // namespace

TEST_CASE("MVN stream: a datagram laid out by hand, byte for byte", "[live]") {
  // One segment (the pelvis) at (1, 2, 3) m turned 90 deg about z: q = (cos 45, 0, 0, sin 45).
  HumanFrame frame(kMvnBodySegments);
  frame.orientations[0] = Quaternion(std::sqrt(0.5), 0, 0, std::sqrt(0.5));
  frame.positions[0] = Vector3(1, 2, 3);
  std::vector<Datagram> out;
  MvnDatagramWriter writer;
  writer.write(MvnMessage::PoseQuaternion, frame, {0x01020304u, 0x0A0B0C0Du, 7},
               [&](const std::uint8_t* d, std::size_t n) { out.emplace_back(d, d + n); });
  REQUIRE(out.size() == 1);
  const Datagram& g = out[0];
  REQUIRE(g.size() == 24 + 23 * 32);
  const Datagram header = {'M',  'X',  'T',  'P',  '0', '2', 1, 2, 3, 4, 0x80, 23,
                           0x0A, 0x0B, 0x0C, 0x0D, 7,   23,  0, 0, 0, 0, 0x02, 0xE0};
  CHECK(Datagram(g.begin(), g.begin() + 24) == header);
  // Segment ID 1, then x = 1.0f = 0x3F800000, y = 2.0f = 0x40000000, z = 3.0f = 0x40400000,
  // q1 = cos 45 = 0x3F3504F3, q2 = q3 = 0, q4 = 0x3F3504F3 (big-endian).
  const Datagram item = {0, 0,    0,    1, 0x3F, 0x80, 0,    0,    0x40, 0,   0,
                         0, 0x40, 0x40, 0, 0,    0x3F, 0x35, 0x04, 0xF3, 0,   0,
                         0, 0,    0,    0, 0,    0,    0x3F, 0x35, 0x04, 0xF3};
  CHECK(Datagram(g.begin() + 24, g.begin() + 56) == item);
  CHECK(g[24 + 32 + 3] == 2);  // the second item is segment 2 (L5)

  MvnHeader h;
  REQUIRE(parseMvnHeader(g.data(), g.size(), h) == MvnHeaderCheck::Ok);
  CHECK(h.type == 2);
  CHECK(h.sample == 0x01020304u);
  CHECK(h.timeCode == 0x0A0B0C0Du);
  CHECK(h.character == 7);
  CHECK(h.lastDatagram);
  CHECK(h.datagramIndex == 0);
  CHECK(h.items == 23);
}

TEST_CASE("MVN stream: a recording round-trips to the same doubles", "[live]") {
  const Motion m = floatMotion();
  const std::vector<int> sources = mvnSegmentSources(m);
  for (const std::size_t max : {std::size_t(1472), std::size_t(200)}) {  // 200: split samples
    MvnStreamDecoder decoder;
    const auto samples = datagramsOf(m, true, max);
    if (max == 200) REQUIRE(samples[0].size() > 2);
    long frames = 0;
    for (std::size_t k = 0; k < samples.size(); ++k) {
      for (const Datagram& g : samples[k]) {
        const MvnFeed r = feed(decoder, g);
        REQUIRE((r == MvnFeed::Frame || r == MvnFeed::Partial));
        frames += r == MvnFeed::Frame;
      }
      // The first sample is published when the second begins; every later one at once.
      const std::size_t published = k == 0 ? 0 : k + 1;
      REQUIRE(frames == long(published));
      if (k > 0) {
        REQUIRE(decoder.sampleCounter(0) == k);
        requireSameFrame(decoder.frame(0), m.frames[k], sources, true);
        REQUIRE(decoder.frame(0).time == std::round(m.frames[k].time * 1000) / 1000.0);
      }
    }
    const MvnStreamStatistics& s = decoder.statistics(0);
    CHECK(s.samples == long(samples.size()));
    CHECK(s.lost == 0);
    CHECK(s.late == 0);
    CHECK(s.incomplete == 0);
    CHECK(decoder.foreign() == 0);
    CHECK(decoder.malformed() == 0);
  }
}

namespace {

struct Delivered {
  std::uint32_t sample;
  Datagram bytes;
};

/// The expected statistics of a delivered sequence, counted without the decoder: a datagram is
/// late when a newer sample's came before it; a sample is published when one of its datagrams
/// is not late (each carries every orientation); the range's other samples are lost; a
/// published sample with fewer than its two datagrams in time is incomplete.
struct ExpectedCounts {
  long late = 0, samples = 0, lost = 0, incomplete = 0;
};
ExpectedCounts countIndependently(const std::vector<Delivered>& order) {
  ExpectedCounts e;
  std::map<std::uint32_t, int> inTime;
  long newest = -1;
  for (const Delivered& d : order) {
    if (long(d.sample) < newest) {
      ++e.late;
      continue;
    }
    newest = std::max(newest, long(d.sample));
    ++inTime[d.sample];
  }
  e.samples = long(inTime.size());
  e.lost = long(inTime.rbegin()->first - inTime.begin()->first + 1) - e.samples;
  for (const auto& [sample, count] : inTime) e.incomplete += count < 2;
  return e;
}

/// The samples' datagrams as a lossy network delivers them, drawn from `seed`: 1 % of
/// neighbours swapped, then 10 % dropped; the first two samples go whole (the first sample's
/// parts tell the decoder what the stream carries).
std::vector<Delivered> lossy(const std::vector<std::vector<Datagram>>& samples,
                             std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Delivered> order;
  for (std::size_t k = 0; k < samples.size(); ++k)
    for (const Datagram& g : samples[k]) order.push_back({std::uint32_t(k), g});
  for (std::size_t i = 4; i + 1 < order.size(); ++i)
    if (u(rng) < 0.01) std::swap(order[i], order[i + 1]), ++i;
  std::vector<Delivered> kept;
  for (std::size_t i = 0; i < order.size(); ++i)
    if (i < 4 || u(rng) >= 0.10) kept.push_back(order[i]);
  return kept;
}

}  // namespace

TEST_CASE("MVN stream: loss, reordering and faults counted as the delivered sequence says",
          "[live]") {
  const Motion m = floatMotion(20.0, 60.0);  // 1200 samples, 2400 datagrams
  const auto samples = datagramsOf(m, true);
  for (const std::uint64_t seed : {1u, 2u, 3u}) {
    const std::vector<Delivered> kept = lossy(samples, seed);
    const ExpectedCounts want = countIndependently(kept);
    REQUIRE(want.late > 0);
    REQUIRE(want.lost > 0);

    MvnStreamDecoder decoder;
    // Foreign traffic and malformed datagrams in between: counted, never taken.
    const Datagram foreign = {'H', 'E', 'L', 'L', 'O', 0, 1, 2};
    Datagram truncated = kept[10].bytes;
    truncated.resize(100);
    Datagram nan = kept[12].bytes;
    std::memset(nan.data() + 24 + 4, 0xFF, 4);  // the pelvis's x: a NaN
    Datagram nonUnit = kept[12].bytes;
    nonUnit[24 + 16] = 0x40;  // q1 of the pelvis from ~±0.x to ~±2..3: not a unit quaternion
    for (std::size_t i = 0; i < kept.size(); ++i) {
      feed(decoder, kept[i].bytes);
      if (i % 100 == 50) {
        CHECK(feed(decoder, foreign) == MvnFeed::Foreign);
        CHECK(feed(decoder, truncated) == MvnFeed::Malformed);
        CHECK(feed(decoder, nan) == MvnFeed::Malformed);
        CHECK(feed(decoder, nonUnit) == MvnFeed::Malformed);
      }
      const HumanFrame& f = decoder.frame(0);
      if (decoder.hasFrame(0))
        for (int s = 0; s < kMvnBodySegments; ++s) {
          REQUIRE(std::abs(f.orientations[s].norm() - 1) < 1e-12);
          REQUIRE(f.angularVelocities[s].allFinite());
          REQUIRE(f.positions[s].allFinite());
        }
    }
    decoder.flush(0);
    const MvnStreamStatistics& s = decoder.statistics(0);
    CHECK(s.late == want.late);
    CHECK(s.samples == want.samples);
    CHECK(s.lost == want.lost);
    CHECK(s.incomplete == want.incomplete);
    CHECK(s.restarts == 0);
    const long injected = long(kept.size() / 100 + (kept.size() % 100 > 50));
    CHECK(decoder.foreign() == injected);
    CHECK(decoder.malformed() == 3 * injected);
  }
}

TEST_CASE("MVN stream: angular velocities by differences on SO(3) without type 22", "[live]") {
  // A segment turning at a constant 2 rad/s about a fixed axis, sampled at 240 Hz (time codes in
  // whole ms: 4 or 5 ms apart): the differences over the stream's mean period give it back
  // within 0.25 % after 0.5 s (1 ms of time-code rounding over the span), where one time-code
  // interval would be up to 20 % off (0.4 rad/s).
  Motion m = floatMotion(1.0, 240.0);
  const Vector3 axis = Vector3(1, 2, 3).normalized(), omega = 2.0 * axis;
  for (std::size_t k = 0; k < m.frames.size(); ++k) {
    const double t = double(k) / 240.0;
    m.frames[k].time = std::floor(t * 1000.0) / 1000.0;  // the time code MVN would send
    for (auto& q : m.frames[k].orientations)
      q = Quaternion(Eigen::AngleAxisd(2.0 * t, axis)).coeffs().unaryExpr([](double v) {
        const volatile float x = float(v);
        return double(x);
      });
  }
  MvnStreamDecoder decoder;
  double worst = 0;
  const auto samples = datagramsOf(m, false);
  for (std::size_t k = 0; k < samples.size(); ++k) {
    for (const Datagram& g : samples[k]) feed(decoder, g);
    if (k >= 120)  // after 0.5 s: the mean period from whole-ms time codes within 1 ms / 0.5 s
      for (int s = 0; s < kMvnBodySegments; ++s)
        worst = std::max(worst, (decoder.frame(0).angularVelocities[s] - omega).norm());
  }
  CHECK(!decoder.streamsAngularVelocity(0));
  INFO("worst angular velocity error " << worst << " rad/s");
  CHECK(worst < 5e-3);
}

TEST_CASE("MVN stream: a restarted sender, characters apart, meta data", "[live]") {
  const Motion m = floatMotion(1.0, 60.0);
  MvnStreamDecoder decoder;
  const auto a = datagramsOf(m, true, 1472, 0, 5000);  // character 0 from sample 5000
  const auto b = datagramsOf(m, true, 1472, 3, 0);     // character 3 at the same time
  MvnDatagramWriter writer;
  writer.writeMetaData("Operator 1", {0, 0, 3},
                       [&](const std::uint8_t* d, std::size_t n) { decoder.feed(d, n); });
  for (std::size_t k = 0; k < a.size(); ++k) {
    for (const Datagram& g : a[k]) feed(decoder, g);
    for (const Datagram& g : b[k]) feed(decoder, g);
  }
  // The sender restarts: character 0's counter back to 0 (thousands behind), character 3's
  // (60 behind: a restart by its time code, a second behind).
  const auto restarted = datagramsOf(m, true, 1472, 0, 0);
  for (const auto& sample : restarted)
    for (const Datagram& g : sample) REQUIRE(feed(decoder, g) != MvnFeed::Late);
  for (const auto& sample : b)
    for (const Datagram& g : sample) REQUIRE(feed(decoder, g) != MvnFeed::Late);
  REQUIRE(decoder.characterCount() == 2);
  CHECK(decoder.name(3) == "Operator 1");
  CHECK(decoder.name(0).empty());
  CHECK(decoder.statistics(0).restarts == 1);
  CHECK(decoder.statistics(0).lost == 0);
  CHECK(decoder.statistics(0).late == 0);
  CHECK(decoder.statistics(3).samples == 2 * long(b.size()));
  CHECK(decoder.statistics(3).restarts == 1);
  CHECK(decoder.statistics(3).late == 0);
  CHECK(decoder.sampleCounter(0) == restarted.size() - 1);
}

TEST_CASE("MVN receiver: over loopback, in order, no allocation per datagram", "[live]") {
  MvnReceiver suit(UdpEndpoint::parse("127.0.0.1:0", "test"));
  const sockaddr_in to = UdpEndpoint{"127.0.0.1", suit.port()}.address(false);
  UdpSocket sender;
  const Motion m = floatMotion(1.0, 60.0);
  const auto samples = datagramsOf(m, true);
  const std::vector<int> sources = mvnSegmentSources(m);
  HumanFrame frame(kMvnBodySegments);
  std::vector<HumanFrame> got(samples.size() + 1, HumanFrame(kMvnBodySegments));
  std::size_t taken = 0;
  std::size_t allocations = 0;
  for (std::size_t k = 0; k < samples.size(); ++k) {
    for (const Datagram& g : samples[k]) REQUIRE(sender.sendTo(to, g.data(), g.size()));
    test::AllocationCounter counter;
    suit.poll(std::chrono::milliseconds(200));
    while (taken < got.size() && suit.next(frame))
      got[taken++] = frame;  // same sizes: no allocation
    allocations += counter.count();
  }
  CHECK(allocations == 0);
  REQUIRE(taken == samples.size());
  for (std::size_t k = 0; k < taken; ++k) requireSameFrame(got[k], m.frames[k], sources, true);
  const MvnReceiverStatistics s = suit.statistics();
  CHECK(s.received == long(2 * samples.size()));
  CHECK(s.character.lost == 0);
  CHECK(s.age >= 0);
  CHECK(suit.latest(frame) == false);  // every sample taken by next()
}

TEST_CASE("Joint datagram: encode and decode give the same references", "[live]") {
  std::mt19937_64 rng(7);
  for (const bool base : {false, true}) {
    JointReferences r;
    r.sequence = 123456;
    r.time = 12.345678901234;
    r.flags = std::uint8_t(JointDatagramFlag::Held | (base ? JointDatagramFlag::FloatingBase : 0));
    r.status = Status::IterationLimit;
    r.basePosition = Vector3(0.1, -0.2, 0.9);
    r.baseOrientation = Quaternion(randomRotation(rng));
    r.positions = Eigen::VectorXd::Random(31);
    r.velocities = Eigen::VectorXd::Random(31);
    std::vector<std::uint8_t> buffer;
    const std::size_t size = encodeJointDatagram(r, buffer);
    REQUIRE(size == 20 + (base ? 56 : 0) + 16 * 31);
    JointReferences back;
    REQUIRE(decodeJointDatagram(buffer.data(), size, back));
    CHECK(back.sequence == r.sequence);
    CHECK(back.time == r.time);
    CHECK(back.flags == r.flags);
    CHECK(back.status == r.status);
    CHECK(back.positions == r.positions);
    CHECK(back.velocities == r.velocities);
    if (base) {
      CHECK(back.basePosition == r.basePosition);
      CHECK(back.baseOrientation.coeffs() == r.baseOrientation.coeffs());
    }
    // Little-endian as documented: the sequence's low byte first, the time's IEEE bits.
    CHECK(buffer[4] == (123456 & 0xff));
    CHECK(buffer[16] == 31);
    CHECK(!decodeJointDatagram(buffer.data(), size - 1, back));  // truncated: refused
  }
}

TEST_CASE("MVN stream into the retargeter: 10 % lost, 1 % reordered, every limit held", "[live]") {
  // The shipped humanoid and its mapping, a procedural person sent over loopback with a tenth
  // of the datagrams dropped and a hundredth of neighbours swapped: every tick's joints finite,
  // within the position limits and moved within the velocity limits over the step's interval
  // (what a controller is given), no allocation per datagram or per tick.
  const Model model =
      loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), Base::Floating);
  const MappingFile file =
      loadMapping((test::sourceDir() / "configs/retarget_humanoid.yaml").string());
  const Motion m = floatMotion(10.0, 60.0);
  Motion person = m;
  const LinkMap map = resolveMapping(file, model, person);
  const std::vector<Delivered> kept = lossy(datagramsOf(m, true), 4);
  const ExpectedCounts want = countIndependently(kept);

  MvnReceiver suit(UdpEndpoint::parse("127.0.0.1:0", "test"));
  const sockaddr_in to = UdpEndpoint{"127.0.0.1", suit.port()}.address(false);
  UdpSocket sender;
  DefaultRetargeter rt(model, map);
  std::optional<StreamRecovery<DefaultRetargeter>> recovery;
  StreamClock clock;
  HumanFrame frame(kMvnBodySegments);
  Eigen::VectorXd previous;
  const Eigen::VectorXd& v = rt.constraint<JointVelocityLimits>().limits();
  long ticks = 0;
  std::size_t allocations = 0;
  double worstOver = 0;   // position limits, rad
  double worstSpeed = 0;  // |Δs| / (v dt), worst over joints and ticks
  const auto drain = [&] {
    while (suit.next(frame)) {
      if (!recovery) {
        clock.start(frame.time);
        rt.initialize(frame);
        recovery.emplace(rt);
        previous = rt.jointPositions();
        continue;
      }
      clock.advance(frame.time);
      recovery->tick(rt, frame, clock.dt());
      const Eigen::VectorXd& s = rt.jointPositions();
      REQUIRE(s.allFinite());
      for (int j = 0; j < s.size(); ++j) {
        const JointLimits& l = model.variable(j).limits;
        worstOver = std::max({worstOver, s[j] - l.upper, l.lower - s[j]});
        worstSpeed = std::max(worstSpeed, std::abs(s[j] - previous[j]) / (v[j] * clock.dt()));
      }
      previous = s;
      ++ticks;
    }
  };
  for (std::size_t i = 0; i < kept.size(); ++i) {
    REQUIRE(sender.sendTo(to, kept[i].bytes.data(), kept[i].bytes.size()));
    if (i + 1 < kept.size() && kept[i + 1].sample == kept[i].sample) continue;  // a sample's
    test::AllocationCounter counter;
    suit.poll(std::chrono::milliseconds(200));
    drain();
    if (ticks > 2) allocations += counter.count();
  }
  suit.flush();  // the last sample, if a part of it was lost
  drain();
  CHECK(allocations == 0);
  CHECK(worstOver <= 1e-12);
  CHECK(worstSpeed <= 1.0 + 1e-9);
  const MvnReceiverStatistics s = suit.statistics();
  CHECK(s.character.late == want.late);
  CHECK(s.character.lost == want.lost);
  CHECK(s.character.samples == want.samples);
  CHECK(ticks == want.samples - 1);  // the first initialises
  CHECK(suit.overruns() == 0);
}

TEST_CASE("Stream clock: the file's intervals, one period over a gap or a restart", "[live]") {
  // The times `retarget run` computes for an MVNX file ((ms − first) / 1000) come out bit for
  // bit; a sender silent for 5 s, then one restarted at time code 0, each advance one period.
  StreamClock clock;
  const std::vector<std::uint32_t> ms = {1000, 1017, 1033, 1050, 6050, 6067, 0, 17};
  clock.start(ms[0] / 1000.0);
  std::vector<double> times;
  for (std::size_t k = 1; k < ms.size(); ++k) times.push_back(clock.advance(ms[k] / 1000.0));
  CHECK(times[0] == (1017.0 - 1000.0) / 1000.0);
  CHECK(times[1] == (1033.0 - 1000.0) / 1000.0);
  CHECK(times[2] == (1050.0 - 1000.0) / 1000.0);
  CHECK(times[3] == 0.067);  // 5 s later: one period (17 ms) on
  CHECK(times[4] == 0.084);  // then the stream's own intervals again
  CHECK(times[5] == 0.101);  // restarted at 0: one period on
  CHECK(times[6] == 0.118);
  CHECK(clock.gaps() == 2);
  CHECK(clock.dt() == Approx(0.017).margin(1e-12));
}

TEST_CASE("MVN stream: a changed segment count publishes nothing until the body is whole",
          "[live]") {
  // A sender that streams 22 of the 23 body segments (the last, LeftToe, cut from every
  // datagram: item count and payload size patched as such a sender would write them): no
  // sample is whole, none is published and each counts as lost once whole samples come again.
  const Motion m = floatMotion(0.5, 60.0);
  const auto samples = datagramsOf(m, true);
  const auto cut = [](Datagram g) {
    const std::size_t item = g[5] == '2' && g[4] == '0' ? kMvnPoseItemSize : kMvnAngularItemSize;
    g.resize(g.size() - item);
    g[11] = std::uint8_t(g[11] - 1);
    const std::size_t payload = g.size() - kMvnHeaderSize;
    g[22] = std::uint8_t(payload >> 8);
    g[23] = std::uint8_t(payload & 0xff);
    return g;
  };
  MvnStreamDecoder decoder;
  for (std::size_t k = 0; k < 2; ++k)  // two whole samples: the stream is known
    for (const Datagram& g : samples[k]) feed(decoder, g);
  REQUIRE(decoder.statistics(0).samples == 2);
  for (std::size_t k = 2; k < 12; ++k)
    for (const Datagram& g : samples[k]) REQUIRE(feed(decoder, cut(g)) != MvnFeed::Frame);
  CHECK(decoder.statistics(0).samples == 2);
  for (std::size_t k = 12; k < samples.size(); ++k)
    for (const Datagram& g : samples[k]) feed(decoder, g);
  CHECK(decoder.statistics(0).samples == long(samples.size()) - 10);
  CHECK(decoder.statistics(0).lost == 10);
  CHECK(decoder.malformed() == 0);
}

TEST_CASE("MVN receiver: a burst of samples comes out in order", "[live]") {
  // 30 samples sent before the receiver reads any (a host that stalled for half a second):
  // next() hands every one over, in order, with its own time.
  MvnReceiver suit(UdpEndpoint::parse("127.0.0.1:0", "test"));
  const sockaddr_in to = UdpEndpoint{"127.0.0.1", suit.port()}.address(false);
  UdpSocket sender;
  const Motion m = floatMotion(0.5, 60.0);
  const auto samples = datagramsOf(m, true);
  for (const auto& sample : samples)
    for (const Datagram& g : sample) REQUIRE(sender.sendTo(to, g.data(), g.size()));
  suit.poll(std::chrono::milliseconds(200));
  HumanFrame frame(kMvnBodySegments);
  std::vector<double> times;
  while (suit.next(frame)) times.push_back(frame.time);
  REQUIRE(times.size() == samples.size());
  for (std::size_t k = 0; k < times.size(); ++k)
    CHECK(times[k] == std::llround(m.frames[k].time * 1000) / 1000.0);
  CHECK(suit.overruns() == 0);
}
