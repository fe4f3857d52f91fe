#pragma once
// Xsens MVN's real-time network streaming protocol, read (docs/io.md, "Live: the MVN stream").
// MVN Analyze/Animate sends each sample of a character as UDP datagrams of a 24-byte header
// ("MXTP" and a two-digit message type, the sample counter, a datagram counter whose top bit
// marks the sample's last datagram, the item count, a time code in ms, the character ID, the
// payload size) and items, all big-endian. This decoder takes datagrams as they come, in any
// order, from any number of characters, and publishes one HumanFrame per sample:
//  - orientations (and positions) from "Pose data (Quaternion)" (type 02, 32 bytes per segment:
//    ID, position, scalar-first quaternion), or from "Angular Segment Kinematics" (type 22, 44
//    bytes: ID, quaternion, angular velocity, angular acceleration) when no pose is streamed;
//  - angular velocities from type 22 when streamed, else by differences on SO(3) between
//    consecutive samples (the interval from the sample counters and the stream's mean period);
//  - the 23 body segments in MVNX's order (mvnSegmentNames(): segment ID − 1), MVN's Z-up world;
//    props and finger segments (IDs above 23) are skipped.
// A sample is published when every part the stream carries has arrived (both types, all of its
// split datagrams), or, when a part is lost, as soon as a newer sample begins (counted as
// incomplete); a character's first sample when the second begins (which parts the stream
// carries is learnt from the first). Datagrams of a sample older than the newest are late
// (reordered) and dropped. Sample counter gaps count as lost samples; a counter far behind the
// newest is a sender that restarted. Everything is sized at construction: feeding a datagram
// allocates nothing and throws nothing.

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string_view>
#include <vector>

#include "retarget/lie/so3.hpp"
#include "retarget/retargeting/human_frame.hpp"

