// One session's tick stream, read once and fanned out to every browser
// that watches it: a SessionFeed holds a single StreamTicks call, keeps the
// world as the ticks leave it (client::WorldView) and the window counts
// (WindowMeter), and renders each message to an SSE event once. Each viewer
// has a bounded queue; a viewer whose queue fills (a browser that reads
// slower than the session ticks) loses what was queued and is sent a
// keyframe of the current state instead, so nothing grows without bound
// and a slow browser never slows the others or the feed.
//
//   FeedHub hub(connection, options);
//   auto viewer = hub.Watch(session_id, token);   // checks the token
//   if (!viewer.ok()) …                            // 401/403/404 for the page
//   std::vector<Event> events;
//   while ((*viewer)->Next(absl::Seconds(15), &events)) { write events }
//
// The first events a viewer gets are a keyframe, a "meter" event of the
// same tick and a "trace" event of the ticks before it (trace_strip.h);
// then "tick" and "meter" events (and the server's keyframes);
// at the end the server's "end", or an "error". Keyframes the gateway makes
// itself (for a new or a lagging viewer) hold everything a view draws but
// no RNG state.
//
// Thread-safety: FeedHub and Viewer may be called from any thread; each
// SessionFeed runs one thread of its own that reads the gRPC stream.
#ifndef UMWELT_TOOLS_WEB_SESSION_FEED_H_
#define UMWELT_TOOLS_WEB_SESSION_FEED_H_

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "agents/el/valences.h"
#include "client/connection.h"
#include "client/world_view.h"
#include "grpcpp/client_context.h"
#include "grpcpp/support/status.h"
#include "tools/web/meter.h"
#include "tools/web/sse.h"
#include "tools/web/trace_strip.h"
#include "umwelt/v1/umwelt.pb.h"

namespace umwelt::web {

struct FeedOptions {
  // A viewer's queue: past either bound it is dropped and the viewer is
  // sent a keyframe of the current state instead.
  size_t max_queued_events = 1024;
  size_t max_queued_bytes = 16 << 20;
  // Ticks per window of the charts.
  uint32_t window = 50;
  el::Valences valences;
  // How long a feed nobody watches stays open (a page reloaded within it
  // finds the feed still there).
  absl::Duration linger = absl::Seconds(10);
  // The deadline of one StreamTicks call; the feed reconnects from where it
  // was when it passes, or when the server drops it as too slow.
  absl::Duration stream_deadline = absl::Hours(6);
};

class SessionFeed;

// One browser's place in a feed. Ends (Next returns false) after the
// session's end or an error has been handed out, or when the hub stops.
class Viewer {
 public:
  explicit Viewer(std::shared_ptr<SessionFeed> feed) : feed_(std::move(feed)) {}
  ~Viewer();
  Viewer(const Viewer&) = delete;
  Viewer& operator=(const Viewer&) = delete;

  // Waits up to `timeout` for events and appends them to `events` (none
  // when the timeout passed: the caller may send a keep-alive). False once
  // everything, the last event included, has been handed out.
  bool Next(absl::Duration timeout, std::vector<Event>* events);
  // How often this viewer's queue overflowed and it was sent a keyframe.
  uint64_t resyncs() const;

 private:
  friend class SessionFeed;
  std::shared_ptr<SessionFeed> feed_;
  // Guarded by the feed's mutex.
  std::deque<Event> queue_;
  size_t queued_bytes_ = 0;
  bool needs_keyframe_ = true;
  bool finished_ = false;
  uint64_t resyncs_ = 0;
};

class SessionFeed : public std::enable_shared_from_this<SessionFeed> {
 public:
  // Starts the thread that reads the session's StreamTicks over `conn`'s
  // channel, sending `token` (if not empty) as the watch token.
  SessionFeed(std::shared_ptr<const client::Connection> conn,
              std::string session_id, std::string token,
              const FeedOptions& options);
  ~SessionFeed();

  // Adds a viewer; it is removed when the Viewer is destroyed.
  std::unique_ptr<Viewer> Subscribe();
  // Ends the stream and every viewer; joins the thread.
  void Stop();

