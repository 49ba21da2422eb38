#include "tools/web/meter.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "tools/web/sse.h"
#include "wire/convert.h"

namespace umwelt::web {

size_t WindowMeter::AgentIndex(const std::string& agent_id) {
  for (size_t i = 0; i < agents_.size(); ++i) {
    if (agents_[i] == agent_id) return i;
  }
  agents_.push_back(agent_id);
  negative_.push_back(0);
  for (Window& w : windows_) {
    w.food.push_back(0);
    w.negative.push_back(0);
  }
  return agents_.size() - 1;
}

void WindowMeter::Add(const v1::Tick& tick) {
  if (!started_) {
    started_ = true;
    since_ = tick.tick();
    next_ = tick.tick();
  }
  if (tick.tick() < next_) return;
  next_ = tick.tick() + 1;
  const uint64_t index = tick.tick() / window_;
  if (windows_.empty() || windows_.back().index < index) {
    // Windows without ticks (a gap after a reconnection) stay absent.
    Window& w = windows_.emplace_back();
    w.index = index;
    w.food.assign(agents_.size(), 0);
    w.negative.assign(agents_.size(), 0);
  }
  for (const v1::AgentEvent& e : tick.events()) {
    const size_t a = AgentIndex(e.agent_id());
    Window& w = windows_.back();
    if (e.ate_food()) ++w.food[a];
    if (e.idle()) continue;
    auto experiment = wire::FromProto(e.experiment());
    if (!experiment.ok()) continue;
    if (valences_.Of(*experiment, e.success()) < 0) {
      ++w.negative[a];
      ++negative_[a];
    }
  }
}

std::string WindowMeter::Full() const { return Json(0, true); }

std::string WindowMeter::Update() const {
  return Json(windows_.size() >= 2 ? windows_.size() - 2 : 0, false);
}

std::string WindowMeter::Json(size_t first_window, bool reset) const {
  std::string out =
      absl::StrCat("{\"tick\":\"", next_, "\",\"since\":\"", since_,
                   "\",\"window\":", window_, ",\"agents\":[");
  for (size_t i = 0; i < agents_.size(); ++i) {
    absl::StrAppend(&out, i ? "," : "", JsonQuote(agents_[i]));
  }
  absl::StrAppend(&out, "],\"negativeValence\":[",
                  absl::StrJoin(negative_, ","), "],\"windows\":[");
  for (size_t i = first_window; i < windows_.size(); ++i) {
    const Window& w = windows_[i];
    absl::StrAppend(&out, i > first_window ? "," : "", "{\"index\":", w.index,
                    ",\"food\":[", absl::StrJoin(w.food, ","),
                    "],\"negativeValence\":[", absl::StrJoin(w.negative, ","),
                    "]}");
  }
  absl::StrAppend(&out, "],\"reset\":", reset ? "true" : "false", "}");
  return out;
}

}  // namespace umwelt::web
