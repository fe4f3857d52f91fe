// Reads the joint references `retarget stream --send HOST:PORT` sends, as a robot's controller
// would (the datagram's format: live/joint_datagram.hpp, docs/io.md), and prints them: a line
// per second (and one per datagram flagged held, recovering or jumped), a summary at the end.
//   retarget_joint_listener [ADDR:]PORT [--count N] [--idle SECONDS]
// It stops after N datagrams, after SECONDS without one once some came (default 3), or on
// Ctrl-C.

#include <retarget/live/joint_datagram.hpp>
#include <retarget/live/udp_socket.hpp>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

using namespace retarget;

namespace {
volatile std::sig_atomic_t stop = 0;
void onSignal(int) {
  stop = 1;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: retarget_joint_listener [ADDR:]PORT [--count N] [--idle S]\n");
    return 1;
  }
  long count = -1;
  double idle = 3.0;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--count")
      count = std::atol(argv[i + 1]);
    else if (flag == "--idle")
      idle = std::atof(argv[i + 1]);
  }
  try {
    UdpSocket socket;
    socket.bind(UdpEndpoint::parse(argv[1], "listen"));
    std::signal(SIGINT, onSignal);
    std::vector<std::uint8_t> buffer(65536);
    JointReferences r;
    long received = 0, refused = 0, held = 0, gaps = 0;
    std::uint32_t nextSequence = 0;
    auto last = std::chrono::steady_clock::now(), lastPrint = last;
    std::printf("listening for joint references on port %u\n", unsigned(socket.port()));
    while (!stop && (count < 0 || received < count)) {
      if (!socket.wait(std::chrono::milliseconds(100))) {
        if (received > 0 &&
            std::chrono::duration<double>(std::chrono::steady_clock::now() - last).count() > idle)
          break;
        continue;
      }
      const long n = socket.receive(buffer.data(), buffer.size());
      if (n < 0) continue;
      if (!decodeJointDatagram(buffer.data(), std::size_t(n), r)) {
        ++refused;
        continue;
      }
      last = std::chrono::steady_clock::now();
      if (received > 0 && r.sequence != nextSequence) ++gaps;
      nextSequence = r.sequence + 1;
      ++received;
      held += (r.flags & JointDatagramFlag::Held) != 0;
      const bool special = r.flags & (JointDatagramFlag::Recovering | JointDatagramFlag::Jumped);
      if (special || std::chrono::duration<double>(last - lastPrint).count() >= 1.0) {
        lastPrint = last;
        std::printf("t %8.3f s  #%u  %d joints  status %d%s%s%s  first joint %+.4f rad\n", r.time,
                    r.sequence, int(r.positions.size()), int(r.status),
                    r.flags & JointDatagramFlag::Held ? "  held" : "",
                    r.flags & JointDatagramFlag::Recovering ? "  recovering" : "",
                    r.flags & JointDatagramFlag::Jumped ? "  jumped" : "",
                    r.positions.size() ? r.positions[0] : 0.0);
      }
    }
    std::printf("received %ld joint datagrams (%ld held, %ld sequence gaps, %ld not ours)",
                received, held, gaps, refused);
    if (received > 0) std::printf(", the last at t = %.3f s", r.time);
    std::printf("\n");
    return received > 0 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "retarget_joint_listener: %s\n", e.what());
    return 1;
  }
}
