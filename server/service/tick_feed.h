// A session's tick stream: what it publishes to its watchers, and what it
// keeps so that a watcher may join late — the last ticks (as compact
// records, made into messages only when a late watcher asks) and the
// keyframes that start them.
//
// Watcher is a watcher's queue, shared with the stream reactor that empties
// it; it is thread-safe. TickFeed is not: its session calls it with the
// session's lock held.
#ifndef UMWELT_SERVER_SERVICE_TICK_FEED_H_
#define UMWELT_SERVER_SERVICE_TICK_FEED_H_

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/container/inlined_vector.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "server/service/tick_history.h"
#include "umwelt/v1/umwelt.pb.h"
#include "wire/annotation.h"
#include "world/world.h"

namespace umwelt::service {

// Tuning that is not part of a session's config.
struct SessionOptions {
  // Ticks kept for late watchers; 0: none (a watcher then starts at the
  // current tick, and nothing is kept or hashed for one that might come).
  uint32_t tick_history = 4096;
  // Messages a watcher may fall behind before it is dropped.
  uint32_t watcher_buffer = 1024;
  // The largest Experiment.annotation accepted (wire/annotation.h); the
  // Registry sets it from its limits (wire::Limits::max_annotation_bytes).
  uint32_t max_annotation_bytes = wire::kDefaultMaxAnnotationBytes;
};

// One message of a tick stream, shared between watchers without copies.
using TickEvent = std::variant<std::shared_ptr<const v1::Keyframe>,
                               std::shared_ptr<const v1::Tick>,
                               std::shared_ptr<const v1::StreamEnd>>;

// Wake-ups to run once the session's lock is released.
using Wakes = absl::InlinedVector<std::function<void()>, 2>;

// A watcher's queue. The feed pushes into it; the stream reactor pops.
class Watcher {
 public:
  Watcher(uint32_t capacity, std::function<void()> wake)
      : capacity_(capacity), wake_(std::move(wake)) {}
  // Pops the next event; false when the queue is empty.
  bool Pop(TickEvent* out);
  // True once the last event (a StreamEnd) was queued.
  bool finished() const;
  // Cancels: the feed forgets the watcher at its next publish.
  void Cancel();
  bool cancelled() const;

 private:
  friend class TickFeed;
  // Queues an event (a StreamEnd finishes the watcher). Past the capacity
  // the queue is replaced by a TOO_SLOW end. Returns true when the watcher
  // should be woken.
  bool Push(TickEvent event);

  mutable absl::Mutex mu_;
  std::deque<TickEvent> queue_ ABSL_GUARDED_BY(mu_);
  bool finished_ ABSL_GUARDED_BY(mu_) = false;
  bool cancelled_ ABSL_GUARDED_BY(mu_) = false;
  const uint32_t capacity_;
  const std::function<void()> wake_;
};

class TickFeed {
 public:
  explicit TickFeed(const SessionOptions& options);

  // The record of a newly resolved tick, for the session to fill (its
  // storage is reused from tick to tick), then to Hold.
  ResolvedTick& NewRecord() { return record_; }
  // Holds the record filled since NewRecord, with `after` (the world after
  // its tick), for late watchers if ticks are kept, and forgets the
  // keyframes older than the oldest tick held.
  void Hold(const AfterTick& after);
  // Holds `kf` (of the current state) for late watchers, in place of one
  // of the same tick.
  void PutKeyframe(std::shared_ptr<const v1::Keyframe> kf);
  // Sends `event` to every watcher.
  void Publish(const TickEvent& event, Wakes& wakes);
  // The last message: sends it, keeps it for watchers yet to come, and
  // forgets the watchers.
  void End(std::shared_ptr<const v1::StreamEnd> end, Wakes& wakes);

  bool has_watchers() const { return !watchers_.empty(); }
  // Whether ticks are kept for late watchers (tick_history > 0).
  bool keeps_history() const { return options_.tick_history > 0; }
  // Watchers not cancelled.
  uint32_t watcher_count() const;

  // How a session answers Watch.
  struct Source {
    std::string session_id;  // for messages
    uint64_t tick = 0;       // the open tick
    uint32_t max_watchers = 1;
    // The keyframe of the current state.
    std::function<std::shared_ptr<const v1::Keyframe>()> keyframe;
    // The message of a held record.
    std::function<std::shared_ptr<const v1::Tick>(const ResolvedTick&)> tick_of;
  };
  // A new watcher from the newest keyframe at or before `from_tick` (unset:
  // the current state): that keyframe, every held tick after it with the
  // keyframes that follow as a live watcher saw them, and the end if the
  // session has ended. `wake` is called whenever the watcher's queue goes
  // from empty to non-empty. RESOURCE_EXHAUSTED at max_watchers;
  // FAILED_PRECONDITION when from_tick is in the future or no longer held.
  absl::StatusOr<std::shared_ptr<Watcher>> Watch(
      std::optional<uint64_t> from_tick, const Source& source,
      std::function<void()> wake);

 private:
  // The backlog of a watcher from `kf` on.
  std::vector<TickEvent> Backlog(
      std::deque<std::shared_ptr<const v1::Keyframe>>::iterator kf,
      const Source& source) const;

  const SessionOptions options_;
  ResolvedTick record_;
  TickHistory history_;
  // By tick, ascending: a new keyframe is never older than the newest.
  // Each is useful while every tick after it is held.
  std::deque<std::shared_ptr<const v1::Keyframe>> keyframes_;
  std::shared_ptr<const v1::StreamEnd> end_;
  std::vector<std::shared_ptr<Watcher>> watchers_;
};

}  // namespace umwelt::service

#endif  // UMWELT_SERVER_SERVICE_TICK_FEED_H_
