#pragma once
// StanceDetector: when does a human foot bear weight? From the foot segment's height above the
// lowest foot of the same frame and its speed, with hysteresis so that a foot does not chatter
// between stance and swing: it enters stance when it is low (< heightOn above the lowest foot)
// and slow (< speedOn), and leaves it when it is high (> heightOff) or fast (> speedOff).
// Heights are relative to the other foot, not to a floor, because mocap floors drift by
// centimetres over a take (measured on CMU 02_01: the stance ankle's height wanders by 4 cm).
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
      const double speed = started_[k] && dt > 0 ? (p - last_[k]).norm() / dt : 0.0;
      last_[k] = p;
      started_[k] = true;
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
  std::array<int, kMaxFeet> segments_;
  int feet_;
  StanceOptions options_;
  std::array<Vector3, kMaxFeet> last_{};
  std::array<bool, kMaxFeet> started_{}, stance_{true, true, true, true};
};

}  // namespace retarget