  const std::string& session_id() const { return session_id_; }
  // Whether `token` has been accepted by the server for this session.
  bool Accepts(const std::string& token) const;
  void Accept(const std::string& token);
  // Viewers now, and since when nobody watched (InfiniteFuture while
  // someone does).
  size_t viewers() const;
  absl::Time idle_since() const;
  // True when the feed ended with an error and should not be reused.
  bool failed() const;
  // gRPC calls made so far (reconnections included).
  uint64_t calls() const;

 private:
  friend class Viewer;
  void Run();
  // Reads one call; returns false when the feed is over.
  bool ReadCall(bool from_start);
  // The request of a call: the first from tick 0, later ones from where
  // the view is.
  v1::StreamTicksRequest NextRequest(bool from_start);
  // Brings the view and the meter up to `msg` and publishes `event`, its
  // rendering.
  void Take(const v1::StreamTicksResponse& msg, Event event)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // After a call ended with `status`: whether to make another (the server
  // dropped a viewer too slow, the deadline passed, or tick 0 is no longer
  // held: `first_call_empty`, the first call ended before its first
  // message). Otherwise the feed ends, with an error unless it has ended.
  bool CallAgain(const grpc::Status& status, bool first_call_empty,
                 bool too_slow) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void Publish(Event event, bool is_final) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void Finish(Event event) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // A keyframe of the current state and the full meter.
  std::vector<Event> Snapshot() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void Remove(Viewer* viewer);

  const std::shared_ptr<const client::Connection> conn_;
  const std::string session_id_;
  const FeedOptions options_;

  mutable absl::Mutex mu_;
  std::vector<std::string> tokens_ ABSL_GUARDED_BY(mu_);
  std::vector<Viewer*> viewers_ ABSL_GUARDED_BY(mu_);
  absl::Time idle_since_ ABSL_GUARDED_BY(mu_);
  client::WorldView view_ ABSL_GUARDED_BY(mu_);
  std::string maze_text_ ABSL_GUARDED_BY(mu_);
  uint64_t state_hash_ ABSL_GUARDED_BY(mu_) = 0;
  WindowMeter meter_ ABSL_GUARDED_BY(mu_);
  // The last ticks, for the trace strip of a viewer that gets a keyframe.
  TraceWindow trace_ ABSL_GUARDED_BY(mu_);
  // The end or error event, for viewers that come after it.
  Event final_ ABSL_GUARDED_BY(mu_);
  bool failed_ ABSL_GUARDED_BY(mu_) = false;
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  uint64_t calls_ ABSL_GUARDED_BY(mu_) = 0;
  std::vector<Event> snapshot_ ABSL_GUARDED_BY(mu_);
  grpc::ClientContext* call_ ABSL_GUARDED_BY(mu_) = nullptr;
  const std::string token_;
  std::thread thread_;
};

// The feeds of one server, by session id: at most one StreamTicks call per
// session however many browsers watch it.
class FeedHub {
 public:
  FeedHub(std::shared_ptr<const client::Connection> conn, FeedOptions options);
  ~FeedHub();

  // A viewer of `session_id`. `protected_session` says that the session
  // needs a watch token (SessionInfo.config.watch_access); `token` is the
  // browser's (else the gateway's own, from its flags). A token the feed
  // has not seen accepted is checked with the server first (a StreamTicks
  // call that ends after its first message): UNAUTHENTICATED or
  // PERMISSION_DENIED as the server says.
  absl::StatusOr<std::unique_ptr<Viewer>> Watch(const std::string& session_id,
                                                bool protected_session,
                                                const std::string& token);
  // The feeds open now (for tests and the page's status line).
  size_t feeds() const;
  // Ends every feed and viewer.
  void Stop();

 private:
  void Reap();

  const std::shared_ptr<const client::Connection> conn_;
  const FeedOptions options_;
  mutable absl::Mutex mu_;
  std::map<std::string, std::shared_ptr<SessionFeed>> feeds_
      ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::thread reaper_;
};

// Whether the server lets `token` watch `session_id`: a StreamTicks call
// that ends after its first message (within `timeout`).
absl::Status CheckWatchToken(const client::Connection& conn,
                             const std::string& session_id,
                             const std::string& token, absl::Duration timeout);

}  // namespace umwelt::web

#endif  // UMWELT_TOOLS_WEB_SESSION_FEED_H_
