#include "tools/web/gateway.h"

#include <sys/socket.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "httplib.h"
#include "spdlog/spdlog.h"
#include "tools/web/assets.h"
#include "tools/web/sse.h"
#include "umwelt/version.h"

namespace umwelt::web {
namespace {

constexpr uint64_t kDefaultChunk = 1000;
constexpr uint64_t kMaxChunk = 10000;

// The valences the page's trace strip draws its bars with, by experiment
// and result.
std::string ValencesJson(const el::Valences& v) {
  return absl::StrCat("{\"stepOk\":", v.step_ok, ",\"stepFail\":", v.step_fail,
                      ",\"turnLeft\":", v.turn_left,
                      ",\"turnRight\":", v.turn_right, "}");
}

int HttpStatus(absl::StatusCode code) {
  switch (code) {
    case absl::StatusCode::kInvalidArgument:
      return 400;
    case absl::StatusCode::kUnauthenticated:
      return 401;
    case absl::StatusCode::kPermissionDenied:
      return 403;
    case absl::StatusCode::kNotFound:
      return 404;
    case absl::StatusCode::kFailedPrecondition:
      return 409;
    case absl::StatusCode::kOutOfRange:
      return 416;
    case absl::StatusCode::kResourceExhausted:
      return 503;
    case absl::StatusCode::kUnavailable:
      return 502;
    case absl::StatusCode::kDeadlineExceeded:
      return 504;
    default:
      return 500;
  }
}

void SendJson(httplib::Response& res, int status, const std::string& json) {
  res.status = status;
  res.set_header("Cache-Control", "no-store");
  res.set_content(json, "application/json; charset=utf-8");
}

void SendError(httplib::Response& res, const absl::Status& status) {
  if (status.code() == absl::StatusCode::kUnauthenticated) {
    res.set_header("WWW-Authenticate", "Bearer realm=\"umwelt\"");
  }
  SendJson(res, HttpStatus(status.code()),
           ErrorJson(absl::StatusCodeToString(status.code()),
                     std::string(status.message())));
}

// Only the query parameters in `allowed`, each at most once.
absl::Status CheckParams(const httplib::Request& req,
                         const std::vector<const char*>& allowed) {
  for (const auto& [key, value] : req.params) {
    bool known = false;
    for (const char* a : allowed) known |= key == a;
    if (!known) {
      std::vector<std::string> names(allowed.begin(), allowed.end());
      return absl::InvalidArgumentError(absl::StrCat(
          "unknown query parameter '", key.substr(0, 40), "' (",
          names.empty() ? std::string("this path takes none")
                        : absl::StrCat("expected ", absl::StrJoin(names, ", ")),
          ")"));
    }
    if (req.params.count(key) > 1) {
      return absl::InvalidArgumentError(
          absl::StrCat("query parameter '", key, "' is given twice"));
    }
  }
  return absl::OkStatus();
}

// Serves GET `pattern` with `handle` once the query is found to hold no
// parameter but those `allowed` (else 400, naming the one it should not).
void GetApi(httplib::Server& s, const char* pattern,
            std::vector<const char*> allowed, httplib::Server::Handler handle) {
  s.Get(pattern, [allowed = std::move(allowed), handle = std::move(handle)](
                     const httplib::Request& req, httplib::Response& res) {
    if (absl::Status st = CheckParams(req, allowed); !st.ok()) {
      return SendError(res, st);
    }
    handle(req, res);
  });
}

absl::StatusOr<std::optional<uint64_t>> WholeParam(const httplib::Request& req,
                                                   const char* key) {
  if (!req.has_param(key)) return std::optional<uint64_t>();
  const std::string value = req.get_param_value(key);
  uint64_t n = 0;
  if (value.empty() || value.size() > 19 ||
      !std::all_of(value.begin(), value.end(),
                   [](char c) { return c >= '0' && c <= '9'; }) ||
      !absl::SimpleAtoi(value, &n)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "query parameter '", key, "' must be a whole number, 0 or more (got '",
        value.substr(0, 40), "')"));
  }
  return std::optional<uint64_t>(n);
}