namespace retarget {

inline constexpr unsigned kMvnDefaultPort = 9763;
inline constexpr std::size_t kMvnHeaderSize = 24;
inline constexpr int kMvnBodySegments = 23;

/// The message types of the protocol (the two digits after "MXTP").
enum class MvnMessage : int {
  PoseEuler = 1,
  PoseQuaternion = 2,
  PointPositions = 3,
  PoseUnity = 5,
  MetaData = 12,
  Scale = 13,
  JointAngles = 20,
  LinearKinematics = 21,
  AngularKinematics = 22,
  TrackerKinematics = 23,
  CenterOfMass = 24,
  TimeCode = 25,
};

/// Bytes per item of the two decoded types.
inline constexpr std::size_t kMvnPoseItemSize = 32;
inline constexpr std::size_t kMvnAngularItemSize = 44;

struct MvnHeader {
  int type = 0;              // the message type
  std::uint32_t sample = 0;  // sample counter
  int datagramIndex = 0;     // this datagram's index within its sample (0-based)
  bool lastDatagram = true;  // the sample's last datagram
  int items = 0;
  std::uint32_t timeCode = 0;  // ms since MVN's clock started
  int character = 0;
  int bodySegments = 0, props = 0, fingerSegments = 0;  // 0 from senders older than MVN 2019
  int payloadSize = 0;
};

namespace detail {
inline std::uint32_t mvnU32(const std::uint8_t* p) {
  return std::uint32_t(p[0]) << 24 | std::uint32_t(p[1]) << 16 | std::uint32_t(p[2]) << 8 |
         std::uint32_t(p[3]);
}
inline double mvnF32(const std::uint8_t* p) {
  return double(std::bit_cast<float>(mvnU32(p)));
}
}  // namespace detail

enum class MvnHeaderCheck { Ok, Foreign, Malformed };

/// Reads the header of a datagram: Foreign when it is not the protocol's ("MXTP" and two
/// digits), Malformed when it is but is truncated or its payload size disagrees with its size.
inline MvnHeaderCheck parseMvnHeader(const std::uint8_t* data, std::size_t size,
                                     MvnHeader& h) noexcept {
  const auto digit = [](std::uint8_t c) { return c >= '0' && c <= '9'; };
  if (size < 6 || std::memcmp(data, "MXTP", 4) != 0 || !digit(data[4]) || !digit(data[5]))
    return MvnHeaderCheck::Foreign;
  if (size < kMvnHeaderSize) return MvnHeaderCheck::Malformed;
  h.type = (data[4] - '0') * 10 + (data[5] - '0');
  h.sample = detail::mvnU32(data + 6);
  h.datagramIndex = data[10] & 0x7f;
  h.lastDatagram = (data[10] & 0x80) != 0;
  h.items = data[11];
  h.timeCode = detail::mvnU32(data + 12);
  h.character = data[16];
  h.bodySegments = data[17];
  h.props = data[18];
  h.fingerSegments = data[19];
  h.payloadSize = int(data[22]) << 8 | int(data[23]);
  if (std::size_t(h.payloadSize) != size - kMvnHeaderSize) return MvnHeaderCheck::Malformed;
  return MvnHeaderCheck::Ok;
}

struct MvnStreamOptions {
  // Metres per streamed position unit: MVN 2018 and later stream metres; 0.01 for a sender
  // that streams centimetres (the protocol document's older revisions say cm).
  double positionScale = 1.0;
  int maxCharacters = 4;              // characters tracked at once; datagrams of more are ignored
  double quaternionTolerance = 1e-3;  // | |q| − 1 | beyond this: the datagram is malformed
  // A sample counter this far behind the newest, or a time code this far (ms) behind, is a
  // sender that restarted (a new take, MVN or a replay restarted), not a late datagram: on a
  // network a datagram overtaken by a few others is late by a few milliseconds.
  std::uint32_t restartWindow = 64;
  std::uint32_t restartMilliseconds = 500;
  // Samples in a row without a part the stream carried (type 02 or 22) before the decoder
  // stops waiting for that part.
  int missingPartLimit = 8;
};

/// Per character (or summed over them): what the decoder saw and did.
struct MvnStreamStatistics {
  long datagrams = 0;   // protocol datagrams taken (well formed, this character)
  long ignored = 0;     // well formed but of a type not decoded (Euler, joint angles, ...)
  long late = 0;        // datagrams of a sample older than a newer one already begun: dropped
  long samples = 0;     // frames published
  long lost = 0;        // samples never published (sample counter gaps, unfinished samples)
  long incomplete = 0;  // samples published without one of their parts (its datagram lost)
  long restarts = 0;    // sample counter restarted (the sender restarted)
  long duplicates = 0;  // a datagram of the sample already received
  void add(const MvnStreamStatistics& o) {
    datagrams += o.datagrams, ignored += o.ignored, late += o.late, samples += o.samples;
    lost += o.lost, incomplete += o.incomplete, restarts += o.restarts;
    duplicates += o.duplicates;
  }
};

/// What one datagram did.
enum class MvnFeed {
  Frame,      // a sample was published (frame(lastCharacter()) is new)
  Partial,    // taken; its sample waits for more datagrams
  Ignored,    // a type not decoded, meta data, or a character beyond maxCharacters
  Late,       // of an older sample than one begun: dropped
  Foreign,    // not the protocol's
  Malformed,  // the protocol's, but truncated, inconsistent or with non-finite values
};

class MvnStreamDecoder {
 public:
  explicit MvnStreamDecoder(MvnStreamOptions options = {})
      : options_(options), characters_(std::size_t(std::max(1, options.maxCharacters))) {}

