#include "tools/web/session_feed.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "spdlog/spdlog.h"
#include "tools/web/stream_check.h"
#include "umwelt/v1/umwelt.grpc.pb.h"
#include "wire/convert.h"

namespace umwelt::web {
namespace {

// Compares without stopping at the first difference, so the time taken
// says nothing of a token.
bool SameToken(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  }
  return diff == 0;
}

Event ErrorEvent(const absl::Status& status) {
  return MakeEvent("error", ErrorJson(absl::StatusCodeToString(status.code()),
                                      std::string(status.message())));
}

// The event viewers are sent for `msg`, rendered once for all of them;
// null for a message they are not sent. The server's "too slow" end sets
// `*reconnect` instead.
Event Render(const v1::StreamTicksResponse& msg, bool* reconnect) {
  if (msg.has_keyframe()) return MakeEvent("keyframe", ToJson(msg));
  if (msg.has_tick()) return MakeEvent("tick", ToJson(msg));
  if (msg.has_end()) {
    if (msg.end().reason() == v1::StreamEnd::REASON_TOO_SLOW) {
      *reconnect = true;
      return nullptr;
    }
    return MakeEvent("end", ToJson(msg));
  }
  return nullptr;
}

}  // namespace

// Viewer ---------------------------------------------------------------------

Viewer::~Viewer() { feed_->Remove(this); }

bool Viewer::Next(absl::Duration timeout, std::vector<Event>* events) {
  SessionFeed& f = *feed_;
  absl::MutexLock lock(&f.mu_);
  if (finished_) return false;
  auto ready = [this, &f]() ABSL_SHARED_LOCKS_REQUIRED(f.mu_) {
    return !queue_.empty() || f.stopping_ ||
           (needs_keyframe_ && (f.view_.synced() || f.final_ != nullptr));
  };
  f.mu_.AwaitWithTimeout(absl::Condition(&ready), timeout);
  if (needs_keyframe_ && (f.view_.synced() || f.final_ != nullptr)) {
    needs_keyframe_ = false;
    queue_.clear();
    queued_bytes_ = 0;
    if (f.view_.synced()) {
      for (Event& e : f.Snapshot()) events->push_back(std::move(e));
    }
    if (f.final_ != nullptr) {
      events->push_back(f.final_);
      finished_ = true;
      return true;
    }
  }
  while (!queue_.empty()) {
    if (queue_.front() == f.final_) finished_ = true;
    events->push_back(std::move(queue_.front()));
    queue_.pop_front();
  }
  queued_bytes_ = 0;
  if (f.stopping_ && !finished_) {
    events->push_back(
        ErrorEvent(absl::UnavailableError("the web gateway is shutting down")));
    finished_ = true;
  }
  return true;
}

uint64_t Viewer::resyncs() const {
  absl::MutexLock lock(&feed_->mu_);
  return resyncs_;
}

// SessionFeed ----------------------------------------------------------------

SessionFeed::SessionFeed(std::shared_ptr<const client::Connection> conn,
                         std::string session_id, std::string token,
                         const FeedOptions& options)
    : conn_(std::move(conn)),
      session_id_(std::move(session_id)),
      options_(options),
      idle_since_(absl::Now()),
      meter_(options.window, options.valences),
      token_(std::move(token)) {
  tokens_.push_back(token_);
  thread_ = std::thread([this] { Run(); });
}

SessionFeed::~SessionFeed() { Stop(); }

void SessionFeed::Stop() {
  {
    absl::MutexLock lock(&mu_);
    stopping_ = true;
    if (call_ != nullptr) call_->TryCancel();
  }
  if (thread_.joinable()) thread_.join();
}

std::unique_ptr<Viewer> SessionFeed::Subscribe() {
  auto viewer = std::make_unique<Viewer>(shared_from_this());
  absl::MutexLock lock(&mu_);
  viewers_.push_back(viewer.get());
  idle_since_ = absl::InfiniteFuture();
  return viewer;
}

void SessionFeed::Remove(Viewer* viewer) {
  absl::MutexLock lock(&mu_);
  viewers_.erase(std::remove(viewers_.begin(), viewers_.end(), viewer),
                 viewers_.end());
  if (viewers_.empty()) idle_since_ = absl::Now();
}

bool SessionFeed::Accepts(const std::string& token) const {
  absl::MutexLock lock(&mu_);
  bool found = false;
  for (const std::string& t : tokens_) found |= SameToken(t, token);
  return found;
}

void SessionFeed::Accept(const std::string& token) {
  absl::MutexLock lock(&mu_);
  tokens_.push_back(token);
}

size_t SessionFeed::viewers() const {
  absl::MutexLock lock(&mu_);
  return viewers_.size();
}

absl::Time SessionFeed::idle_since() const {
  absl::MutexLock lock(&mu_);
  return idle_since_;
}

