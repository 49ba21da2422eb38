// A session: one world, the agents in it, its clock, and the tick stream.
// session.cc holds the tick state machine (join, submit, resolve, end),
// session_proto.cc the messages it makes (keyframes, ticks, its info, the
// recording header), tick_feed.h the watchers and what late ones get.
//
// Sessions are created and owned (through shared_ptr) by the Registry. All
// methods are thread-safe; a session serialises its work with its own
// mutex, so sessions never block each other. Callbacks passed in (results,
// watcher wake-ups) are never called with the session's lock held and may
// run on the caller's thread (when the experiment completes a tick), on
// another agent's thread, or on the timer thread (deadlines).
#ifndef UMWELT_SERVER_SERVICE_SESSION_H_
#define UMWELT_SERVER_SERVICE_SESSION_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/container/inlined_vector.h"
#include "absl/functional/function_ref.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "absl/types/span.h"
#include "server/service/tick_feed.h"
#include "server/service/timers.h"
#include "umwelt/v1/recording.pb.h"
#include "umwelt/v1/umwelt.pb.h"
#include "wire/config.h"
#include "world/world.h"

namespace umwelt::service {

// What a session hands its recorder: tick stream messages (shared with
// watchers) and the other recording entries.
using RecordedEvent = std::variant<std::shared_ptr<const v1::Tick>,
                                   std::shared_ptr<const v1::Keyframe>,
                                   std::shared_ptr<const v1::RecordingEntry>>;

// Receives a session's history, in order, for its recording (see
// server/service/recorder.h). Called with the session's lock held:
// implementations only queue what they get, never block, and never call
// back into the session. Status() may be called from any thread.
class SessionRecorder {
 public:
  virtual ~SessionRecorder() = default;
  // Once: when the first tick opens, or when a session that never started
  // ends. Events recorded before it belong after it in the file.
  virtual void Begin(v1::RecordingHeader header) = 0;
  virtual void Record(RecordedEvent event) = 0;
  virtual v1::RecordingStatus Status() const = 0;
};

class Session : public std::enable_shared_from_this<Session> {
 public:
  // Gets an experiment's result, or why there is none. The result is the
  // session's own and valid only during the call: copy what you keep.
  using ResultCallback = std::function<void(absl::StatusOr<const v1::Result*>)>;

  static absl::StatusOr<std::shared_ptr<Session>> Create(
      std::string id, wire::ResolvedConfig config, SessionOptions options,
      Timers* timers, std::unique_ptr<SessionRecorder> recorder = nullptr);
  // A session in a recorded state (ForkSession): the world restored from
  // `state`, whose bodies agent-1, agent-2, … wait to be taken over by
  // joining agents with the same body spec; the first tick opens when
  // every active one is. INVALID_ARGUMENT when the state does not fit the
  // config (World::Restore) or does not hash to its state_hash, the bodies
  // are not named agent-1, agent-2, …, a body spec is bad, or no body is
  // active; RESOURCE_EXHAUSTED for more bodies than max_agents.
  static absl::StatusOr<std::shared_ptr<Session>> CreateFromState(
      std::string id, wire::ResolvedConfig config, const v1::Keyframe& state,
      SessionOptions options, Timers* timers,
      std::unique_ptr<SessionRecorder> recorder = nullptr);
  ~Session();

  const std::string& id() const { return id_; }
  // The token StreamTicks needs when the config's watch_access is
  // WATCH_ACCESS_TOKEN (128 random bits); empty for a public session.
  const std::string& watch_token() const { return watch_token_; }

  // Places a body. Errors: FAILED_PRECONDITION after the end (UNAVAILABLE
  // when the server closed the session on its way down),
  // RESOURCE_EXHAUSTED at max_agents or with no free cell left,
  // INVALID_ARGUMENT for a bad body or name.
  absl::StatusOr<v1::JoinResponse> Join(const v1::JoinRequest& request);
  // Removes the agent's body. NOT_FOUND, UNAUTHENTICATED,
  // FAILED_PRECONDITION (already left).
  absl::StatusOr<v1::AgentScore> Leave(const std::string& agent_id,
                                       const std::string& token);

