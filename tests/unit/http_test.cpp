// The live monitor's HTTP/1.1 server (docs/monitor.md, "The HTTP side"):
// its request parser case by case, then the server over loopback: keep-alive,
// Connection: close, timeouts, the connection limit, streams and the stop.
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>

#include <doctest/doctest.h>

#include "loopback.hpp"
#include "monitor/http.hpp"

namespace marie::monitor::http {
namespace {

using Status = Parsed::Status;

Parsed parse(std::string_view bytes, Limits limits = {}) {
  return parseRequest(bytes, limits);
}

int errorOf(std::string_view bytes, Limits limits = {}) {
  Parsed p = parse(bytes, limits);
  if (p.status != Status::Error) return 0;
  CHECK(!p.error.empty());
  return p.errorStatus;
}

void sendText(int fd, std::string_view text) {
  REQUIRE(::send(fd, text.data(), text.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(text.size()));
}

// What the server sends until it closes, or until `until` appears; at most
// 30 s (a generous deadline, not a measure).
std::string readUntil(int fd, std::string_view until = {}) {
  std::string got;
  auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  char buffer[4096];
  while (std::chrono::steady_clock::now() < deadline) {
    if (!until.empty() && got.find(until) != std::string::npos) break;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 100) <= 0) continue;
    ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    if (n <= 0) break;
    got.append(buffer, static_cast<std::size_t>(n));
  }
  return got;
}

// A server whose handler echoes the request, and streams on /stream.
struct EchoServer {
  explicit EchoServer(ServerOptions options = {})
      : server(
            [this](const Request& r) {
              ++requests;
              if (r.path == "/throw") throw std::runtime_error("broken");
              Response answer = textResponse(
                  200, r.method + " " + r.path + " do=" + r.param("do") + " body=" + r.body + "\n");
              if (r.path == "/stream") {
                answer.stream = [this](Stream& s) {
                  // Until the peer goes or the server stops.
                  while (s.write("data: x\n\n")) ++chunks;
                  return false;
                };
              }
              return answer;
            },
            options) {
    std::string why;
    REQUIRE(server.listen("127.0.0.1", 0, why));
  }
  std::atomic<int> requests{0};
  std::atomic<long> chunks{0};
  Server server;
};

}  // namespace

TEST_CASE("http parser: a whole GET, and each of its prefixes is incomplete") {
  const std::string text =
      "GET /api/state?x=1 HTTP/1.1\r\nHost: 127.0.0.1\r\nAccept:  text/html \r\n\r\n";
  Parsed p = parse(text);
  REQUIRE(p.status == Status::Complete);
  CHECK(p.consumed == text.size());
  CHECK(p.request.method == "GET");
  CHECK(p.request.path == "/api/state");
  CHECK(p.request.query == "x=1");
  CHECK(p.request.header("host") == "127.0.0.1");
  CHECK(p.request.header("accept") == "text/html");  // names in lower case, values trimmed
  CHECK(p.request.keepAlive);
  // As if it came in many small writes: every prefix waits for more.
  for (std::size_t n = 0; n < text.size(); ++n) {
    CHECK_MESSAGE(parse(text.substr(0, n)).status == Status::Incomplete, n);
  }
}

TEST_CASE("http parser: pipelined requests, bare line feeds, empty lines first") {
  std::string two = "GET /a HTTP/1.1\r\n\r\nGET /b HTTP/1.1\r\n\r\n";
  Parsed first = parse(two);
  REQUIRE(first.status == Status::Complete);
  CHECK(first.request.path == "/a");
  Parsed second = parse(std::string_view(two).substr(first.consumed));
  REQUIRE(second.status == Status::Complete);
  CHECK(second.request.path == "/b");

  Parsed lf = parse("\r\n\nGET /c HTTP/1.1\nHost: x\n\n");
  REQUIRE(lf.status == Status::Complete);
  CHECK(lf.request.path == "/c");
  CHECK(lf.request.header("host") == "x");

  Parsed absolute = parse("GET http://127.0.0.1:8080/api/state HTTP/1.1\r\n\r\n");
  REQUIRE(absolute.status == Status::Complete);
  CHECK(absolute.request.path == "/api/state");
  CHECK(parse("GET /a%20b HTTP/1.1\r\n\r\n").request.path == "/a b");
}