  MvnFeed feed(const std::uint8_t* data, std::size_t size) noexcept {
    framesInFeed_ = 0;
    MvnHeader h;
    switch (parseMvnHeader(data, size, h)) {
      case MvnHeaderCheck::Foreign:
        ++foreign_;
        return MvnFeed::Foreign;
      case MvnHeaderCheck::Malformed:
        ++malformed_;
        return MvnFeed::Malformed;
      case MvnHeaderCheck::Ok:
        break;
    }
    Character* c = character(h.character);
    const bool decoded =
        h.type == int(MvnMessage::PoseQuaternion) || h.type == int(MvnMessage::AngularKinematics);
    if (decoded && !itemsFit(h)) {
      ++malformed_;
      return MvnFeed::Malformed;
    }
    if (!c) {
      ++ignoredCharacters_;
      return MvnFeed::Ignored;
    }
    if (h.type == int(MvnMessage::MetaData)) {
      readMetaData(*c, data + kMvnHeaderSize, std::size_t(h.payloadSize));
      ++c->stats.datagrams;
      ++c->stats.ignored;
      return MvnFeed::Ignored;
    }
    if (!decoded) {
      ++c->stats.datagrams;
      ++c->stats.ignored;
      c->lastIgnoredType = h.type;
      return MvnFeed::Ignored;
    }
    if (!itemsValid(h, data + kMvnHeaderSize)) {
      ++malformed_;
      return MvnFeed::Malformed;
    }
    ++c->stats.datagrams;
    return take(*c, h, data + kMvnHeaderSize);
  }

  /// Publishes a character's waiting sample when its orientations are all in (a part lost at
  /// the end of a stream, or a host that will not wait for the next sample); whether it did.
  bool flush(int characterId) noexcept {
    framesInFeed_ = 0;
    Character* c = find(characterId);
    return c && c->pending.active && publishPending(*c);
  }

  /// Characters seen, in the order they first sent; their IDs.
  int characterCount() const {
    int n = 0;
    for (const Character& c : characters_) n += c.used;
    return n;
  }
  int characterId(int index) const { return characters_[std::size_t(index)].id; }
  /// The character of the last MvnFeed::Frame.
  int lastCharacter() const { return lastCharacter_; }
  /// Samples the last feed published: 2 when a datagram both ended a sample that lost a part
  /// (or a character's first) and completed its own; the older is then previousFrame().
  int framesInLastFeed() const { return framesInFeed_; }

  bool hasFrame(int characterId) const {
    const Character* c = find(characterId);
    return c && c->published;
  }
  /// The newest published frame of a character (time: its time code, in seconds).
  const HumanFrame& frame(int characterId) const { return find(characterId)->frame; }
  /// The frame published before it.
  const HumanFrame& previousFrame(int characterId) const { return find(characterId)->previous; }
  std::uint32_t sampleCounter(int characterId) const { return find(characterId)->newest; }
  /// Whether the character's stream carries angular velocities (type 22).
  bool streamsAngularVelocity(int characterId) const {
    const Character* c = find(characterId);
    return c && c->expects[1];
  }
  /// The type of the last datagram of a type not decoded (0: none): for a host to say "the
  /// stream sends Euler poses; choose quaternions in MVN's network streamer".
  int lastIgnoredType(int characterId) const {
    const Character* c = find(characterId);
    return c ? c->lastIgnoredType : 0;
  }
  /// The character's name from the stream's meta data (empty until one came).
  std::string_view name(int characterId) const {
    const Character* c = find(characterId);
    return c ? std::string_view(c->name.data(), c->nameLength) : std::string_view();
  }

  const MvnStreamStatistics& statistics(int characterId) const { return find(characterId)->stats; }
  /// Summed over the characters.
  MvnStreamStatistics statistics() const {
    MvnStreamStatistics s;
    for (const Character& c : characters_)
      if (c.used) s.add(c.stats);
    return s;
  }
  long foreign() const { return foreign_; }      // datagrams not of the protocol
  long malformed() const { return malformed_; }  // protocol datagrams rejected
  long ignoredCharacters() const { return ignoredCharacters_; }