// Session ids are the server's ("s-0001-3fa9c2").
absl::Status CheckSessionId(const std::string& id) {
  const bool ok = !id.empty() && id.size() <= 128 &&
                  std::all_of(id.begin(), id.end(), [](char c) {
                    return absl::ascii_isalnum(static_cast<unsigned char>(c)) ||
                           c == '-' || c == '_' || c == '.';
                  });
  if (ok) return absl::OkStatus();
  return absl::InvalidArgumentError(
      "a session id is 1 to 128 letters, digits, '-', '_' or '.'");
}

// The browser's watch token, from "Authorization: Bearer TOKEN"; empty
// without the header.
absl::StatusOr<std::string> BearerToken(const httplib::Request& req) {
  if (!req.has_header("Authorization")) return std::string();
  const std::string value = req.get_header_value("Authorization");
  if (!absl::StartsWith(value, "Bearer ")) {
    return absl::InvalidArgumentError(
        "the Authorization header must be 'Bearer TOKEN'");
  }
  std::string token(absl::StripAsciiWhitespace(value.substr(7)));
  const bool ok = !token.empty() && token.size() <= 512 &&
                  std::all_of(token.begin(), token.end(),
                              [](char c) { return c > ' ' && c < 127; });
  if (!ok) {
    return absl::InvalidArgumentError(
        "a watch token is 1 to 512 printable characters without spaces");
  }
  return token;
}

// Releases a stream's slot when the response is done with it.
class StreamSlot {
 public:
  explicit StreamSlot(std::atomic<size_t>* count) : count_(count) {}
  ~StreamSlot() { count_->fetch_sub(1); }

 private:
  std::atomic<size_t>* count_;
};

void SseHeaders(httplib::Response& res) {
  res.set_header("Cache-Control", "no-store");
  res.set_header("X-Accel-Buffering", "no");
}

}  // namespace