TEST_CASE("http parser: a POST's body and the `do` parameter, from the query or a form") {
  std::string post = "POST /api/control?do=step HTTP/1.1\r\nContent-Length: 0\r\n\r\n";
  Parsed p = parse(post);
  REQUIRE(p.status == Status::Complete);
  CHECK(p.request.param("do") == "step");
  CHECK(p.request.param("other").empty());

  std::string form =
      "POST /api/control HTTP/1.1\r\nContent-Type: application/x-www-form-urlencoded; "
      "charset=UTF-8\r\nContent-Length: 12\r\n\r\nx=1&do=pa%75se";
  Parsed f = parse(form);
  REQUIRE(f.status == Status::Complete);
  CHECK(f.request.body == "x=1&do=pa%75");  // twelve bytes: the rest is the next request
  CHECK(f.consumed == form.size() - 2);
  CHECK(parse("POST /c HTTP/1.1\r\nContent-Type: application/x-www-form-urlencoded\r\n"
              "Content-Length: 9\r\n\r\ndo=a+b%21")
            .request.param("do") == "a b!");
  // A body that is not a form gives no parameter.
  CHECK(parse("POST /c HTTP/1.1\r\nContent-Type: text/plain\r\nContent-Length: 7\r\n\r\ndo=stop")
            .request.param("do")
            .empty());
  // The body on its way.
  CHECK(parse("POST /c HTTP/1.1\r\nContent-Length: 10\r\n\r\nabc").status == Status::Incomplete);
}

TEST_CASE("http parser: keep-alive as HTTP/1.1 expects") {
  CHECK(parse("GET / HTTP/1.1\r\n\r\n").request.keepAlive);
  CHECK_FALSE(parse("GET / HTTP/1.1\r\nConnection: close\r\n\r\n").request.keepAlive);
  CHECK_FALSE(parse("GET / HTTP/1.1\r\nConnection: Upgrade, CLOSE\r\n\r\n").request.keepAlive);
  CHECK_FALSE(parse("GET / HTTP/1.0\r\n\r\n").request.keepAlive);
  CHECK(parse("GET / HTTP/1.0\r\nConnection: keep-alive\r\n\r\n").request.keepAlive);
}

TEST_CASE("http parser: a head over its bound is 431, a body over its bound 413") {
  Limits small{256, 16};
  CHECK(errorOf("GET / HTTP/1.1\r\nX: " + std::string(300, 'a') + "\r\n\r\n", small) == 431);
  CHECK(errorOf("GET /" + std::string(300, 'a') + " HTTP/1.1\r\n\r\n", small) == 431);
  // Unfinished, but already past the bound: no need to wait for the rest.
  CHECK(errorOf("GET / HTTP/1.1\r\nX: " + std::string(300, 'a'), small) == 431);
  CHECK(errorOf(std::string(300, '\n'), small) == 431);
  CHECK(errorOf("POST / HTTP/1.1\r\nContent-Length: 17\r\n\r\n", small) == 413);
  CHECK(errorOf("POST / HTTP/1.1\r\nContent-Length: 99999999999999999999999\r\n\r\n", small) ==
        413);
  CHECK(
      parse("POST / HTTP/1.1\r\nContent-Length: 16\r\n\r\n" + std::string(16, 'b'), small).status ==
      Status::Complete);
}

