#pragma once
// The time base of a live stream: each sample's time from its time code (whole milliseconds
// since MVN's clock started), counted from the first sample taken, so that a stream of a
// recording steps with the intervals `retarget run` steps the file with (the same doubles). A
// sample later than `maxGap` after the one before (the sender stopped, then resumed) or not
// later at all (the sender restarted its clock) is taken one period (the last interval) after
// it: a step after a gap moves the robot no further than one period's velocity limits allow.

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace retarget {

class StreamClock {
 public:
  explicit StreamClock(double maxGap = 0.25)
      : maxGapMs_(std::int64_t(std::llround(maxGap * 1000))) {}

  /// The first sample's time (seconds, as HumanFrame::time from the time code): time 0.
  void start(double sampleTime) {
    firstMs_ = std::llround(sampleTime * 1000.0);
    offsetMs_ = previousMs_ = periodMs_ = 0;
    dt_ = 0;
  }
  /// A later sample: its time from the first (s); dt() the step to it.
  double advance(double sampleTime) {
    std::int64_t ms = std::llround(sampleTime * 1000.0) - firstMs_ + offsetMs_;
    if (ms <= previousMs_ || ms - previousMs_ > maxGapMs_) {
      const std::int64_t step = std::max<std::int64_t>(periodMs_, 1);
      offsetMs_ += previousMs_ + step - ms;
      ms = previousMs_ + step;
      ++gaps_;
    } else {
      periodMs_ = ms - previousMs_;
    }
    const double t = double(ms) / 1000.0;
    dt_ = t - double(previousMs_) / 1000.0;
    previousMs_ = ms;
    return t;
  }
  double time() const { return double(previousMs_) / 1000.0; }  // the last sample's
  double dt() const { return dt_; }
  long gaps() const { return gaps_; }  // samples taken one period on (a gap, a restart)

 private:
  std::int64_t maxGapMs_, firstMs_ = 0, offsetMs_ = 0, previousMs_ = 0, periodMs_ = 0;
  double dt_ = 0;
  long gaps_ = 0;
};

}  // namespace retarget
