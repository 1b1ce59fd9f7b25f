// The live monitor's own HTTP/1.1 server (docs/monitor.md, "The HTTP side"):
// just what the page needs, GET and POST, answers with a length or a chunked
// stream, keep-alive, and bounds on everything a peer sends. The request
// parser is a function of its own, bytes in and a request or an error out,
// so that it is tested and fuzzed without a socket.
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <functional>
#include <list>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

#include "net/socket.hpp"

namespace marie::monitor::http {

struct Limits {
  std::size_t headBytes = 16 * 1024;  // the request line and the headers, with their line ends
  std::size_t bodyBytes = 4 * 1024;
};

struct Request {
  std::string method;                                        // GET or POST
  std::string path;                                          // percent-decoded, without the query
  std::string query;                                         // after `?`, as sent
  std::vector<std::pair<std::string, std::string>> headers;  // names in lower case
  std::string body;
  bool keepAlive = true;  // HTTP/1.1 unless `Connection: close`; HTTP/1.0 only if asked

  // The first header named `name` (lower case), or empty.
  std::string_view header(std::string_view name) const;
  // The parameter `name` of the query string, else of a form body
  // (application/x-www-form-urlencoded), decoded; empty when absent.
  std::string param(std::string_view name) const;
};

struct Parsed {
  enum class Status { Incomplete, Complete, Error };
  Status status = Status::Incomplete;
  Request request;           // when Complete
  std::size_t consumed = 0;  // when Complete: the bytes of this request
  int errorStatus = 0;       // when Error: 400, 405, 413, 431, 501 or 505
  std::string error;         // when Error: why, in words
};

// Reads the request at the start of `bytes`: Complete with how many bytes
// it took (the rest is the next request on the connection), Incomplete
// while more may make it whole (never beyond the limits), or Error with the
// status to answer before closing the connection.
Parsed parseRequest(std::string_view bytes, const Limits& limits);

// The reason phrase of a status code this server sends.
std::string_view statusText(int status);

// A response's chunked body as it is written: each write is one chunk,
// which must be taken within the write timeout.
class Stream {
 public:
  virtual ~Stream() = default;
  // False once the peer is gone, too slow, or the server stops.
  virtual bool write(std::string_view data) = 0;
};

struct Response {
  int status = 200;
  std::string type = "text/plain; charset=utf-8";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;  // beyond the usual ones
  // When set, the body is a chunked stream that this writes; it is always
  // called, and ends the connection when it returns. Returning true ends the
  // stream in order (its last chunk); false drops it.
  std::function<bool(Stream&)> stream;
};

// Text answers of the server itself and of handlers.
Response textResponse(int status, std::string body);

struct ServerOptions {
  Limits limits;
  std::size_t maxConnections = 32;  // beyond: 503, then closed
  // A request must be whole this long after it began or after the previous
  // answer; an idle keep-alive connection closes after the same.
  std::chrono::milliseconds readTimeout{5000};
  std::chrono::milliseconds writeTimeout{2000};    // for each write of an answer or a chunk
  std::chrono::milliseconds answerTimeout{30000};  // for all of an answer that is not a stream
  int maxRequestsPerConnection = 100;
};

class Server {
 public:
  using Handler = std::function<Response(const Request&)>;
  Server(Handler handler, ServerOptions options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Binds and starts accepting on a thread of its own; false with `why` (what
  // the system said) when it cannot.
  bool listen(const std::string& host, int port, std::string& why);
  int port() const { return port_; }
  // Stops accepting, ends every connection (a stream's next write fails)
  // and joins every thread. Also done by the destructor.
  void stop();

 private:
  struct Connection {
    net::Socket socket;
    std::thread thread;
    std::atomic<bool> done{false};
  };
  struct Refused {
    net::Socket socket;
    std::chrono::steady_clock::time_point until;
  };
  void acceptLoop();
  void serve(Connection& c);
  void refuse(net::Socket socket, int status, const std::string& body);

  Handler handler_;
  ServerOptions options_;
  net::Socket listener_;
  net::Socket wake_;  // an eventfd, readable once the server stops
  int port_ = 0;
  std::thread acceptThread_;
  std::mutex mutex_;  // guards connections_ against stop()
  std::list<Connection> connections_;
  std::vector<Refused> refused_;  // told 503, read out until they close (accept thread only)
};

}  // namespace marie::monitor::http