TEST_CASE("http parser: malformed requests are 400") {
  CHECK(errorOf(std::string("\x00\xff NOT HTTP AT ALL\r\n\r\n", 23)) == 400);
  CHECK(errorOf("GET /\r\n\r\n") == 400);
  CHECK(errorOf("GET  / HTTP/1.1\r\n\r\n") == 400);
  CHECK(errorOf("GET / HTTP/1.1 extra\r\n\r\n") == 400);
  CHECK(errorOf("GET / HTTP/1\r\n\r\n") == 400);
  CHECK(errorOf("GET / FTP/1.1\r\n\r\n") == 400);
  CHECK(errorOf("GET api HTTP/1.1\r\n\r\n") == 400);
  CHECK(errorOf("GET /a\x01 HTTP/1.1\r\n\r\n") == 400);
  CHECK(errorOf("GET /%zz HTTP/1.1\r\n\r\n") == 400);
  CHECK(errorOf("GET /%00 HTTP/1.1\r\n\r\n") == 400);
  CHECK(errorOf("G(T / HTTP/1.1\r\n\r\n") == 400);
  CHECK(errorOf("GET / HTTP/1.1\r\nno colon\r\n\r\n") == 400);
  CHECK(errorOf("GET / HTTP/1.1\r\nName : value\r\n\r\n") == 400);
  CHECK(errorOf("GET / HTTP/1.1\r\nA: b\r\n folded\r\n\r\n") == 400);
  const char nulInHeader[] = "GET / HTTP/1.1\r\nA: b\0c\r\n\r\n";
  CHECK(errorOf(std::string(nulInHeader, sizeof nulInHeader - 1)) == 400);
  CHECK(errorOf("POST / HTTP/1.1\r\nContent-Length: 1x\r\n\r\n") == 400);
  CHECK(errorOf("POST / HTTP/1.1\r\nContent-Length: -1\r\n\r\n") == 400);
  CHECK(errorOf("POST / HTTP/1.1\r\nContent-Length: 1\r\nContent-Length: 2\r\n\r\nab") == 400);
}

TEST_CASE("http parser: other methods are 405, other versions 505, chunked bodies 501") {
  for (const char* method : {"PUT", "DELETE", "HEAD", "OPTIONS", "PATCH", "get"}) {
    CHECK_MESSAGE(errorOf(std::string(method) + " / HTTP/1.1\r\n\r\n") == 405, method);
  }
  CHECK(errorOf("GET / HTTP/2.0\r\n\r\n") == 505);
  CHECK(errorOf("POST / HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n") == 501);
}

TEST_CASE("http server: keep-alive, Connection: close, no-store, errors and a handler's throw") {
  EchoServer echo;
  int fd = testing::connectToLoopback(echo.server.port());
  REQUIRE(fd >= 0);
  // Two requests on one connection, the second split into small writes.
  sendText(fd, "GET /one HTTP/1.1\r\nHost: x\r\n\r\n");
  std::string first = readUntil(fd, "body=\n");
  CHECK(first.find("HTTP/1.1 200 OK\r\n") == 0);
  CHECK(first.find("Cache-Control: no-store\r\n") != std::string::npos);
  CHECK(first.find("Connection: keep-alive\r\n") != std::string::npos);
  CHECK(first.find("GET /one do= body=\n") != std::string::npos);
  std::string second =
      "POST /two?do=step HTTP/1.1\r\nContent-Length: 3\r\nConnection: close\r\n\r\nabc";
  for (char c : second) sendText(fd, std::string_view(&c, 1));
  std::string answer = readUntil(fd);  // the server closes
  CHECK(answer.find("Connection: close\r\n") != std::string::npos);
  CHECK(answer.find("POST /two do=step body=abc\n") != std::string::npos);
  ::close(fd);
  CHECK(echo.requests == 2);

  fd = testing::connectToLoopback(echo.server.port());
  sendText(fd, "BREW /pot HTTP/1.1\r\n\r\n");
  answer = readUntil(fd);
  CHECK(answer.find("HTTP/1.1 405 Method Not Allowed\r\n") == 0);
  CHECK(answer.find("Allow: GET, POST\r\n") != std::string::npos);
  ::close(fd);

  fd = testing::connectToLoopback(echo.server.port());
  sendText(fd, "GET / HTTP/1.1\r\nX: " + std::string(20000, 'a') + "\r\n\r\n");
  CHECK(readUntil(fd).find("HTTP/1.1 431 ") == 0);
  ::close(fd);

  fd = testing::connectToLoopback(echo.server.port());
  sendText(fd, "GET /throw HTTP/1.1\r\n\r\n");
  CHECK(readUntil(fd, "\r\n\r\n").find("HTTP/1.1 500 ") == 0);
  ::close(fd);
  CHECK(echo.requests == 3);  // the 405 and the 431 never reached the handler
}

