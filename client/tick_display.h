// Shows one tick stream — live from StreamTicks or read from a recording —
// on an output stream, in one of two styles:
//
//  - kFrames (a terminal): the maze redrawn in place with ANSI escapes
//    (the first frame clears the screen; each later one homes the cursor,
//    overwrites the lines and clears what is left). A thread of the display
//    draws at most one frame per min_frame_interval: Take() only updates
//    the view, so a fast stream never waits for the terminal, frames in
//    between are skipped, and the newest state is on screen within one
//    interval.
//  - kLines (a pipe or a file): one plain line per tick (FormatTickLine),
//    after a line for the first keyframe (FormatKeyframeLine); a later
//    keyframe gets a line only when it is not the state the ticks led to
//    (the session started, ticks were missing).
//
// Both check that ticks follow one another and that each keyframe agrees
// with the state the ticks built; what does not is written to `err` as
// "umwelt: warning: …" (and, in frames, shown under the maze). The end of
// the stream (a StreamEnd) is drawn as the last frame or line, followed by
// the end's message on its own line when the session ended; other ends
// (dropped as too slow, the server stopping) are left to the caller.
//
//   TickDisplay display({.style = TickDisplay::Style::kLines}, &std::cout,
//                       &std::cerr);
//   while (reader->Read(&msg)) {
//     if (auto s = display.Take(msg); !s.ok()) return s;
//   }
//   display.Close();
//
// Thread-safety: Take() and Close() are called from one thread; view(),
// end() and the counters from that thread. `out` and `err` must outlive
// the display.
#ifndef UMWELT_CLIENT_TICK_DISPLAY_H_
#define UMWELT_CLIENT_TICK_DISPLAY_H_

#include <optional>
#include <ostream>
#include <string>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "client/render.h"
#include "client/world_view.h"
#include "umwelt/v1/umwelt.pb.h"

namespace umwelt::client {

class TickDisplay {
 public:
  enum class Style { kFrames, kLines };
  struct Options {
    Style style = Style::kLines;
    // kFrames: the shortest time between two frames (30 per second).
    absl::Duration min_frame_interval = absl::Milliseconds(33);
    RenderOptions render;
  };

  TickDisplay(Options options, std::ostream* out, std::ostream* err);
  // Close()s.
  ~TickDisplay();
  TickDisplay(const TickDisplay&) = delete;
  TickDisplay& operator=(const TickDisplay&) = delete;

  // Takes the next message of the stream. INVALID_ARGUMENT when a keyframe
  // cannot be shown (its maze does not parse, or it contradicts itself):
  // the stream cannot be followed. Problems with single ticks are
  // warnings, not errors.
  absl::Status Take(const v1::StreamTicksResponse& message);

  // Draws the newest state if it is not on screen yet and stops the
  // drawing thread. Idempotent; Take() must not be called afterwards.
  void Close();

  // Only the reader writes the view, so the reader may read it unlocked.
  const WorldView& view() const ABSL_NO_THREAD_SAFETY_ANALYSIS { return view_; }
  // The StreamEnd, once taken.
  const std::optional<v1::StreamEnd>& end() const { return end_; }
  int warnings() const { return warnings_; }
  // Frames written to `out` so far (kFrames). Any thread; a frame is
  // counted once it has been written and flushed.
  int frames() const;

 private:
  void Warn(const std::string& what);
  absl::Status TakeKeyframe(const v1::Keyframe& keyframe);
  void TakeTick(const v1::Tick& tick);
  // Marks the view changed; in kFrames the drawing thread picks it up.
  void Changed();
  void DrawLoop();
  // The frame of the current view, with escapes; requires mu_.
  std::string ComposeFrameLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void WriteFrame(const std::string& frame);
  void WriteLine(const std::string& line);

  const Options options_;
  std::ostream* const out_;
  std::ostream* const err_;
  std::optional<v1::StreamEnd> end_;
  int warnings_ = 0;
  bool closed_ = false;
  // The last message applied was a tick (so a keyframe can be checked
  // against the state the ticks built).
  bool from_ticks_ = false;

  // The view is written by the reader (Take) and read by the drawing
  // thread, both under mu_.
  mutable absl::Mutex mu_;
  WorldView view_ ABSL_GUARDED_BY(mu_);
  std::string last_warning_ ABSL_GUARDED_BY(mu_);
  bool dirty_ ABSL_GUARDED_BY(mu_) = false;
  bool closing_ ABSL_GUARDED_BY(mu_) = false;
  bool cleared_ ABSL_GUARDED_BY(mu_) = false;  // the first frame clears
  // Frames written to out_ (counted after the write).
  int frames_ ABSL_GUARDED_BY(mu_) = 0;
  std::thread drawer_;
};

}  // namespace umwelt::client

#endif  // UMWELT_CLIENT_TICK_DISPLAY_H_
