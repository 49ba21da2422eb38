#include "server/service/timers.h"

#include <utility>

namespace umwelt::service {

Timers::Timers() : thread_([this] { Run(); }) {}

Timers::~Timers() {
  {
    absl::MutexLock lock(&mu_);
    stopping_ = true;
  }
  thread_.join();
}

void Timers::At(absl::Time when, std::function<void()> fn) {
  absl::MutexLock lock(&mu_);
  queue_.push(Entry{when, next_order_++, std::move(fn)});
}

void Timers::Run() {
  absl::MutexLock lock(&mu_);
  while (true) {
    // Wake when stopping, when something earlier was queued, or when the
    // earliest entry falls due.
    const absl::Time now = absl::Now();
    if (stopping_) return;
    if (!queue_.empty() && queue_.top().when <= now) {
      std::function<void()> fn = std::move(const_cast<Entry&>(queue_.top()).fn);
      queue_.pop();
      mu_.Unlock();
      fn();
      mu_.Lock();
      continue;
    }
    const absl::Time wake =
        queue_.empty() ? now + absl::Seconds(1) : queue_.top().when;
    const size_t size = queue_.size();
    const absl::Time top =
        queue_.empty() ? absl::InfiniteFuture() : queue_.top().when;
    auto changed = [&]() ABSL_SHARED_LOCKS_REQUIRED(mu_) {
      return stopping_ || queue_.size() != size ||
             (!queue_.empty() && queue_.top().when != top);
    };
    mu_.AwaitWithDeadline(absl::Condition(&changed), wake);
  }
}

}  // namespace umwelt::service
