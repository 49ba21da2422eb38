#include "client/tick_display.h"

#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"

namespace umwelt::client {
namespace {

constexpr char kClearScreen[] = "\x1b[2J";
constexpr char kHome[] = "\x1b[H";
constexpr char kClearToEndOfLine[] = "\x1b[K";
constexpr char kClearToEndOfScreen[] = "\x1b[J";

}  // namespace

TickDisplay::TickDisplay(Options options, std::ostream* out, std::ostream* err)
    : options_(std::move(options)), out_(out), err_(err) {
  if (options_.style == Style::kFrames) {
    drawer_ = std::thread([this] { DrawLoop(); });
  }
}

TickDisplay::~TickDisplay() { Close(); }

int TickDisplay::frames() const {
  absl::MutexLock lock(&mu_);
  return frames_;
}

absl::Status TickDisplay::Take(const v1::StreamTicksResponse& message) {
  switch (message.event_case()) {
    case v1::StreamTicksResponse::kKeyframe:
      return TakeKeyframe(message.keyframe());
    case v1::StreamTicksResponse::kTick:
      TakeTick(message.tick());
      return absl::OkStatus();
    case v1::StreamTicksResponse::kEnd:
      end_ = message.end();
      Close();
      if (end_->reason() == v1::StreamEnd::REASON_SESSION_ENDED) {
        WriteLine(end_->message().empty() ? std::string("session ended")
                                          : end_->message());
      }
      return absl::OkStatus();
    case v1::StreamTicksResponse::EVENT_NOT_SET:
      break;
  }
  Warn("an empty message in the tick stream; ignored");
  return absl::OkStatus();
}

absl::Status TickDisplay::TakeKeyframe(const v1::Keyframe& keyframe) {
  std::vector<std::string> warnings;
  bool worth_a_line = false;
  {
    absl::MutexLock lock(&mu_);
    if (!view_.synced()) {
      worth_a_line = true;
    } else {
      if (keyframe.tick() != view_.tick()) {
        warnings.push_back(absl::StrCat(
            "the keyframe of tick ", keyframe.tick(), " arrived when tick ",
            view_.tick(), " was expected",
            keyframe.tick() > view_.tick() ? ": ticks are missing"
                                           : ": the stream went back"));
      } else if (from_ticks_) {
        const auto diffs = view_.Differences(keyframe);
        if (!diffs.empty()) {
          warnings.push_back(
              absl::StrCat("the keyframe of tick ", keyframe.tick(),
                           " disagrees with the ticks before it: ",
                           absl::StrJoin(diffs, "; ")));
        }
      }
      worth_a_line = !warnings.empty() || keyframe.status() != view_.status();
    }
    // A bad keyframe leaves the view, and the screen, as they were.
    if (absl::Status s = view_.Reset(keyframe); !s.ok()) return s;
    from_ticks_ = false;
  }
  for (const auto& w : warnings) Warn(w);
  if (options_.style == Style::kLines && worth_a_line) {
    WriteLine(FormatKeyframeLine(keyframe));
  }
  Changed();
  return absl::OkStatus();
}

void TickDisplay::TakeTick(const v1::Tick& tick) {
  absl::Status applied;
  {
    absl::MutexLock lock(&mu_);
    applied = view_.Apply(tick);
  }
  const bool ignored =
      applied.code() == absl::StatusCode::kFailedPrecondition ||
      applied.code() == absl::StatusCode::kOutOfRange;
  if (!applied.ok()) Warn(std::string(applied.message()));
  if (ignored) return;
  from_ticks_ = true;
  if (options_.style == Style::kLines) WriteLine(FormatTickLine(tick));
  Changed();
}

void TickDisplay::Warn(const std::string& what) {
  ++warnings_;
  *err_ << "umwelt: warning: " << what << std::endl;
  if (options_.style == Style::kFrames) {
    absl::MutexLock lock(&mu_);
    last_warning_ = what;
  }
}

void TickDisplay::Changed() {
  if (options_.style != Style::kFrames) return;
  absl::MutexLock lock(&mu_);
  dirty_ = true;
}

void TickDisplay::Close() {
  if (closed_) return;
  closed_ = true;
  if (options_.style != Style::kFrames) return;
  {
    absl::MutexLock lock(&mu_);
    closing_ = true;
  }
  if (drawer_.joinable()) drawer_.join();
  std::string frame;
  {
    absl::MutexLock lock(&mu_);
    if (dirty_) frame = ComposeFrameLocked();
  }
  if (!frame.empty()) WriteFrame(frame);
}

void TickDisplay::DrawLoop() {
  absl::Time last = absl::InfinitePast();
  auto ready = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return dirty_ || closing_;
  };
  mu_.Lock();
  while (true) {
    mu_.Await(absl::Condition(&ready));
    if (closing_) break;
    const absl::Time next = last + options_.min_frame_interval;
    if (absl::Now() < next) {
      // Too soon: wait out the interval (or the end), then draw the state
      // as it is by then; the states in between are skipped.
      mu_.AwaitWithDeadline(absl::Condition(&closing_), next);
      if (closing_) break;
    }
    const std::string frame = ComposeFrameLocked();
    mu_.Unlock();
    WriteFrame(frame);
    last = absl::Now();
    mu_.Lock();
  }
  mu_.Unlock();
}

std::string TickDisplay::ComposeFrameLocked() {
  dirty_ = false;
  std::string text = RenderFrame(view_, options_.render);
  if (!last_warning_.empty()) {
    absl::StrAppend(&text, "warning: ", last_warning_, "\n");
  }
  std::string frame =
      cleared_ ? std::string(kHome) : absl::StrCat(kClearScreen, kHome);
  cleared_ = true;
  for (absl::string_view line : absl::StrSplit(text, '\n', absl::SkipEmpty())) {
    absl::StrAppend(&frame, line, kClearToEndOfLine, "\n");
  }
  absl::StrAppend(&frame, kClearToEndOfScreen);
  return frame;
}

void TickDisplay::WriteFrame(const std::string& frame) {
  *out_ << frame;
  out_->flush();
  absl::MutexLock lock(&mu_);
  ++frames_;
}

void TickDisplay::WriteLine(const std::string& line) {
  *out_ << line << '\n';
  out_->flush();
}

}  // namespace umwelt::client