 private:
  // One part of a sample: the datagrams of one type (a bit per datagram index).
  struct Part {
    std::array<std::uint64_t, 2> received{};
    int last = -1;  // index of the datagram marked last (-1: not yet)
    bool any() const { return received[0] != 0 || received[1] != 0; }
    bool complete() const {
      if (last < 0) return false;
      for (int i = 0; i <= last; ++i)
        if (!(received[std::size_t(i / 64)] >> (i % 64) & 1u)) return false;
      return true;
    }
  };
  struct Pending {
    bool active = false;
    std::uint32_t sample = 0, timeCode = 0;
    std::array<Part, 2> parts;                            // type 02, type 22
    std::uint32_t oriented = 0, placed = 0, turning = 0;  // a bit per segment
    HumanFrame frame{kMvnBodySegments};
  };
  struct Character {
    bool used = false;
    int id = -1;
    Pending pending;
    HumanFrame frame{kMvnBodySegments};     // the newest published
    HumanFrame previous{kMvnBodySegments};  // the one before
    bool published = false;
    std::uint32_t newest = 0, newestTimeCode = 0;  // its sample counter and time code
    // The stream's period: time code and counter of the first sample since a (re)start.
    std::uint32_t firstSample = 0, firstTimeCode = 0;
    std::array<bool, 2> expects{};  // the parts the stream carries
    std::array<int, 2> missing{};   // samples in a row published without that part
    int lastIgnoredType = 0;
    std::array<char, 64> name{};
    std::size_t nameLength = 0;
    MvnStreamStatistics stats;
  };
  static constexpr std::uint32_t kAllSegments = (1u << kMvnBodySegments) - 1;

  Character* find(int id) {
    for (Character& c : characters_)
      if (c.used && c.id == id) return &c;
    return nullptr;
  }
  const Character* find(int id) const {
    for (const Character& c : characters_)
      if (c.used && c.id == id) return &c;
    return nullptr;
  }
  Character* character(int id) {
    if (Character* c = find(id)) return c;
    for (Character& c : characters_)
      if (!c.used) {
        c.used = true;
        c.id = id;
        return &c;
      }
    return nullptr;
  }

  static std::size_t itemSize(int type) {
    return type == int(MvnMessage::PoseQuaternion) ? kMvnPoseItemSize : kMvnAngularItemSize;
  }
  static bool itemsFit(const MvnHeader& h) {
    return std::size_t(h.payloadSize) == std::size_t(h.items) * itemSize(h.type);
  }

  /// Every item's segment ID positive and its numbers finite, body quaternions of unit norm.
  bool itemsValid(const MvnHeader& h, const std::uint8_t* items) const {
    const std::size_t size = itemSize(h.type);
    const int floats = int(size / 4) - 1;
    for (int k = 0; k < h.items; ++k) {
      const std::uint8_t* item = items + std::size_t(k) * size;
      const std::uint32_t id = detail::mvnU32(item);
      if (id == 0) return false;
      for (int f = 0; f < floats; ++f)
        if (!std::isfinite(detail::mvnF32(item + 4 + 4 * f))) return false;
      if (id > std::uint32_t(kMvnBodySegments)) continue;
      const std::uint8_t* q = item + (h.type == int(MvnMessage::PoseQuaternion) ? 16 : 4);
      double norm2 = 0;
      for (int i = 0; i < 4; ++i) norm2 += detail::mvnF32(q + 4 * i) * detail::mvnF32(q + 4 * i);
      if (!(std::abs(std::sqrt(norm2) - 1.0) <= options_.quaternionTolerance)) return false;
    }
    return true;
  }

