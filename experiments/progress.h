// A sweep's progress for people: on a terminal a bar redrawn in place (at
// most ten times a second), anything else a line every 10 % or 10
// seconds; with the rate and the time left. Thread-safe.
#ifndef UMWELT_EXPERIMENTS_PROGRESS_H_
#define UMWELT_EXPERIMENTS_PROGRESS_H_

#include <cstdint>
#include <cstdio>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

namespace umwelt::experiments {

class Progress {
 public:
  // `out` may be null (nothing is printed); `total` trials, of which
  // `done_before` were done before this run.
  Progress(FILE* out, bool terminal, uint64_t total, uint64_t done_before);

  void TrialEnded(bool ok);
  // `more` trials to run, found after the start.
  void AddToTotal(uint64_t more);
  // The last line (a terminal's bar gets its newline).
  void Finish();

 private:
  void Print(bool final) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  FILE* const out_;
  const bool terminal_;
  uint64_t total_ ABSL_GUARDED_BY(mu_);
  const uint64_t done_before_;
  const absl::Time start_;
  absl::Mutex mu_;
  uint64_t done_ ABSL_GUARDED_BY(mu_) = 0;
  uint64_t failed_ ABSL_GUARDED_BY(mu_) = 0;
  absl::Time last_print_ ABSL_GUARDED_BY(mu_) = absl::InfinitePast();
  uint64_t last_decile_ ABSL_GUARDED_BY(mu_) = 0;
  uint64_t last_finished_ ABSL_GUARDED_BY(mu_) = UINT64_MAX;
};

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_PROGRESS_H_