bool SessionFeed::failed() const {
  absl::MutexLock lock(&mu_);
  return failed_;
}

uint64_t SessionFeed::calls() const {
  absl::MutexLock lock(&mu_);
  return calls_;
}

void SessionFeed::Publish(Event event, bool is_final) {
  for (Viewer* v : viewers_) {
    if (v->needs_keyframe_ || v->finished_) continue;
    if (!is_final &&
        (v->queue_.size() >= options_.max_queued_events ||
         v->queued_bytes_ + event->size() > options_.max_queued_bytes)) {
      // Behind: what is queued is dropped and a keyframe takes its place.
      v->queue_.clear();
      v->queued_bytes_ = 0;
      v->needs_keyframe_ = true;
      ++v->resyncs_;
      continue;
    }
    v->queued_bytes_ += event->size();
    v->queue_.push_back(event);
  }
}

void SessionFeed::Finish(Event event) {
  final_ = event;
  Publish(std::move(event), /*is_final=*/true);
}

std::vector<Event> SessionFeed::Snapshot() {
  // Several viewers that fall behind at one tick share one snapshot.
  if (!snapshot_.empty()) return snapshot_;
  v1::StreamTicksResponse msg;
  v1::Keyframe* k = msg.mutable_keyframe();
  k->set_session_id(view_.session_id());
  k->set_tick(view_.tick());
  k->set_maze_text(maze_text_);
  k->set_width(static_cast<uint32_t>(view_.width()));
  k->set_height(static_cast<uint32_t>(view_.height()));
  for (const world::Cell& c : view_.Food()) *k->add_food() = wire::ToProto(c);
  for (const client::BodyView& b : view_.bodies()) {
    v1::BodyState* s = k->add_bodies();
    s->set_agent_id(b.agent_id);
    *s->mutable_position() = wire::ToProto(b.cell);
    s->set_heading(b.heading);
    *s->mutable_score() = b.score;
    s->set_active(b.active);
    *s->mutable_spec() = b.spec;
  }
  k->set_state_hash(state_hash_);
  k->set_status(view_.status());
  snapshot_ = {MakeEvent("keyframe", ToJson(msg)),
               MakeEvent("meter", meter_.Full()),
               MakeEvent("trace", trace_.Json())};
  return snapshot_;
}

void SessionFeed::Run() {
  bool from_start = true;
  for (int attempt = 0;; ++attempt) {
    {
      absl::MutexLock lock(&mu_);
      if (stopping_ || final_ != nullptr) return;
      ++calls_;
    }
    const bool more = ReadCall(from_start);
    from_start = false;
    if (!more) return;
    // Reconnecting (dropped as too slow, or the call's deadline): a pause
    // that grows with the attempts in a row.
    absl::SleepFor(absl::Milliseconds(std::min(50 * (attempt + 1), 1000)));
  }
}

v1::StreamTicksRequest SessionFeed::NextRequest(bool from_start) {
  v1::StreamTicksRequest request;
  request.set_session_id(session_id_);
  absl::MutexLock lock(&mu_);
  // From tick 0 at first, so that the charts cover the whole session;
  // after a reconnection, from where the view is.
  if (from_start) {
    request.set_from_tick(0);
  } else if (view_.synced()) {
    request.set_from_tick(view_.tick());
  }
  return request;
}

bool SessionFeed::ReadCall(bool from_start) {
  const v1::StreamTicksRequest request = NextRequest(from_start);
  auto stub = v1::SessionService::NewStub(conn_->channel());
  grpc::ClientContext ctx;
  client::SetDeadline(&ctx, options_.stream_deadline);
  AddStreamToken(&ctx, token_, conn_->options());
  {
    absl::MutexLock lock(&mu_);
    if (stopping_) return false;
    call_ = &ctx;
  }
  auto reader = stub->StreamTicks(&ctx, request);
  v1::StreamTicksResponse msg;
  bool received = false;
  bool reconnect = false;
  while (reader->Read(&msg)) {
    received = true;
    Event event = Render(msg, &reconnect);
    if (event == nullptr) continue;
    absl::MutexLock lock(&mu_);
    Take(msg, std::move(event));
  }
  const grpc::Status status = reader->Finish();
  absl::MutexLock lock(&mu_);
  call_ = nullptr;
  return CallAgain(status, from_start && !received, reconnect);
}

void SessionFeed::Take(const v1::StreamTicksResponse& msg, Event event) {
  snapshot_.clear();
  if (msg.has_keyframe()) {
    const v1::Keyframe& k = msg.keyframe();
    if (absl::Status s = view_.Reset(k); !s.ok()) {
      spdlog::warn("web: session {}: {}", session_id_,
                   std::string(s.message()));
      return;
    }
    maze_text_ = k.maze_text();
    state_hash_ = k.state_hash();
    Publish(std::move(event), false);
  } else if (msg.has_tick()) {
    const v1::Tick& t = msg.tick();
    if (!view_.synced() || t.tick() < view_.tick()) return;  // a repeat
    static_cast<void>(view_.Apply(t));  // DATA_LOSS: fixed by keyframes
    state_hash_ = t.state_hash();
    meter_.Add(t);
    trace_.Add(t);
    Publish(std::move(event), false);
    Publish(MakeEvent("meter", meter_.Update()), false);
  } else {
    Finish(std::move(event));
  }
}

