#include "experiments/progress.h"

#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"

namespace umwelt::experiments {

Progress::Progress(FILE* out, bool terminal, uint64_t total,
                   uint64_t done_before)
    : out_(out),
      terminal_(terminal),
      total_(total),
      done_before_(done_before),
      start_(absl::Now()) {}

void Progress::TrialEnded(bool ok) {
  absl::MutexLock lock(&mu_);
  ++(ok ? done_ : failed_);
  Print(/*final=*/false);
}

void Progress::AddToTotal(uint64_t more) {
  absl::MutexLock lock(&mu_);
  total_ += more;
}

void Progress::Finish() {
  absl::MutexLock lock(&mu_);
  Print(/*final=*/true);
}

void Progress::Print(bool final) {
  if (out_ == nullptr) return;
  const absl::Time now = absl::Now();
  const uint64_t finished = done_before_ + done_ + failed_;
  const uint64_t percent = total_ == 0 ? 100 : 100 * finished / total_;
  if (final && finished == last_finished_ && !terminal_) return;
  if (!final) {
    if (terminal_ && now - last_print_ < absl::Milliseconds(100)) return;
    if (!terminal_ && percent / 10 == last_decile_ &&
        now - last_print_ < absl::Seconds(10)) {
      return;
    }
  }
  last_print_ = now;
  last_decile_ = percent / 10;
  last_finished_ = finished;
  const double seconds = absl::ToDoubleSeconds(now - start_);
  const double rate = seconds > 0 ? (done_ + failed_) / seconds : 0;
  std::string eta = "?";
  if (rate > 0) {
    const uint64_t rest = total_ > finished ? total_ - finished : 0;
    const auto left =
        static_cast<int64_t>(static_cast<double>(rest) / rate + 0.5);
    eta = absl::StrFormat("%d:%02d", left / 60, left % 60);
  }
  std::string line =
      absl::StrFormat("%d/%d trials (%d%%), %.1f trials/s, ETA %s", finished,
                      total_, percent, rate, eta);
  if (failed_ > 0) absl::StrAppend(&line, ", ", failed_, " failed");
  if (terminal_) {
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(kWidth * percent / 100);
    std::fprintf(out_, "\r[%s%s] %s\033[K%s", std::string(filled, '#').c_str(),
                 std::string(kWidth - filled, '.').c_str(), line.c_str(),
                 final ? "\n" : "");
  } else {
    std::fprintf(out_, "sweep: %s\n", line.c_str());
  }
  std::fflush(out_);
}

}  // namespace umwelt::experiments
