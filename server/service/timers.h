// A single thread that runs callbacks at given times (lockstep deadlines,
// realtime periods, reaping). Callbacks run on the timer thread, one at a
// time, and must not block. Thread-safe.
#ifndef UMWELT_SERVER_SERVICE_TIMERS_H_
#define UMWELT_SERVER_SERVICE_TIMERS_H_

#include <cstdint>
#include <functional>
#include <queue>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

namespace umwelt::service {

class Timers {
 public:
  Timers();
  // Stops the thread; callbacks not yet due are dropped.
  ~Timers();
  Timers(const Timers&) = delete;
  Timers& operator=(const Timers&) = delete;

  // Runs `fn` on the timer thread at `when` (or soon after).
  void At(absl::Time when, std::function<void()> fn);

 private:
  struct Entry {
    absl::Time when;
    uint64_t order;
    std::function<void()> fn;
    bool operator>(const Entry& o) const {
      return when != o.when ? when > o.when : order > o.order;
    }
  };
  void Run();

  absl::Mutex mu_;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> queue_
      ABSL_GUARDED_BY(mu_);
  uint64_t next_order_ ABSL_GUARDED_BY(mu_) = 0;
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;
};

}  // namespace umwelt::service

#endif  // UMWELT_SERVER_SERVICE_TIMERS_H_
