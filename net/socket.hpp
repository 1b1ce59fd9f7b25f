// The socket code that the planner service (remote/) and the live monitor's
// HTTP server (monitor/) share: a descriptor closed with its owner, a wait
// for readiness with a deadline, and a listening socket on HOST:PORT.
#pragma once

#include <chrono>
#include <string>

#include "diagnostics/unique_fd.hpp"

namespace marie::net {

// A socket descriptor, closed with its owner.
using Socket = UniqueFd;

// Waits until `fd` is ready for `events` (POLLIN, POLLOUT) or the deadline
// passes; true when it is ready. With `wakeFd` (readable once the waiter is
// to give up, such as an eventfd written at a stop), false as soon as that
// is readable too.
bool waitFor(int fd, short events, std::chrono::steady_clock::time_point deadline, int wakeFd = -1);

// A non-blocking socket listening on `host` (an address or a name of this
// machine) and `port` (0: a free one, which `boundPort` tells). On failure
// the socket is empty and `why` says what the system said.
Socket listenOn(const std::string& host, int port, int& boundPort, std::string& why);

}  // namespace marie::net