absl::Status ParseListen(const std::string& listen, std::string* host,
                         int* port, bool* loopback) {
  std::string h, p;
  if (!listen.empty() && listen[0] == '[') {
    const size_t close = listen.find(']');
    if (close == std::string::npos || close + 1 >= listen.size() ||
        listen[close + 1] != ':') {
      return absl::InvalidArgumentError(absl::StrCat(
          "--listen ", listen, ": expected [IPV6]:PORT, e.g. [::1]:8080"));
    }
    h = listen.substr(1, close - 1);
    p = listen.substr(close + 2);
  } else {
    const size_t colon = listen.rfind(':');
    if (colon == std::string::npos || colon == 0) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--listen ", listen, ": expected HOST:PORT, e.g. 127.0.0.1:8080"));
    }
    h = listen.substr(0, colon);
    p = listen.substr(colon + 1);
  }
  int n = 0;
  if (p.empty() || !absl::SimpleAtoi(p, &n) || n < 0 || n > 65535) {
    return absl::InvalidArgumentError(
        absl::StrCat("--listen ", listen, ": the port must be 0 to 65535"));
  }
  *host = h;
  *port = n;
  *loopback = h == "localhost" || h == "::1" || absl::StartsWith(h, "127.");
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<Gateway>> Gateway::Start(
    const GatewayOptions& options, const client::ConnectOptions& connect) {
  std::unique_ptr<Gateway> g(new Gateway());
  g->options_ = options;
  if (absl::Status s =
          ParseListen(options.listen, &g->host_, &g->port_, &g->loopback_);
      !s.ok()) {
    return s;
  }
  if (!g->loopback_ && !options.insecure_listen) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--listen ", options.listen,
        " is not a loopback address: the gateway speaks plain HTTP, so "
        "anyone who reaches it can watch; add --insecure-listen to serve "
        "there anyway"));
  }
  if (options.use_server) {
    g->server_ = connect.server;
    auto conn = client::Connection::Open(connect);
    if (conn.ok()) {
      g->conn_ = *std::move(conn);
    } else {
      spdlog::warn("web: {} (the page will say so until it answers)",
                   std::string(conn.status().message()));
      g->conn_ = client::Connection::Unchecked(connect);
    }
    g->hub_ = std::make_unique<FeedHub>(g->conn_, options.feed);
  }
  if (!options.recordings_dir.empty()) {
    g->library_ = std::make_unique<RecordingLibrary>(options.recordings_dir,
                                                     options.library);
  } else if (g->conn_ != nullptr) {
    g->library_ = std::make_unique<RecordingLibrary>(g->conn_, options.library);
  }

  g->http_ = std::make_unique<httplib::Server>();
  const size_t threads = options.max_viewers + 16;
  g->http_->new_task_queue = [threads] {
    return new httplib::ThreadPool(threads);
  };
  g->http_->set_keep_alive_timeout(2);
  g->http_->set_read_timeout(10);
  g->http_->set_write_timeout(10);
  g->http_->set_payload_max_length(64 << 10);
  if (options.send_buffer_bytes > 0) {
    // Set on the listening socket; every accepted connection inherits it.
    const int bytes = static_cast<int>(options.send_buffer_bytes);
    g->http_->set_socket_options([bytes](socket_t sock) {
      httplib::default_socket_options(sock);
      if (setsockopt(sock, SOL_SOCKET, SO_SNDBUF, &bytes, sizeof bytes) != 0) {
        spdlog::warn(
            "web: --send-buffer-kb: cannot set the send buffer ({}); "
            "the kernel's own is used",
            std::strerror(errno));
      }
    });
  }
  g->Route();
  const std::string bind_host =
      g->host_ == "localhost" ? "127.0.0.1" : g->host_;
  if (g->port_ == 0) {
    g->port_ = g->http_->bind_to_any_port(bind_host);
    if (g->port_ <= 0) {
      return absl::UnavailableError(
          absl::StrCat("cannot listen on ", options.listen));
    }
  } else if (!g->http_->bind_to_port(bind_host, g->port_)) {
    return absl::UnavailableError(absl::StrCat("cannot listen on ",
                                               options.listen,
                                               " (in use, or not an address "
                                               "of this machine)"));
  }
  g->address_ = g->host_.find(':') != std::string::npos
                    ? absl::StrCat("[", g->host_, "]:", g->port_)
                    : absl::StrCat(g->host_, ":", g->port_);
  Gateway* raw = g.get();
  g->thread_ = std::thread([raw] { raw->http_->listen_after_bind(); });
  return g;
}

Gateway::~Gateway() { Stop(); }

void Gateway::Stop() {
  if (stopped_.exchange(true)) return;
  // Viewers first: their streams end, which frees the server's threads.
  if (hub_ != nullptr) hub_->Stop();
  if (http_ != nullptr) http_->stop();
  if (thread_.joinable()) thread_.join();
}

bool Gateway::Admit(const httplib::Request& req, httplib::Response& res) {
  res.set_header("X-Content-Type-Options", "nosniff");
  res.set_header("Referrer-Policy", "no-referrer");
  // Other methods are answered 405 by their routes (RefuseMethods), which
  // read the request's body first: a body left unread here would be taken
  // for the connection's next request.
  if (req.method != "GET" && req.method != "HEAD") return true;
  if (loopback_ && !options_.insecure_listen) {
    // A page of another site that got a name of its own to resolve to
    // 127.0.0.1 (DNS rebinding) sends its own name here.
    const std::string host = req.get_header_value("Host");
    const std::string port = absl::StrCat(":", port_);
    const bool ok = host == address_ || host == "127.0.0.1" + port ||
                    host == "localhost" + port || host == "[::1]" + port;
    if (!ok) {
      SendJson(res, 403,
               ErrorJson("PERMISSION_DENIED",
                         absl::StrCat("Host '", host.substr(0, 80),
                                      "' is not this gateway's address (",
                                      address_, ")")));
      return false;
    }
  }
  if (absl::EndsWith(req.path, "/stream")) {
    // cpp-httplib 0.11 compresses every text/* response the browser
    // accepts compressed, streams too, and a compressor holds events back
    // until its buffer fills. The request is httplib's own non-const
    // object, handed to this handler as const.
    const_cast<httplib::Request&>(req).headers.erase("Accept-Encoding");
  }
  if (req.path.size() > 512) {
    SendJson(res, 414, ErrorJson("INVALID_ARGUMENT", "the path is too long"));
    return false;
  }
  return true;
}

