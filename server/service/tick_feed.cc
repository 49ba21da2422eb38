#include "server/service/tick_feed.h"

#include <algorithm>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace umwelt::service {

bool Watcher::Push(TickEvent event) {
  absl::MutexLock lock(&mu_);
  if (finished_ || cancelled_) return false;
  const bool was_empty = queue_.empty();
  if (std::holds_alternative<std::shared_ptr<const v1::StreamEnd>>(event)) {
    finished_ = true;
  } else if (queue_.size() >= capacity_) {
    queue_.clear();
    auto end = std::make_shared<v1::StreamEnd>();
    end->set_reason(v1::StreamEnd::REASON_TOO_SLOW);
    end->set_message(absl::StrCat(
        "this watcher fell ", capacity_,
        " messages behind and was dropped; reconnect with from_tick to catch "
        "up"));
    queue_.push_back(std::move(end));
    finished_ = true;
    return true;
  }
  queue_.push_back(std::move(event));
  return was_empty;
}

bool Watcher::Pop(TickEvent* out) {
  absl::MutexLock lock(&mu_);
  if (queue_.empty()) return false;
  *out = std::move(queue_.front());
  queue_.pop_front();
  return true;
}

bool Watcher::finished() const {
  absl::MutexLock lock(&mu_);
  return finished_;
}

void Watcher::Cancel() {
  absl::MutexLock lock(&mu_);
  cancelled_ = true;
  queue_.clear();
}

bool Watcher::cancelled() const {
  absl::MutexLock lock(&mu_);
  return cancelled_;
}

TickFeed::TickFeed(const SessionOptions& options)
    : options_(options), history_(options.tick_history) {}

void TickFeed::Hold(const AfterTick& after) {
  history_.Push(record_, after);
  if (history_.empty()) {
    keyframes_.clear();  // no tick after them is held
    return;
  }
  const uint64_t oldest = history_.oldest_tick();
  while (!keyframes_.empty() && keyframes_.front()->tick() < oldest) {
    keyframes_.pop_front();
  }
}

void TickFeed::PutKeyframe(std::shared_ptr<const v1::Keyframe> kf) {
  if (!keyframes_.empty() && keyframes_.back()->tick() == kf->tick()) {
    keyframes_.back() = std::move(kf);  // the same state
  } else {
    keyframes_.push_back(std::move(kf));
  }
}

void TickFeed::Publish(const TickEvent& event, Wakes& wakes) {
  auto it = watchers_.begin();
  while (it != watchers_.end()) {
    Watcher& w = **it;
    if (w.Push(event)) wakes.push_back(w.wake_);
    if (w.finished() || w.cancelled()) {
      it = watchers_.erase(it);
    } else {
      ++it;
    }
  }
}

void TickFeed::End(std::shared_ptr<const v1::StreamEnd> end, Wakes& wakes) {
  end_ = end;
  Publish(end, wakes);
  watchers_.clear();
}

uint32_t TickFeed::watcher_count() const {
  uint32_t n = 0;
  for (const auto& w : watchers_) n += w->cancelled() ? 0 : 1;
  return n;
}

std::vector<TickEvent> TickFeed::Backlog(
    std::deque<std::shared_ptr<const v1::Keyframe>>::iterator kf,
    const Source& source) const {
  const uint64_t first = (*kf)->tick();
  std::vector<TickEvent> backlog{*kf};
  auto next = std::next(kf);
  history_.ForEach([&](const ResolvedTick& record) {
    if (record.report.tick < first) return;
    backlog.push_back(source.tick_of(record));
    // The keyframes that follow in the stream, as a live watcher sees them.
    if (next != keyframes_.end() && (*next)->tick() == record.report.tick + 1) {
      backlog.push_back(*next);
      ++next;
    }
  });
  return backlog;
}

absl::StatusOr<std::shared_ptr<Watcher>> TickFeed::Watch(
    std::optional<uint64_t> from_tick, const Source& source,
    std::function<void()> wake) {
  watchers_.erase(std::remove_if(watchers_.begin(), watchers_.end(),
                                 [](const auto& w) { return w->cancelled(); }),
                  watchers_.end());
  if (watchers_.size() >= source.max_watchers) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "session ", source.session_id,
        " has its max_watchers=", source.max_watchers, " watchers"));
  }
  std::vector<TickEvent> backlog;
  if (!from_tick) {
    backlog.push_back(source.keyframe());
  } else {
    if (*from_tick > source.tick) {
      return absl::FailedPreconditionError(absl::StrCat(
          "from_tick ", *from_tick, " lies in the future; session ",
          source.session_id, " is at tick ", source.tick));
    }
    // The current state can always start a stream.
    if (*from_tick == source.tick) PutKeyframe(source.keyframe());
    auto kf = std::upper_bound(
        keyframes_.begin(), keyframes_.end(), *from_tick,
        [](uint64_t tick, const auto& k) { return tick < k->tick(); });
    if (kf == keyframes_.begin()) {
      return absl::FailedPreconditionError(absl::StrCat(
          "tick ", *from_tick, " is no longer held by session ",
          source.session_id, "; the oldest tick a stream can start from is ",
          keyframes_.empty() ? source.tick : keyframes_.front()->tick()));
    }
    backlog = Backlog(std::prev(kf), source);
  }
  if (end_) backlog.push_back(end_);
  auto w = std::make_shared<Watcher>(
      options_.watcher_buffer + static_cast<uint32_t>(backlog.size()),
      std::move(wake));
  for (auto& ev : backlog) w->Push(std::move(ev));
  if (!end_) watchers_.push_back(w);
  return w;
}

}  // namespace umwelt::service