bool SessionFeed::CallAgain(const grpc::Status& status, bool first_call_empty,
                            bool too_slow) {
  if (stopping_ || final_ != nullptr) return false;
  if (too_slow || status.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED) {
    return true;
  }
  if (first_call_empty &&
      status.error_code() == grpc::StatusCode::FAILED_PRECONDITION) {
    // Tick 0 is no longer held: start from the current state instead (the
    // charts count from there, and say so).
    return true;
  }
  const absl::Status error =
      status.ok() ? absl::UnknownError(
                        "the server ended the tick stream without saying why")
                  : conn_->Error(status);
  failed_ = true;
  Finish(ErrorEvent(error));
  return false;
}

// FeedHub --------------------------------------------------------------------

FeedHub::FeedHub(std::shared_ptr<const client::Connection> conn,
                 FeedOptions options)
    : conn_(std::move(conn)), options_(options) {
  reaper_ = std::thread([this] { Reap(); });
}

FeedHub::~FeedHub() { Stop(); }

void FeedHub::Stop() {
  std::map<std::string, std::shared_ptr<SessionFeed>> feeds;
  {
    absl::MutexLock lock(&mu_);
    stopping_ = true;
    feeds.swap(feeds_);
  }
  for (auto& [id, feed] : feeds) feed->Stop();
  if (reaper_.joinable()) reaper_.join();
}

size_t FeedHub::feeds() const {
  absl::MutexLock lock(&mu_);
  return feeds_.size();
}

void FeedHub::Reap() {
  absl::MutexLock lock(&mu_);
  while (!stopping_) {
    mu_.AwaitWithTimeout(absl::Condition(&stopping_), absl::Seconds(1));
    const absl::Time now = absl::Now();
    for (auto it = feeds_.begin(); it != feeds_.end();) {
      if (now - it->second->idle_since() > options_.linger) {
        std::shared_ptr<SessionFeed> feed = std::move(it->second);
        it = feeds_.erase(it);
        // Stopping joins the feed's thread: not under the hub's lock.
        mu_.Unlock();
        feed->Stop();
        mu_.Lock();
      } else {
        ++it;
      }
    }
  }
}

absl::StatusOr<std::unique_ptr<Viewer>> FeedHub::Watch(
    const std::string& session_id, bool protected_session,
    const std::string& token) {
  std::shared_ptr<SessionFeed> feed;
  {
    absl::MutexLock lock(&mu_);
    if (stopping_) {
      return absl::UnavailableError("the web gateway is shutting down");
    }
    auto it = feeds_.find(session_id);
    if (it != feeds_.end() && !it->second->failed()) feed = it->second;
  }
  if (protected_session && (feed == nullptr || !feed->Accepts(token))) {
    if (token.empty() && conn_->options().watch_token.empty() &&
        conn_->options().admin_token.empty()) {
      return absl::UnauthenticatedError(absl::StrCat(
          "session ", session_id, " can only be watched with its watch token"));
    }
    if (absl::Status s =
            CheckWatchToken(*conn_, session_id, token, absl::Seconds(10));
        !s.ok()) {
      return s;
    }
    if (feed != nullptr) feed->Accept(token);
  }
  absl::MutexLock lock(&mu_);
  if (stopping_) return absl::UnavailableError("the web gateway is stopping");
  auto it = feeds_.find(session_id);
  if (it == feeds_.end() || it->second->failed()) {
    if (it != feeds_.end()) {
      // A failed feed's thread has returned; destroying it joins at once.
      feeds_.erase(it);
    }
    it = feeds_
             .emplace(session_id, std::make_shared<SessionFeed>(
                                      conn_, session_id,
                                      protected_session ? token : "", options_))
             .first;
  } else if (protected_session && !it->second->Accepts(token)) {
    it->second->Accept(token);
  }
  return it->second->Subscribe();
}

absl::Status CheckWatchToken(const client::Connection& conn,
                             const std::string& session_id,
                             const std::string& token, absl::Duration timeout) {
  auto stub = v1::SessionService::NewStub(conn.channel());
  grpc::ClientContext ctx;
  client::SetDeadline(&ctx, timeout);
  AddStreamToken(&ctx, token, conn.options());
  v1::StreamTicksRequest request;
  request.set_session_id(session_id);
  auto reader = stub->StreamTicks(&ctx, request);
  return FirstMessageOrError<v1::StreamTicksResponse>(ctx, *reader, conn);
}

}  // namespace umwelt::web