TEST_CASE("http server: a silent client is closed, a slow one hears 408") {
  ServerOptions o;
  o.readTimeout = std::chrono::milliseconds(200);
  EchoServer echo(o);
  int silent = testing::connectToLoopback(echo.server.port());
  int slow = testing::connectToLoopback(echo.server.port());
  REQUIRE(silent >= 0);
  REQUIRE(slow >= 0);
  sendText(slow, "GET / HTTP/1.1\r\nHost:");
  CHECK(readUntil(silent).empty());  // closed without a word, not held
  CHECK(readUntil(slow).find("HTTP/1.1 408 Request Timeout\r\n") == 0);
  ::close(silent);
  ::close(slow);
  CHECK(echo.requests == 0);
}

TEST_CASE("http server: a peer that does not take a whole answer in time loses it") {
  ServerOptions o;
  o.answerTimeout = std::chrono::milliseconds(200);
  o.writeTimeout = std::chrono::seconds(30);  // only the whole answer's deadline can end it
  // Far more than the kernel's buffers of both ends hold.
  const std::size_t size = std::size_t{64} << 20;
  Server server([&](const Request&) { return textResponse(200, std::string(size, 'x')); }, o);
  std::string why;
  REQUIRE(server.listen("127.0.0.1", 0, why));
  int fd = testing::connectToLoopback(server.port());
  sendText(fd, "GET / HTTP/1.1\r\n\r\n");
  std::this_thread::sleep_for(std::chrono::seconds(2));  // reading nothing, long past the deadline
  std::string got = readUntil(fd);                       // what was sent before it, then the end
  CHECK(got.find("HTTP/1.1 200 OK\r\n") == 0);
  CHECK(got.size() < size);
  ::close(fd);
}

TEST_CASE("http server: beyond its connections a client is told 503") {
  ServerOptions o;
  o.maxConnections = 2;
  EchoServer echo(o);
  int a = testing::connectToLoopback(echo.server.port());
  int b = testing::connectToLoopback(echo.server.port());
  sendText(a, "GET /a HTTP/1.1\r\n\r\n");
  sendText(b, "GET /b HTTP/1.1\r\n\r\n");
  CHECK(readUntil(a, "body=\n").find("200 OK") != std::string::npos);
  CHECK(readUntil(b, "body=\n").find("200 OK") != std::string::npos);
  int c = testing::connectToLoopback(echo.server.port());
  CHECK(readUntil(c).find("HTTP/1.1 503 ") == 0);
  ::close(a);
  ::close(b);
  ::close(c);
}

TEST_CASE("http server: stop() ends a stream that is not read and joins every thread") {
  EchoServer echo;
  int reader = testing::connectToLoopback(echo.server.port());
  int stalled = testing::connectToLoopback(echo.server.port());
  int small = 1024;
  ::setsockopt(stalled, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
  sendText(reader, "GET /stream HTTP/1.1\r\n\r\n");
  sendText(stalled, "GET /stream HTTP/1.1\r\n\r\n");
  std::string head = readUntil(reader, "data: x");
  CHECK(head.find("Transfer-Encoding: chunked\r\n") != std::string::npos);
  CHECK(head.find("Connection: close\r\n") != std::string::npos);
  int idle =
      testing::connectToLoopback(echo.server.port());  // a keep-alive client between requests
  sendText(idle, "GET /idle HTTP/1.1\r\n\r\n");
  readUntil(idle, "body=\n");
  echo.server.stop();  // returns although one stream blocks on a full socket
  CHECK(echo.chunks > 0);
  ::close(reader);
  ::close(stalled);
  ::close(idle);
}

TEST_CASE("http server: a port in use is refused with the system's word") {
  EchoServer echo;
  Server second([](const Request&) { return textResponse(200, ""); }, ServerOptions{});
  std::string why;
  CHECK_FALSE(second.listen("127.0.0.1", echo.server.port(), why));
  CHECK(why.find("in use") != std::string::npos);
  CHECK_FALSE(second.listen("no.such.host.invalid", 0, why));
  CHECK(!why.empty());
}

}  // namespace marie::monitor::http
