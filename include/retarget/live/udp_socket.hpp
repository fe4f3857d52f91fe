#pragma once
// A non-blocking IPv4 UDP socket (POSIX), for the live stream in and the joint references out.
// Set-up (parsing an address, binding, resolving a destination) throws retarget::Error naming
// the address; receiving and sending afterwards neither throw nor allocate.

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>

#include "retarget/core/error.hpp"

namespace retarget {

/// An address and port, from "PORT", "HOST:PORT" or ":PORT".
struct UdpEndpoint {
  std::string host;  // empty: any local address (to listen) or this host (to send)
  std::uint16_t port = 0;

  /// Throws naming `what` (e.g. "--listen") when the text is not [HOST:]PORT.
  static UdpEndpoint parse(const std::string& text, const std::string& what) {
    UdpEndpoint e;
    const std::size_t colon = text.rfind(':');
    const std::string port = colon == std::string::npos ? text : text.substr(colon + 1);
    if (colon != std::string::npos) e.host = text.substr(0, colon);
    char* end = nullptr;
    const long value = std::strtol(port.c_str(), &end, 10);
    if (port.empty() || *end != '\0' || value < 0 || value > 65535)
      throw Error(what + ": expected [HOST:]PORT, got '" + text + "'");
    e.port = std::uint16_t(value);
    return e;
  }
  std::string text() const { return (host.empty() ? "*" : host) + ":" + std::to_string(port); }

  /// The IPv4 address (a name is resolved once, here).
  sockaddr_in address(bool listening) const {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    if (host.empty() || host == "*") {
      a.sin_addr.s_addr = htonl(listening ? INADDR_ANY : INADDR_LOOPBACK);
    } else if (inet_pton(AF_INET, host.c_str(), &a.sin_addr) != 1) {
      addrinfo hints{}, *found = nullptr;
      hints.ai_family = AF_INET;
      hints.ai_socktype = SOCK_DGRAM;
      if (getaddrinfo(host.c_str(), nullptr, &hints, &found) != 0 || !found)
        throw Error(text() + ": unknown host '" + host + "'");
      a.sin_addr = reinterpret_cast<const sockaddr_in*>(found->ai_addr)->sin_addr;
      freeaddrinfo(found);
    }
    return a;
  }
};

class UdpSocket {
 public:
  UdpSocket() {
    fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
    if (fd_ < 0) throw Error(std::string("UDP socket: ") + std::strerror(errno));
    ::fcntl(fd_, F_SETFL, ::fcntl(fd_, F_GETFL, 0) | O_NONBLOCK);
  }
  ~UdpSocket() {
    if (fd_ >= 0) ::close(fd_);
  }
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;
  UdpSocket(UdpSocket&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }

  /// Listens on `at` (port 0: a free one, see port()). `receiveBuffer`: bytes the kernel keeps
  /// for datagrams not yet read (a burst), when it allows as many.
  void bind(const UdpEndpoint& at, int receiveBuffer = 1 << 20) {
    const int yes = 1;
    ::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &receiveBuffer, sizeof receiveBuffer);
    const sockaddr_in a = at.address(true);
    if (::bind(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0)
      throw Error("cannot listen on " + at.text() + ": " + std::strerror(errno));
  }
  std::uint16_t port() const {
    sockaddr_in a{};
    socklen_t size = sizeof a;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &size);
    return ntohs(a.sin_port);
  }

  /// Waits until a datagram is there or `timeout` passed; whether one is.
  bool wait(std::chrono::microseconds timeout) const noexcept {
    pollfd p{fd_, POLLIN, 0};
    const int ms = int((timeout.count() + 999) / 1000);
    return ::poll(&p, 1, ms) > 0 && (p.revents & POLLIN);
  }
  /// One datagram into `buffer` (its size, which may exceed `capacity` when truncated: the
  /// kernel's MSG_TRUNC), or −1 when none is waiting.
  long receive(std::uint8_t* buffer, std::size_t capacity) const noexcept {
    const ssize_t n = ::recv(fd_, buffer, capacity, MSG_TRUNC);
    return n < 0 ? -1 : long(n);
  }
  /// Sends one datagram; whether the kernel took it.
  bool sendTo(const sockaddr_in& to, const std::uint8_t* data, std::size_t size) const noexcept {
    return ::sendto(fd_, data, size, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to) ==
           ssize_t(size);
  }
  int descriptor() const { return fd_; }

 private:
  int fd_ = -1;
};

}  // namespace retarget