  // Submits one experiment. `done` is called exactly once: at once for an
  // error or a repeat of an already answered experiment, otherwise when the
  // tick resolves (or the session closes: FAILED_PRECONDITION; UNAVAILABLE
  // when the server is stopping, then and for every experiment after).
  void Submit(const v1::Experiment& experiment, ResultCallback done);
  // Submits several experiments under one lock, as that many calls of
  // Submit in their order would: `done(k)` makes the callback of
  // experiments[k]. A batch of one session's agents costs one lock and
  // one pass of completions rather than one per experiment.
  void SubmitAll(absl::Span<const v1::Experiment* const> experiments,
                 absl::FunctionRef<ResultCallback(size_t)> done);

  // Starts watching from the newest keyframe at or before `from_tick`
  // (unset: now). `wake` is called whenever the watcher's queue goes from
  // empty to non-empty. RESOURCE_EXHAUSTED at max_watchers;
  // FAILED_PRECONDITION when from_tick is not held.
  absl::StatusOr<std::shared_ptr<Watcher>> Watch(
      std::optional<uint64_t> from_tick, std::function<void()> wake);

  // Ends the session (CLOSED): pending experiments fail with
  // FAILED_PRECONDITION (UNAVAILABLE when the server is stopping), watchers
  // get the end. No-op once ended.
  void Close(absl::string_view why, bool server_stopping = false);

  v1::SessionInfo Info() const;
  // Info into `*info` (which should be empty), without the config unless
  // `with_config`.
  void FillInfo(v1::SessionInfo* info, bool with_config) const;
  bool ended() const;
  // Experiments waiting for the open tick (one per agent at most): lets a
  // test wait until what it sent has arrived.
  size_t PendingExperiments() const;
  // When the session ended; InfiniteFuture while it runs.
  absl::Time ended_at() const;

 private:
  struct Agent {
    std::string id;
    std::string token;
    std::string name;
    v1::BodySpec body;
    int index = 0;  // the world's body index
    bool active = true;
    bool lagging = false;
    // False for a forked session's body no agent has taken over yet.
    bool claimed = true;
    // The experiment waiting for the open tick, if any.
    struct Pending {
      uint64_t seq = 0;
      world::Experiment experiment = world::Experiment::kStep;
      // Experiment.annotation, serialized; empty when none was sent.
      std::string annotation;
    };
    std::optional<Pending> pending;
    std::vector<ResultCallback> waiters;
    // The last answered experiment, for repeats after a reconnect; null
    // before the first. Shared with the completions that deliver it, and
    // refilled in place by the next tick once none holds it any more.
    uint64_t last_seq = 0;
    std::shared_ptr<v1::Result> last_result;
  };
  using Completion =
      std::pair<ResultCallback,
                absl::StatusOr<std::shared_ptr<const v1::Result>>>;
  // What a locked section leaves to do once the lock is released.
  using Completions = absl::InlinedVector<Completion, 2>;

  // OK, or why the experiment's annotation is refused (wire/annotation.h).
  absl::Status CheckAnnotation(const v1::Experiment& e) const;
  // Submit's checks and effects, with the lock held.
  void SubmitLocked(const v1::Experiment& e, ResultCallback done_cb,
                    Completions& done, Wakes& wakes)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  Session(std::string id, wire::ResolvedConfig config, SessionOptions options,
          Timers* timers, std::unique_ptr<world::World> world,
          std::unique_ptr<SessionRecorder> recorder,
          std::optional<v1::Keyframe> initial_state);

  // Hands the recorder its header, once.
  void BeginRecording() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void Record(RecordedEvent event) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (recorder_) recorder_->Record(std::move(event));
  }
  static v1::RecordedAgent RecordedAgentOf(const Agent& a, uint64_t tick);

