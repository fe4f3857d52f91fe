#pragma once
// An MVN stream received in a host's loop (docs/io.md, "Live: the MVN stream"): a UDP socket
// bound to an address and port, read without blocking, each datagram decoded as it comes
// (io/mvn_stream.hpp), the newest sample of the chosen character kept. No thread: the host
// calls poll() once per tick (or blocks in it until a datagram comes), then latest(frame) for
// the newest sample, or next(frame) for each sample in turn (a queue of the last kQueue).
//
//   MvnReceiver suit(UdpEndpoint::parse("9763", "--listen"));
//   HumanFrame frame(23);
//   for (;;) {                                   // the control loop
//     suit.poll(std::chrono::microseconds(500));  // what came since the last tick
//     if (suit.latest(frame)) { rt.setTargets(frame); rt.step(dt); }
//   }
//
// After construction, polling and taking frames into sized frames allocate nothing; polling
// throws nothing.

#include <chrono>
#include <cstdint>
#include <vector>

#include "retarget/io/mvn_stream.hpp"
#include "retarget/live/udp_socket.hpp"

namespace retarget {

struct MvnReceiverStatistics {
  long received = 0;   // datagrams read from the socket
  long foreign = 0;    // not of the protocol (other traffic on the port)
  long malformed = 0;  // of the protocol but rejected: truncated, inconsistent, NaN, non-unit q
  long oversized = 0;  // longer than the receive buffer (cut by the kernel): rejected
  MvnStreamStatistics character;  // the chosen character's (samples, lost, late, ...)
  double age = -1;  // seconds since the chosen character's newest sample arrived (−1: none yet)
};

class MvnReceiver {
 public:
  /// Binds at once: throws retarget::Error naming the address when it cannot. `character`: the
  /// MVN character ID to follow (−1: the first that sends).
  explicit MvnReceiver(const UdpEndpoint& listen, MvnStreamOptions options = {}, int character = -1)
      : decoder_(options),
        buffer_(65536),
        queue_(kQueue, HumanFrame(kMvnBodySegments)),
        wanted_(character) {
    socket_.bind(listen);
  }

  static constexpr std::size_t kQueue = 32;  // samples kept for next()

  std::uint16_t port() const { return socket_.port(); }

  /// Reads every datagram waiting, first waiting up to `timeout` for one when none is; returns
  /// how many new samples of the chosen character came.
  int poll(std::chrono::microseconds timeout = std::chrono::microseconds(0)) noexcept {
    if (timeout.count() > 0 && !socket_.wait(timeout)) return 0;
    int frames = 0;
    for (;;) {
      const long n = socket_.receive(buffer_.data(), buffer_.size());
      if (n < 0) break;
      ++received_;
      if (std::size_t(n) > buffer_.size()) {
        ++oversized_;
        continue;
      }
      if (decoder_.feed(buffer_.data(), std::size_t(n)) == MvnFeed::Frame) frames += taken();
    }
    return frames;
  }

  /// Copies the chosen character's newest sample into `frame` (sized HumanFrame(23), or sized
  /// by the first copy: no allocation after); whether it is one not taken before.
  bool latest(HumanFrame& frame) {
    if (wanted_ < 0 || !decoder_.hasFrame(wanted_)) return false;
    frame = decoder_.frame(wanted_);
    const bool fresh = queued_ > 0;
    queued_ = 0;
    return fresh;
  }

  /// The oldest sample not yet taken (in the order they came), into `frame`; false when none
  /// is waiting. Samples beyond kQueue not taken in time are dropped, oldest first (overruns()).
  bool next(HumanFrame& frame) {
    if (queued_ == 0) return false;
    frame = queue_[(head_ + kQueue - queued_) % kQueue];
    --queued_;
    return true;
  }
  long overruns() const { return overruns_; }

  /// Publishes the chosen character's waiting sample, if its orientations are in (a part of it
  /// lost while the sender is silent).
  bool flush() noexcept { return wanted_ >= 0 && decoder_.flush(wanted_) && taken() > 0; }

  MvnReceiverStatistics statistics() const {
    MvnReceiverStatistics s;
    s.received = received_;
    s.foreign = decoder_.foreign();
    s.malformed = decoder_.malformed();
    s.oversized = oversized_;
    if (wanted_ >= 0 && decoder_.hasFrame(wanted_)) {
      s.character = decoder_.statistics(wanted_);
      s.age = std::chrono::duration<double>(std::chrono::steady_clock::now() - arrival_).count();
    }
    return s;
  }

  /// The character followed (−1: none has sent yet).
  int character() const { return wanted_; }
  const MvnStreamDecoder& decoder() const { return decoder_; }

 private:
  /// The samples the last feed published, when of the chosen character, into the queue.
  int taken() {
    if (wanted_ < 0) wanted_ = decoder_.lastCharacter();
    if (decoder_.lastCharacter() != wanted_) return 0;
    const int frames = decoder_.framesInLastFeed();
    if (frames == 2) push(decoder_.previousFrame(wanted_));
    push(decoder_.frame(wanted_));
    arrival_ = std::chrono::steady_clock::now();
    return frames;
  }
  void push(const HumanFrame& f) {
    queue_[head_] = f;  // sized alike: no allocation
    head_ = (head_ + 1) % kQueue;
    if (queued_ == kQueue)
      ++overruns_;
    else
      ++queued_;
  }

  UdpSocket socket_;
  MvnStreamDecoder decoder_;
  std::vector<std::uint8_t> buffer_;
  std::vector<HumanFrame> queue_;  // a ring: the newest at head_ − 1
  std::size_t head_ = 0, queued_ = 0;
  int wanted_;
  long received_ = 0, oversized_ = 0, overruns_ = 0;
  std::chrono::steady_clock::time_point arrival_{};
};

}  // namespace retarget
