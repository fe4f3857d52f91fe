#pragma once
// Xsens MVN's real-time network streaming protocol, written: the datagrams MVN sends for one
// sample (io/mvn_stream.hpp reads them), for `retarget replay`, the tests and the fuzz seeds.
// Pose data (type 02: ID, position, scalar-first quaternion) and angular segment kinematics
// (type 22: ID, quaternion, angular velocity, angular acceleration sent as zero), each split
// into datagrams of at most `maxDatagram` bytes as MVN splits a sample too large for one, and
// the meta data (type 12) with the character's name. Values go as 32-bit floats, big-endian.

#include <algorithm>
#include <bit>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "retarget/core/error.hpp"
#include "retarget/io/motion.hpp"
#include "retarget/io/mvn_stream.hpp"

namespace retarget {

struct MvnSampleInfo {
  std::uint32_t sample = 0;    // sample counter
  std::uint32_t timeCode = 0;  // ms
  int character = 0;
};

class MvnDatagramWriter {
 public:
  /// `maxDatagram`: bytes per datagram at most (1472: a 1500-byte Ethernet MTU less the IP and
  /// UDP headers); at least the header and one item.
  explicit MvnDatagramWriter(std::size_t maxDatagram = 1472) : max_(maxDatagram) {
    if (max_ < kMvnHeaderSize + kMvnAngularItemSize || max_ > 65507)
      throw Error("MVN stream: a datagram of " + std::to_string(maxDatagram) +
                  " bytes cannot carry a segment");
    buffer_.resize(max_);
  }

  /// The 23 body segments of `frame` (MVN's order) as datagrams of `type` (PoseQuaternion or
  /// AngularKinematics), each handed to emit(const std::uint8_t*, std::size_t). Allocates
  /// nothing.
  template <class Emit>
  void write(MvnMessage type, const HumanFrame& frame, const MvnSampleInfo& info, Emit&& emit) {
    const bool pose = type == MvnMessage::PoseQuaternion;
    const std::size_t item = pose ? kMvnPoseItemSize : kMvnAngularItemSize;
    const int perDatagram = int((max_ - kMvnHeaderSize) / item);
    const int datagrams = (kMvnBodySegments + perDatagram - 1) / perDatagram;
    for (int d = 0; d < datagrams; ++d) {
      const int first = d * perDatagram;
      const int count = std::min(perDatagram, kMvnBodySegments - first);
      std::uint8_t* at = header(type, info, d, d + 1 == datagrams, count, count * item);
      for (int s = first; s < first + count; ++s) {
        const std::size_t i = std::size_t(s);
        const Quaternion& q = frame.orientations[i];
        at = u32(at, std::uint32_t(s + 1));
        if (pose) {
          const Vector3& p = frame.positions[i];
          at = f32(f32(f32(at, p.x()), p.y()), p.z());
        }
        at = f32(f32(f32(f32(at, q.w()), q.x()), q.y()), q.z());
        if (!pose) {
          const Vector3& w = frame.angularVelocities[i];
          at = f32(f32(f32(at, w.x()), w.y()), w.z());
          at = f32(f32(f32(at, 0.0), 0.0), 0.0);
        }
      }
      emit(buffer_.data(), std::size_t(at - buffer_.data()));
    }
  }

  /// The meta data datagram: "name:<name>\n" as the protocol's string.
  template <class Emit>
  void writeMetaData(std::string_view name, const MvnSampleInfo& info, Emit&& emit) {
    const std::size_t text = std::min(name.size() + 6, max_ - kMvnHeaderSize - 4);
    std::uint8_t* at = header(MvnMessage::MetaData, info, 0, true, 1, text + 4);
    at = u32(at, std::uint32_t(text));
    const std::string line = "name:" + std::string(name) + "\n";
    at = std::copy_n(line.begin(), text, at);
    emit(buffer_.data(), std::size_t(at - buffer_.data()));
  }

 private:
  std::uint8_t* header(MvnMessage type, const MvnSampleInfo& info, int index, bool last, int items,
                       std::size_t payload) {
    std::uint8_t* at = buffer_.data();
    const int t = int(type);
    const char id[6] = {'M', 'X', 'T', 'P', char('0' + t / 10), char('0' + t % 10)};
    at = std::copy_n(id, 6, at);
    at = u32(at, info.sample);
    *at++ = std::uint8_t(index | (last ? 0x80 : 0));
    *at++ = std::uint8_t(items);
    at = u32(at, info.timeCode);
    *at++ = std::uint8_t(info.character);
    *at++ = std::uint8_t(kMvnBodySegments);
    *at++ = 0;  // props
    *at++ = 0;  // finger segments
    *at++ = 0;  // reserved
    *at++ = 0;
    *at++ = std::uint8_t(payload >> 8);
    *at++ = std::uint8_t(payload & 0xff);
    return at;
  }
  static std::uint8_t* u32(std::uint8_t* at, std::uint32_t v) {
    *at++ = std::uint8_t(v >> 24);
    *at++ = std::uint8_t(v >> 16);
    *at++ = std::uint8_t(v >> 8);
    *at++ = std::uint8_t(v);
    return at;
  }
  static std::uint8_t* f32(std::uint8_t* at, double v) {
    return u32(at, std::bit_cast<std::uint32_t>(float(v)));
  }

  std::size_t max_;
  std::vector<std::uint8_t> buffer_;
};

/// For each of the 23 MVN segments, the motion's segment of that name, or, when the motion has
/// none (a BVH skeleton without L3 or T12, say), that of its nearest ancestor in MVN's tree
/// (mvnSegmentParents()), whose orientation and position it then takes. Throws when the motion
/// has no Pelvis (its segments were not recognised).
inline std::vector<int> mvnSegmentSources(const Motion& motion) {
  const std::vector<std::string>& names = mvnSegmentNames();
  std::vector<int> sources(names.size(), -1);
  for (std::size_t s = 0; s < names.size(); ++s) {
    sources[s] = motion.findSegment(names[s]);
    if (sources[s] < 0 && s > 0) sources[s] = sources[std::size_t(mvnSegmentParents()[s])];
  }
  if (sources[0] < 0)
    throw Error(motion.source + ": the motion has no segment 'Pelvis' (its skeleton was not " +
                "recognised): it cannot be sent as an MVN stream");
  return sources;
}

/// `in`'s segments as the 23 MVN segments, by mvnSegmentSources(); `out` sized by the caller
/// (HumanFrame(23)). Angular velocities absent from `in` are sent as zero.
inline void toMvnSegments(const HumanFrame& in, const std::vector<int>& sources, HumanFrame& out) {
  out.time = in.time;
  for (std::size_t s = 0; s < sources.size(); ++s) {
    const std::size_t i = std::size_t(sources[s]);
    out.orientations[s] = in.orientations[i];
    out.positions[s] = i < in.positions.size() ? in.positions[i] : Vector3::Zero();
    out.angularVelocities[s] =
        i < in.angularVelocities.size() ? in.angularVelocities[i] : Vector3::Zero();
  }
}

}  // namespace retarget
