// The web gateway of `umwelt web`: an HTTP server (cpp-httplib) that serves
// the page compiled into the binary and a small JSON and Server-Sent Events
// API over the umwelt.v1 protocol (docs/web.md):
//
//   GET /api/info                        the gateway: mode, server, window,
//                                        valences
//   GET /api/sessions                    ListSessionsResponse
//   GET /api/sessions/ID                 SessionInfo (GetSession)
//   GET /api/sessions/ID/stream          SSE: keyframe, tick, meter, trace,
//                                        end
//   GET /api/recordings                  ListRecordingsResponse
//   GET /api/recordings/NAME             the recording's ticks and keyframes
//   GET /api/recordings/NAME/stream?from=T[&count=N]   SSE: seek to T
//   GET /api/recordings/NAME/stream?next=T[&count=N]   SSE: continue at T
//
// A watch token travels in an "Authorization: Bearer" header of the
// stream request (the page uses fetch(), not EventSource, for that
// reason), never in a URL, and the gateway logs no header. Every request
// is checked (path, query parameters, ids, names, the Host header while
// listening on loopback) and refused with a 4xx status and a JSON
// {"code","message"} naming what was wrong; a bad request touches nothing
// shared.
//
// Thread-safety: Start, port and Stop may be called from any thread;
// requests run on the server's pool of max_viewers + 16 threads.
#ifndef UMWELT_TOOLS_WEB_GATEWAY_H_
#define UMWELT_TOOLS_WEB_GATEWAY_H_

#include <atomic>
#include <memory>
#include <string>
#include <thread>

#include "absl/status/statusor.h"
#include "client/connection.h"
#include "tools/web/recording_library.h"
#include "tools/web/session_feed.h"

namespace httplib {
class Server;
struct Request;
struct Response;
}  // namespace httplib

namespace umwelt::web {

struct GatewayOptions {
  // HOST:PORT (port 0: any free port).
  std::string listen = "127.0.0.1:8080";
  // Listening on an address that is not loopback needs this (plain HTTP:
  // whoever reaches it can watch every public session).
  bool insecure_listen = false;
  // Streams open at once (live viewers and recording chunks); more are
  // refused with 503 naming --max-viewers.
  size_t max_viewers = 32;
  // The kernel's send buffer of each connection, in bytes; 0: the
  // kernel's own, which grows to megabytes, so that a viewer who stops
  // reading is noticed (and resynchronised) only once that much is held.
  size_t send_buffer_bytes = 0;
  FeedOptions feed;
  LibraryOptions library;
  // Sessions come from `connect` when set; recordings from `recordings_dir`
  // when not empty, else from the server.
  bool use_server = true;
  std::string recordings_dir;
};

class Gateway {
 public:
  // Binds the address and starts serving on a thread of its own.
  // INVALID_ARGUMENT for a malformed or non-loopback address (without
  // insecure_listen), UNAVAILABLE when it cannot be bound. A server that
  // does not answer yet is not an error: the page says so, and the gateway
  // keeps trying it.
  static absl::StatusOr<std::unique_ptr<Gateway>> Start(
      const GatewayOptions& options, const client::ConnectOptions& connect);
  ~Gateway();

  // The address served, e.g. "127.0.0.1:8080" (the port bound).
  const std::string& address() const { return address_; }
  // Ends every stream and the server; idempotent.
  void Stop();

 private:
  Gateway() = default;
  // Sets the handlers of the server: the checks every request passes, the
  // API (RouteApi) and the page's files.
  void Route();
  // The JSON API under /api/.
  // 405 for every method but GET and HEAD, after reading the body.
  void RefuseMethods();
  void RouteApi();
  bool Admit(const httplib::Request& req, httplib::Response& res);
  void Info(httplib::Response& res);
  void Sessions(httplib::Response& res);
  void Session(const httplib::Request& req, httplib::Response& res);
  void SessionStream(const httplib::Request& req, httplib::Response& res);
  void Recordings(httplib::Response& res);
  void RecordingSummary(const httplib::Request& req, httplib::Response& res);
  void RecordingStream(const httplib::Request& req, httplib::Response& res);
  void Static(const httplib::Request& req, httplib::Response& res);

  GatewayOptions options_;
  std::string address_;
  std::string host_;
  int port_ = 0;
  bool loopback_ = true;
  std::string server_;  // the server's address, or empty
  std::shared_ptr<const client::Connection> conn_;
  std::unique_ptr<FeedHub> hub_;
  std::unique_ptr<RecordingLibrary> library_;
  std::unique_ptr<httplib::Server> http_;
  std::thread thread_;
  std::atomic<size_t> streams_{0};
  std::atomic<bool> stopped_{false};
};

// Parses "HOST:PORT" ("[::1]:8080" for IPv6): INVALID_ARGUMENT saying what
// is wrong. `loopback` tells whether HOST is a loopback address (or
// "localhost").
absl::Status ParseListen(const std::string& listen, std::string* host,
                         int* port, bool* loopback);

}  // namespace umwelt::web

#endif  // UMWELT_TOOLS_WEB_GATEWAY_H_