void Gateway::Route() {
  httplib::Server& s = *http_;
  s.set_pre_routing_handler(
      [this](const httplib::Request& req, httplib::Response& res) {
        if (Admit(req, res)) return httplib::Server::HandlerResponse::Unhandled;
        // The body of a refused request is not read, so what follows it on
        // the connection is not a request: the connection ends with it.
        res.set_header("Connection", "close");
        return httplib::Server::HandlerResponse::Handled;
      });
  s.set_exception_handler(
      [](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
        SendJson(res, 500, ErrorJson("INTERNAL", "the gateway failed"));
      });
  s.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return;
    if (res.status == 404) {
      SendJson(res, 404,
               ErrorJson("NOT_FOUND", absl::StrCat("no such page: ",
                                                   req.path.substr(0, 200))));
    } else {
      SendJson(res, res.status, ErrorJson("INVALID_ARGUMENT", "bad request"));
    }
  });
  RouteApi();
  s.Get(R"(/.*)", [this](const httplib::Request& req, httplib::Response& res) {
    Static(req, res);
  });
  RefuseMethods();
}

void Gateway::RefuseMethods() {
  httplib::Server& s = *http_;
  const auto refuse = [](const httplib::Request& req, httplib::Response& res) {
    res.set_header("Allow", "GET, HEAD");
    SendJson(res, 405,
             ErrorJson("INVALID_ARGUMENT",
                       absl::StrCat("method ", req.method.substr(0, 20),
                                    " is not allowed: the gateway only "
                                    "answers GET")));
  };
  s.Post(R"(/.*)", refuse);
  s.Put(R"(/.*)", refuse);
  s.Patch(R"(/.*)", refuse);
  s.Delete(R"(/.*)", refuse);
  s.Options(R"(/.*)", refuse);
}

void Gateway::RouteApi() {
  httplib::Server& s = *http_;
  using Request = httplib::Request;
  using Response = httplib::Response;
  GetApi(s, "/api/info", {},
         [this](const Request&, Response& res) { Info(res); });
  GetApi(s, "/api/sessions", {},
         [this](const Request&, Response& res) { Sessions(res); });
  GetApi(s, R"(/api/sessions/([^/]+))", {},
         [this](const Request& req, Response& res) { Session(req, res); });
  GetApi(
      s, R"(/api/sessions/([^/]+)/stream)", {},
      [this](const Request& req, Response& res) { SessionStream(req, res); });
  GetApi(s, "/api/recordings", {},
         [this](const Request&, Response& res) { Recordings(res); });
  GetApi(s, R"(/api/recordings/([^/]+))", {},
         [this](const Request& req, Response& res) {
           RecordingSummary(req, res);
         });
  GetApi(
      s, R"(/api/recordings/([^/]+)/stream)", {"from", "next", "count"},
      [this](const Request& req, Response& res) { RecordingStream(req, res); });
  s.Get(R"(/api/.*)", [](const Request& req, Response& res) {
    SendError(res, absl::NotFoundError(absl::StrCat("no such API path: ",
                                                    req.path.substr(0, 200))));
  });
}

