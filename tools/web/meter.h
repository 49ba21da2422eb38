// What the page charts: each agent's food and negative-valence counts per
// window of ticks, and its running count of negative valences, accumulated
// from every Tick of a session by the gateway (which sees every tick, where
// a browser that falls behind is sent keyframes instead).
//
// Window k covers the Ticks numbered [k·window, (k+1)·window), as in the
// sweeps' windows.csv (experiments/results.h). A negative valence is an
// enacted primitive interaction whose valence, under the EL agent's
// motivation model (agents/el/valences.h, the paper's by default), is
// below 0; idle ticks count nothing. Counting starts at the first tick the
// meter is given (`since`): a feed that could not start at tick 0 says so.
//
// A plain value: copy it (the recording library keeps one per keyframe).
// Not thread-safe; the owner serialises access.
#ifndef UMWELT_TOOLS_WEB_METER_H_
#define UMWELT_TOOLS_WEB_METER_H_

#include <cstdint>
#include <string>
#include <vector>

#include "agents/el/valences.h"
#include "umwelt/v1/world.pb.h"

namespace umwelt::web {

class WindowMeter {
 public:
  WindowMeter(uint32_t window, el::Valences valences)
      : window_(window == 0 ? 1 : window), valences_(valences) {}

  // Counts tick `tick`'s events (ticks older than one already counted are
  // ignored: a repeat after a reconnection).
  void Add(const v1::Tick& tick);

  // The state S_tick the counts reach (one past the last tick counted).
  uint64_t tick() const { return next_; }

  // JSON for the page (the gateway's own message, docs/web.md):
  //   {"tick":"N","since":"S","window":W,"agents":["agent-1",…],
  //    "negativeValence":[…],"windows":[{"index":k,"food":[…],
  //    "negativeValence":[…]},…],"reset":true|false}
  // Full(): every window so far, reset true. Update(): the window the last
  // tick fell in, and the one before it (which that tick may have closed).
  std::string Full() const;
  std::string Update() const;

 private:
  struct Window {
    uint64_t index = 0;
    std::vector<uint32_t> food;
    std::vector<uint32_t> negative;
  };
  size_t AgentIndex(const std::string& agent_id);
  std::string Json(size_t first_window, bool reset) const;

  uint32_t window_;
  el::Valences valences_;
  bool started_ = false;
  uint64_t since_ = 0;
  uint64_t next_ = 0;
  std::vector<std::string> agents_;
  std::vector<uint64_t> negative_;
  std::vector<Window> windows_;  // by index - since_ / window_
};

}  // namespace umwelt::web

#endif  // UMWELT_TOOLS_WEB_METER_H_
