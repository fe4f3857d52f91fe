#pragma once
// The joint references `retarget stream --send` gives another process, one UDP datagram per
// tick (docs/io.md, "The joint datagram"). Little-endian, doubles as IEEE 754 binary64:
//
//   offset  bytes  field
//        0      4  "RTJ1"
//        4      4  uint32 sequence number (one more per datagram)
//        8      8  float64 time, s (the stream's sample time, from its time code)
//       16      2  uint16 joint count n (the robot's independent joints, in URDF order)
//       18      1  uint8 flags (JointDatagramFlag)
//       19      1  uint8 status of the step (retarget::Status: 0 ok)
//       20     56  base pose px py pz qw qx qy qz (only when flags has FloatingBase)
//    20/76     8n  joint positions, rad or m
//              8n  joint velocities, rad/s or m/s
//
// encode and decode allocate nothing once the buffer and the vectors have their sizes.

#include <Eigen/Core>
#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <vector>

#include "retarget/lie/so3.hpp"
#include "retarget/retargeting/status.hpp"

namespace retarget {

struct JointDatagramFlag {
  static constexpr std::uint8_t FloatingBase = 1;  // the base pose follows the header
  static constexpr std::uint8_t Held = 2;  // no new sample: the stream is silent, posture held
  static constexpr std::uint8_t Recovering = 4;  // moving to a posture solved afresh (a jump)
  static constexpr std::uint8_t Jumped = 8;      // the stream jumped on this tick
};

struct JointReferences {
  std::uint32_t sequence = 0;
  double time = 0;
  std::uint8_t flags = 0;
  Status status = Status::Ok;
  Vector3 basePosition = Vector3::Zero();
  Quaternion baseOrientation = Quaternion::Identity();
  Eigen::VectorXd positions, velocities;
};

inline constexpr std::size_t kJointDatagramHeader = 20;

inline std::size_t jointDatagramSize(int joints, bool floatingBase) {
  return kJointDatagramHeader + (floatingBase ? 56 : 0) + 16 * std::size_t(joints);
}

namespace detail {
inline std::uint8_t* putLe(std::uint8_t* at, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) *at++ = std::uint8_t(v >> (8 * i));
  return at;
}
inline std::uint64_t getLe(const std::uint8_t* at, int bytes) {
  std::uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= std::uint64_t(at[i]) << (8 * i);
  return v;
}
inline std::uint8_t* putDouble(std::uint8_t* at, double v) {
  return putLe(at, std::bit_cast<std::uint64_t>(v), 8);
}
inline double getDouble(const std::uint8_t* at) {
  return std::bit_cast<double>(getLe(at, 8));
}
}  // namespace detail

/// Writes `r` into `buffer` (resized when too small); returns the datagram's size.
inline std::size_t encodeJointDatagram(const JointReferences& r,
                                       std::vector<std::uint8_t>& buffer) {
  const bool base = r.flags & JointDatagramFlag::FloatingBase;
  const int n = int(r.positions.size());
  const std::size_t size = jointDatagramSize(n, base);
  if (buffer.size() < size) buffer.resize(size);
  std::uint8_t* at = buffer.data();
  at = std::copy_n("RTJ1", 4, at);
  at = detail::putLe(at, r.sequence, 4);
  at = detail::putDouble(at, r.time);
  at = detail::putLe(at, std::uint64_t(n), 2);
  *at++ = r.flags;
  *at++ = std::uint8_t(r.status);
  if (base) {
    for (int i = 0; i < 3; ++i) at = detail::putDouble(at, r.basePosition[i]);
    for (const double q : {r.baseOrientation.w(), r.baseOrientation.x(), r.baseOrientation.y(),
                           r.baseOrientation.z()})
      at = detail::putDouble(at, q);
  }
  for (int i = 0; i < n; ++i) at = detail::putDouble(at, r.positions[i]);
  for (int i = 0; i < n; ++i)
    at = detail::putDouble(at, i < r.velocities.size() ? r.velocities[i] : 0.0);
  return size;
}

/// Reads a datagram into `r`; false (and `r` untouched) when it is not one or its size
/// disagrees with its joint count.
inline bool decodeJointDatagram(const std::uint8_t* data, std::size_t size, JointReferences& r) {
  if (size < kJointDatagramHeader || std::memcmp(data, "RTJ1", 4) != 0) return false;
  const int n = int(detail::getLe(data + 16, 2));
  const std::uint8_t flags = data[18];
  const bool base = flags & JointDatagramFlag::FloatingBase;
  if (size != jointDatagramSize(n, base)) return false;
  r.sequence = std::uint32_t(detail::getLe(data + 4, 4));
  r.time = detail::getDouble(data + 8);
  r.flags = flags;
  r.status = Status(data[19]);
  const std::uint8_t* at = data + kJointDatagramHeader;
  if (base) {
    for (int i = 0; i < 3; ++i) r.basePosition[i] = detail::getDouble(at + 8 * i);
    r.baseOrientation = Quaternion(detail::getDouble(at + 24), detail::getDouble(at + 32),
                                   detail::getDouble(at + 40), detail::getDouble(at + 48));
    at += 56;
  }
  r.positions.resize(n);
  r.velocities.resize(n);
  for (int i = 0; i < n; ++i) r.positions[i] = detail::getDouble(at + 8 * i);
  for (int i = 0; i < n; ++i) r.velocities[i] = detail::getDouble(at + 8 * (n + i));
  return true;
}

}  // namespace retarget
