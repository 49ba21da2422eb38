#include "tools/web/trace_strip.h"

#include <vector>

#include "tools/web/sse.h"

namespace umwelt::web {

v1::Tick TraceTickOf(const v1::Tick& tick) {
  v1::Tick out;
  out.set_tick(tick.tick());
  for (const v1::AgentEvent& e : tick.events()) {
    v1::AgentEvent* s = out.add_events();
    s->set_agent_id(e.agent_id());
    s->set_experiment(e.experiment());
    s->set_success(e.success());
    s->set_idle(e.idle());
    if (e.has_annotation()) *s->mutable_annotation() = e.annotation();
  }
  return out;
}

std::string TraceJson(absl::Span<const v1::Tick> ticks) {
  std::string out = "{\"ticks\":[";
  for (size_t i = 0; i < ticks.size(); ++i) {
    if (i > 0) out += ',';
    out += ToJson(ticks[i]);
  }
  return out + "]}";
}

void TraceWindow::Add(const v1::Tick& tick) {
  if (!ticks_.empty() && tick.tick() <= ticks_.back().tick()) return;
  ticks_.push_back(TraceTickOf(tick));
  while (ticks_.size() > kTraceTicks) ticks_.pop_front();
}

std::string TraceWindow::Json() const {
  const std::vector<v1::Tick> ticks(ticks_.begin(), ticks_.end());
  return TraceJson(ticks);
}

}  // namespace umwelt::web