  MvnFeed take(Character& c, const MvnHeader& h, const std::uint8_t* items) {
    const int part = h.type == int(MvnMessage::PoseQuaternion) ? 0 : 1;
    c.expects[std::size_t(part)] = true;
    Pending& p = c.pending;
    bool publishedOlder = false;
    if (p.active && h.sample != p.sample) {
      if (isOlder(c, h, p.sample)) {
        ++c.stats.late;
        return MvnFeed::Late;
      }
      publishedOlder = publishPending(c);  // a newer sample begins: the waiting one as it is
    }
    if (!p.active) {
      if (c.published && !isRestart(c, h.sample, h.timeCode) && !isNewer(h.sample, c.newest)) {
        ++c.stats.late;
        return MvnFeed::Late;
      }
      begin(c, h);
    }
    Part& slot = p.parts[std::size_t(part)];
    std::uint64_t& word = slot.received[std::size_t(h.datagramIndex / 64)];
    const std::uint64_t bit = std::uint64_t(1) << (h.datagramIndex % 64);
    if (word & bit) {
      ++c.stats.duplicates;
      return publishedOlder ? MvnFeed::Frame : MvnFeed::Partial;
    }
    word |= bit;
    if (h.lastDatagram) slot.last = h.datagramIndex;
    readItems(p, part, h.items, items);
    bool complete = true;
    for (int i = 0; i < 2; ++i)
      if (c.expects[std::size_t(i)] && !p.parts[std::size_t(i)].complete()) complete = false;
    // The first sample waits for the next to begin: until then the parts the stream carries
    // are not known.
    if (complete && c.published && publishPending(c)) return MvnFeed::Frame;
    return publishedOlder ? MvnFeed::Frame : MvnFeed::Partial;
  }

  /// Sample counters compared modulo 2³²; a counter far behind is a restart, not an old one.
  static bool isNewer(std::uint32_t a, std::uint32_t b) {
    return a != b && std::uint32_t(a - b) < 0x80000000u;
  }
  bool isRestart(const Character& c, std::uint32_t sample, std::uint32_t timeCode) const {
    if (isNewer(sample, c.newest)) return false;
    const double behind = double(c.newestTimeCode) - double(timeCode);
    return std::uint32_t(c.newest - sample) > options_.restartWindow ||
           behind > double(options_.restartMilliseconds);
  }
  bool isOlder(const Character& c, const MvnHeader& h, std::uint32_t pending) const {
    return isNewer(pending, h.sample) && !isRestart(c, h.sample, h.timeCode);
  }

  void begin(Character& c, const MvnHeader& h) {
    Pending& p = c.pending;
    p.active = true;
    p.sample = h.sample;
    p.timeCode = h.timeCode;
    p.parts = {};
    p.oriented = p.placed = p.turning = 0;
  }

  void readItems(Pending& p, int part, int count, const std::uint8_t* items) {
    const std::size_t size =
        itemSize(part == 0 ? int(MvnMessage::PoseQuaternion) : int(MvnMessage::AngularKinematics));
    for (int k = 0; k < count; ++k) {
      const std::uint8_t* item = items + std::size_t(k) * size;
      const std::uint32_t id = detail::mvnU32(item);
      if (id > std::uint32_t(kMvnBodySegments)) continue;  // props and fingers
      const std::size_t s = id - 1;
      const std::uint32_t bit = 1u << s;
      const std::uint8_t* q = item + (part == 0 ? 16 : 4);
      // Orientations from the pose when it is streamed (the two agree), else from type 22.
      if (part == 0 || !(p.placed & bit)) {
        p.frame.orientations[s] = Quaternion(detail::mvnF32(q), detail::mvnF32(q + 4),
                                             detail::mvnF32(q + 8), detail::mvnF32(q + 12))
                                      .normalized();
        p.oriented |= bit;
      }
      if (part == 0) {
        p.frame.positions[s] =
            options_.positionScale *
            Vector3(detail::mvnF32(item + 4), detail::mvnF32(item + 8), detail::mvnF32(item + 12));
        p.placed |= bit;
      } else {
        p.frame.angularVelocities[s] = Vector3(detail::mvnF32(item + 20), detail::mvnF32(item + 24),
                                               detail::mvnF32(item + 28));
        p.turning |= bit;
      }
    }
  }

