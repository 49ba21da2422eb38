// What the page's trace strip draws of a session's ticks (docs/web.md): for
// each agent event only its agent, experiment, result, idleness and
// annotation. The gateway sends a "trace" event of the ticks before what a
// browser is about to be sent — {"ticks":[Tick, …]} in protobuf's JSON,
// oldest first, each Tick stripped to those fields — so that the strip
// shows the last kTraceTicks ticks at once: with the keyframe a new or a
// lagging viewer gets, and before the keyframe of a recording's seek.
//
// TraceWindow is a plain value, not thread-safe: its owner serialises it.
#ifndef UMWELT_TOOLS_WEB_TRACE_STRIP_H_
#define UMWELT_TOOLS_WEB_TRACE_STRIP_H_

#include <cstddef>
#include <deque>
#include <string>

#include "absl/types/span.h"
#include "umwelt/v1/world.pb.h"

namespace umwelt::web {

// The ticks the strip shows: one column each.
inline constexpr size_t kTraceTicks = 100;

// `tick` with only what the strip draws.
v1::Tick TraceTickOf(const v1::Tick& tick);

// {"ticks":[…]}: the data of a "trace" event.
std::string TraceJson(absl::Span<const v1::Tick> ticks);

// The last kTraceTicks ticks of a stream, stripped.
class TraceWindow {
 public:
  // A tick older than the newest held (a repeat) is ignored.
  void Add(const v1::Tick& tick);
  void Clear() { ticks_.clear(); }
  std::string Json() const;

 private:
  std::deque<v1::Tick> ticks_;
};

}  // namespace umwelt::web

#endif  // UMWELT_TOOLS_WEB_TRACE_STRIP_H_
