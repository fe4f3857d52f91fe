#pragma once
// StanceDetector: when does a human foot bear weight? From the foot segment's height above the
// lowest foot of the same frame and its speed, with hysteresis so that a foot does not chatter
// between stance and swing: it enters stance when it is low (< heightOn above the lowest foot)
// and slow (< speedOn), and leaves it when it is high (> heightOff) or fast (> speedOff).
// Heights are relative to the other foot, not to a floor, because mocap floors drift by
// centimetres over a take (measured on CMU 02_01: the stance ankle's height wanders by 4 cm).
// The speed is taken over a window (50 ms by default), not between two frames: CMU takes repeat
// and jitter positions, so that the speed between consecutive frames of a foot at rest
// alternates between 0.1 and 0.8 m/s (measured on 05_14) and stance chattered.
// Recordings that carry contacts (MVNX footContacts) should use those instead.
//
// update() is noexcept and allocates nothing.

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "retarget/retargeting/human_frame.hpp"

namespace retarget {

struct StanceOptions {
  double heightOn = 0.03, heightOff = 0.06;  // m above the lowest foot
  double speedOn = 0.3, speedOff = 0.7;      // m/s
  double speedWindow = 0.05;                 // s: the speed is the mean over this long
};

class StanceDetector {
 public:
  static constexpr int kMaxFeet = 4;

  /// `segments[i]`: the human segment of foot i (an index into HumanFrame::positions).
  StanceDetector(std::array<int, kMaxFeet> segments, int feet, StanceOptions options = {})
      : segments_(segments), feet_(feet), options_(options) {}

  /// Takes one frame, dt after the previous one; returns whether any foot changed state.
  bool update(const HumanFrame& frame, double dt) noexcept {
    bool changed = false;
    double lowest = std::numeric_limits<double>::infinity();
    for (int i = 0; i < feet_; ++i) {
      const int seg = segments_[static_cast<std::size_t>(i)];
      if (seg >= 0 && seg < static_cast<int>(frame.positions.size()))
        lowest = std::min(lowest, frame.positions[static_cast<std::size_t>(seg)].z());
    }
    for (int i = 0; i < feet_; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      const int seg = segments_[k];
      if (seg < 0 || seg >= static_cast<int>(frame.positions.size())) continue;
      const Vector3& p = frame.positions[static_cast<std::size_t>(seg)];
      if (!p.allFinite()) continue;
      const double height = p.z() - lowest;
      const double speed = windowSpeed(k, p, dt);
      const bool before = stance_[k];
      if (stance_[k]) {
        if (height > options_.heightOff || speed > options_.speedOff) stance_[k] = false;
      } else if (height < options_.heightOn && speed < options_.speedOn) {
        stance_[k] = true;
      }
      changed = changed || stance_[k] != before;
    }
    return changed;
  }

  bool stance(int foot) const { return stance_[static_cast<std::size_t>(foot)]; }

 private:
  static constexpr int kHistory = 32;  // positions kept per foot (the window at up to 600 Hz)

  /// Mean speed of foot k over the last speedWindow seconds (or as far back as kept), with p
  /// its position now, dt after the previous frame; 0 on the first frame.
  double windowSpeed(std::size_t k, const Vector3& p, double dt) noexcept {
    History& h = history_[k];
    if (!(dt > 0.0) || !std::isfinite(dt)) dt = 0.0;
    // Age every kept sample by dt, then add p; the ring holds the newest at `head`.
    for (int j = 0; j < h.count; ++j) h.age[static_cast<std::size_t>(j)] += dt;
    h.head = (h.head + 1) % kHistory;
    h.position[static_cast<std::size_t>(h.head)] = p;
    h.age[static_cast<std::size_t>(h.head)] = 0.0;
    h.count = std::min(h.count + 1, kHistory);
    // The oldest sample within the window (the newest older one if none is within).
    int best = -1;
    for (int j = 1; j < h.count; ++j) {
      const int slot = (h.head - j + kHistory) % kHistory;
      best = slot;
      if (h.age[static_cast<std::size_t>(slot)] >= options_.speedWindow) break;
    }
    if (best < 0) return 0.0;
    const double age = h.age[static_cast<std::size_t>(best)];
    return age > 0.0 ? (p - h.position[static_cast<std::size_t>(best)]).norm() / age : 0.0;
  }

  struct History {
    std::array<Vector3, kHistory> position{};
    std::array<double, kHistory> age{};
    int head = -1, count = 0;
  };

  std::array<int, kMaxFeet> segments_;
  int feet_;
  StanceOptions options_;
  std::array<History, kMaxFeet> history_{};
  std::array<bool, kMaxFeet> stance_{true, true, true, true};
};

}  // namespace retarget