  /// The waiting sample as the newest frame, if its orientations are all in; else it is
  /// dropped (lost). Counts the samples skipped since the newest as lost.
  bool publishPending(Character& c) {
    Pending& p = c.pending;
    p.active = false;
    if (p.oriented != kAllSegments) return false;
    const bool restart = c.published && isRestart(c, p.sample, p.timeCode);
    if (restart) ++c.stats.restarts;
    if (c.published && !restart) c.stats.lost += long(std::uint32_t(p.sample - c.newest) - 1);
    if (!c.published || restart) {
      c.firstSample = p.sample;
      c.firstTimeCode = p.timeCode;
    }
    bool partial = false;
    for (int i = 0; i < 2; ++i) {
      if (!c.expects[std::size_t(i)]) continue;
      if (p.parts[std::size_t(i)].complete()) {
        c.missing[std::size_t(i)] = 0;
      } else {
        partial = true;
        if (++c.missing[std::size_t(i)] >= options_.missingPartLimit)
          c.expects[std::size_t(i)] = false;  // the stream stopped sending it
      }
    }
    c.stats.incomplete += partial;
    HumanFrame& f = c.frame;
    c.previous = f;  // sized alike: no allocation
    const double dt = interval(c, p);
    for (int s = 0; s < kMvnBodySegments; ++s) {
      const std::uint32_t bit = 1u << s;
      const std::size_t i = std::size_t(s);
      if (p.placed & bit) f.positions[i] = p.frame.positions[i];  // else the last known
      if (p.turning & bit) {
        f.angularVelocities[i] = p.frame.angularVelocities[i];
      } else if (c.published && !restart && dt > 0) {
        f.angularVelocities[i] = log(p.frame.orientations[i].toRotationMatrix() *
                                     f.orientations[i].toRotationMatrix().transpose()) /
                                 dt;
      } else {
        f.angularVelocities[i].setZero();
      }
      f.orientations[i] = p.frame.orientations[i];
    }
    f.time = p.timeCode / 1000.0;
    c.newest = p.sample;
    c.newestTimeCode = p.timeCode;
    c.published = true;
    ++c.stats.samples;
    lastCharacter_ = c.id;
    ++framesInFeed_;
    return true;
  }

  /// Seconds between the newest frame and the waiting sample: their counter difference times
  /// the stream's mean period since its first sample (time codes are whole milliseconds, too
  /// coarse for one interval at 240 Hz), or the time codes' difference early on.
  double interval(const Character& c, const Pending& p) const {
    if (!c.published) return 0.0;
    const std::uint32_t samples = p.sample - c.firstSample;
    const double span = (double(p.timeCode) - double(c.firstTimeCode)) / 1000.0;
    const double steps = double(std::uint32_t(p.sample - c.newest));
    if (samples >= 10 && span > 0) return steps * span / double(samples);
    return (double(p.timeCode) - double(c.frame.time * 1000.0)) / 1000.0;
  }

  /// Meta data (type 12): "tag:value" lines, the name kept. The text may come as the
  /// protocol's string (a 32-bit length first) or bare.
  static void readMetaData(Character& c, const std::uint8_t* text, std::size_t size) {
    if (size >= 4 && detail::mvnU32(text) == size - 4) text += 4, size -= 4;
    const std::string_view all(reinterpret_cast<const char*>(text), size);
    std::size_t at = 0;
    while (at < all.size()) {
      std::size_t end = all.find('\n', at);
      if (end == std::string_view::npos) end = all.size();
      std::string_view line = all.substr(at, end - at);
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      if (line.substr(0, 5) == "name:") {
        const std::string_view value = line.substr(5);
        c.nameLength = std::min(value.size(), c.name.size());
        std::memcpy(c.name.data(), value.data(), c.nameLength);
      }
      at = end + 1;
    }
  }

  MvnStreamOptions options_;
  std::vector<Character> characters_;
  long foreign_ = 0, malformed_ = 0, ignoredCharacters_ = 0;
  int lastCharacter_ = -1, framesInFeed_ = 0;
};

}  // namespace retarget