void Gateway::Static(const httplib::Request& req, httplib::Response& res) {
  const Asset* asset = FindAsset(req.path);
  if (asset == nullptr) {
    return SendError(res, absl::NotFoundError(absl::StrCat(
                              "no such page: ", req.path.substr(0, 200))));
  }
  res.set_header("Cache-Control", "no-cache");
  res.set_header("Content-Security-Policy",
                 "default-src 'self'; style-src 'self' 'unsafe-inline'; "
                 "img-src 'self' data:; frame-ancestors 'none'");
  res.set_content(reinterpret_cast<const char*>(asset->data), asset->size,
                  asset->content_type);
}

void Gateway::Info(httplib::Response& res) {
  std::string server_info = "null";
  if (conn_ != nullptr) {
    auto info = conn_->GetServerInfo();
    server_info =
        info.ok() ? ToJson(*info)
                  : ErrorJson(absl::StatusCodeToString(info.status().code()),
                              std::string(info.status().message()));
  }
  const bool own_token =
      conn_ != nullptr && (!conn_->options().watch_token.empty() ||
                           !conn_->options().admin_token.empty());
  SendJson(
      res, 200,
      absl::StrCat(
          "{\"version\":", JsonQuote(kVersion),
          ",\"server\":", server_.empty() ? "null" : JsonQuote(server_),
          ",\"serverInfo\":", server_info, ",\"recordings\":",
          !options_.recordings_dir.empty()
              ? JsonQuote("directory")
              : (library_ != nullptr ? JsonQuote("server") : "null"),
          ",\"recordingsDir\":",
          options_.recordings_dir.empty() ? "null"
                                          : JsonQuote(options_.recordings_dir),
          ",\"window\":", options_.feed.window,
          ",\"valences\":", ValencesJson(options_.feed.valences),
          ",\"gatewayToken\":", own_token ? "true" : "false",
          ",\"maxViewers\":", options_.max_viewers, "}"));
}

void Gateway::Sessions(httplib::Response& res) {
  if (conn_ == nullptr) {
    return SendError(res, absl::FailedPreconditionError(
                              "this gateway serves recordings only (started "
                              "with --recordings and no --server)"));
  }
  auto list = conn_->ListSessions();
  if (!list.ok()) return SendError(res, list.status());
  SendJson(res, 200, ToJson(*list));
}

void Gateway::Session(const httplib::Request& req, httplib::Response& res) {
  const std::string id = req.matches[1];
  if (absl::Status s = CheckSessionId(id); !s.ok()) return SendError(res, s);
  if (conn_ == nullptr) {
    return SendError(res, absl::FailedPreconditionError(
                              "this gateway serves recordings only"));
  }
  auto info = conn_->GetSession(id);
  if (!info.ok()) return SendError(res, info.status());
  SendJson(res, 200, ToJson(*info));
}

void Gateway::SessionStream(const httplib::Request& req,
                            httplib::Response& res) {
  const std::string id = req.matches[1];
  if (absl::Status s = CheckSessionId(id); !s.ok()) return SendError(res, s);
  auto token = BearerToken(req);
  if (!token.ok()) return SendError(res, token.status());
  if (hub_ == nullptr) {
    return SendError(res, absl::FailedPreconditionError(
                              "this gateway serves recordings only"));
  }
  auto info = conn_->GetSession(id);
  if (!info.ok()) return SendError(res, info.status());
  if (streams_.fetch_add(1) >= options_.max_viewers) {
    streams_.fetch_sub(1);
    return SendError(res, absl::ResourceExhaustedError(absl::StrCat(
                              "the gateway has ", options_.max_viewers,
                              " streams open already (--max-viewers)")));
  }
  auto slot = std::make_shared<StreamSlot>(&streams_);
  const bool protected_session =
      info->config().watch_access() == v1::WATCH_ACCESS_TOKEN;
  auto viewer = hub_->Watch(id, protected_session, *token);
  if (!viewer.ok()) return SendError(res, viewer.status());
  std::shared_ptr<Viewer> shared = *std::move(viewer);
  SseHeaders(res);
  res.set_chunked_content_provider(
      "text/event-stream", [shared, slot](size_t, httplib::DataSink& sink) {
        std::vector<Event> events;
        if (!shared->Next(absl::Seconds(15), &events)) {
          sink.done();
          return true;
        }
        if (events.empty()) {
          // A comment the page ignores; a closed connection shows here.
          static constexpr char kKeepAlive[] = ": keep-alive\n\n";
          return sink.write(kKeepAlive, sizeof kKeepAlive - 1);
        }
        std::string batch;
        for (const Event& e : events) batch += *e;
        return sink.write(batch.data(), batch.size());
      });
}