  // All of these run with mu_ held and collect what must be done after
  // unlocking into `done` and `wakes`.
  void MaybeResolve(Completions& done, Wakes& wakes)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void Resolve(Completions& done, Wakes& wakes)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void Start(Wakes& wakes) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void End(v1::EpisodeStatus status, absl::string_view why, Completions& done,
           Wakes& wakes, bool server_stopping = false)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Resolve's steps: the input log entry of the open tick; each agent's
  // result into `done`; the tick's message and keyframes to the recorder
  // and the watchers.
  void RecordInputs(uint64_t tick) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void FillResults(const world::TickReport& report, v1::EpisodeStatus after,
                   ResolvedTick& record, Completions& done)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void PublishKeyframe(std::optional<uint64_t> hash, Wakes& wakes)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Sets the open tick's deadline (lockstep) or end (realtime) from now;
  // one timer per session is outstanding at most.
  void ArmTimer() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void OnTimer();
  // The keyframe of the current state; `hash` saves recomputing it.
  std::shared_ptr<const v1::Keyframe> MakeKeyframe(
      std::optional<uint64_t> hash = std::nullopt) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  std::shared_ptr<const v1::Tick> TickProto(const ResolvedTick& record) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  size_t ActiveAgents() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Join's steps: the body a joining agent gets (a forked session's
  // unclaimed one with the same spec, or a new one), and the answer.
  absl::StatusOr<Agent*> PlaceBody(const v1::BodySpec& body)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void JoinResponseOf(const Agent& agent, v1::JoinResponse* resp) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::StatusOr<Agent*> Authenticate(const std::string& agent_id,
                                      const std::string& token)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // The refusal of a call to the ended session: FAILED_PRECONDITION
  // naming how it ended and `what_next`, or UNAVAILABLE after the server
  // closed it on its way down.
  absl::Status EndedError(absl::string_view what_next) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  static void ScoreToProto(const Agent& agent, const world::Score& score,
                           v1::AgentScore* out);
  static void Finish(Completions& done, Wakes& wakes);

  const std::string id_;
  const wire::ResolvedConfig config_;
  const SessionOptions options_;
  Timers* const timers_;
  const absl::Time created_ = absl::Now();
  const std::string maze_text_;
  const std::string watch_token_;
  // Thread-safe on its own; null when the server records nothing.
  const std::unique_ptr<SessionRecorder> recorder_;
  // A forked session's first state, as ForkSession gave it.
  const std::optional<v1::Keyframe> initial_state_;

  mutable absl::Mutex mu_;
  std::unique_ptr<world::World> world_ ABSL_GUARDED_BY(mu_);
  v1::EpisodeStatus status_ ABSL_GUARDED_BY(mu_) = v1::EPISODE_STATUS_WAITING;
  // Closed because the server is stopping: what comes after is told
  // UNAVAILABLE (reconnect elsewhere), not that the session has ended.
  bool closed_by_server_ ABSL_GUARDED_BY(mu_) = false;
  absl::Time ended_at_ ABSL_GUARDED_BY(mu_) = absl::InfiniteFuture();
  std::vector<Agent> agents_ ABSL_GUARDED_BY(mu_);  // by world body index
  absl::flat_hash_map<std::string, int> agent_index_ ABSL_GUARDED_BY(mu_);
  size_t pending_ ABSL_GUARDED_BY(mu_) = 0;  // active agents with pending
  // Agents active and claimed (ActiveAgents), kept so that each experiment
  // costs the same however many agents the session has.
  size_t active_agents_ ABSL_GUARDED_BY(mu_) = 0;
  // Resolve's scratch: each agent's intent.
  std::vector<std::optional<world::Experiment>> intents_ ABSL_GUARDED_BY(mu_);
  absl::Time deadline_ ABSL_GUARDED_BY(mu_) = absl::InfiniteFuture();
  bool timer_armed_ ABSL_GUARDED_BY(mu_) = false;
  // The tick stream: watchers, and the last ticks and keyframes (at
  // multiples of keyframe_interval, plus S_0) for late ones.
  TickFeed feed_ ABSL_GUARDED_BY(mu_){options_};
  bool recording_begun_ ABSL_GUARDED_BY(mu_) = false;
  // The open tick when the first tick opened.
  uint64_t start_tick_ ABSL_GUARDED_BY(mu_) = 0;
  // Per agent, the tick it joined at.
  std::vector<uint64_t> joined_tick_ ABSL_GUARDED_BY(mu_);
};

}  // namespace umwelt::service

#endif  // UMWELT_SERVER_SERVICE_SESSION_H_