void Gateway::Recordings(httplib::Response& res) {
  if (library_ == nullptr) {
    return SendError(
        res, absl::FailedPreconditionError("this gateway has no recordings"));
  }
  auto list = library_->List();
  if (!list.ok()) return SendError(res, list.status());
  SendJson(res, 200, ToJson(*list));
}

void Gateway::RecordingSummary(const httplib::Request& req,
                               httplib::Response& res) {
  if (library_ == nullptr) {
    return SendError(
        res, absl::FailedPreconditionError("this gateway has no recordings"));
  }
  auto token = BearerToken(req);
  if (!token.ok()) return SendError(res, token.status());
  auto recording = library_->Get(req.matches[1], *token);
  if (!recording.ok()) return SendError(res, recording.status());
  SendJson(res, 200, (*recording)->summary_json());
}

void Gateway::RecordingStream(const httplib::Request& req,
                              httplib::Response& res) {
  if (library_ == nullptr) {
    return SendError(
        res, absl::FailedPreconditionError("this gateway has no recordings"));
  }
  auto from = WholeParam(req, "from");
  if (!from.ok()) return SendError(res, from.status());
  auto next = WholeParam(req, "next");
  if (!next.ok()) return SendError(res, next.status());
  auto count = WholeParam(req, "count");
  if (!count.ok()) return SendError(res, count.status());
  if (from->has_value() == next->has_value()) {
    return SendError(res, absl::InvalidArgumentError(
                              "give one of 'from' (seek: from the newest "
                              "keyframe at or before it) and 'next' "
                              "(continue at that tick)"));
  }
  const uint64_t n = count->value_or(kDefaultChunk);
  if (n < 1 || n > kMaxChunk) {
    return SendError(res, absl::InvalidArgumentError(absl::StrCat(
                              "query parameter 'count' must be 1 to ",
                              kMaxChunk, " (got ", n, ")")));
  }
  auto token = BearerToken(req);
  if (!token.ok()) return SendError(res, token.status());
  auto recording = library_->Get(req.matches[1], *token);
  if (!recording.ok()) return SendError(res, recording.status());
  auto events = std::make_shared<std::vector<Event>>();
  const bool resume = next->has_value();
  if (absl::Status s =
          (*recording)
              ->Chunk(resume ? **next : **from, resume, n, events.get());
      !s.ok()) {
    return SendError(res, s);
  }
  if (streams_.fetch_add(1) >= options_.max_viewers) {
    streams_.fetch_sub(1);
    return SendError(res, absl::ResourceExhaustedError(absl::StrCat(
                              "the gateway has ", options_.max_viewers,
                              " streams open already (--max-viewers)")));
  }
  auto slot = std::make_shared<StreamSlot>(&streams_);
  SseHeaders(res);
  auto sent = std::make_shared<size_t>(0);
  res.set_chunked_content_provider(
      "text/event-stream",
      [events, sent, slot](size_t, httplib::DataSink& sink) {
        // About 256 KiB per write.
        std::string batch;
        while (*sent < events->size() && batch.size() < (256 << 10)) {
          batch += *(*events)[(*sent)++];
        }
        if (!batch.empty() && !sink.write(batch.data(), batch.size())) {
          return false;
        }
        if (*sent == events->size()) sink.done();
        return true;
      });
}

}  // namespace umwelt::web
