#include "experiments/tick_meter.h"

namespace umwelt::experiments {

Watched WatchSession(const client::Connection& conn, const std::string& session,
                     absl::Time deadline, Meter* meter) {
  Watched w;
  std::string agent_id;
  for (int attempt = 0; attempt < 10; ++attempt) {
    v1::StreamTicksRequest request;
    request.set_session_id(session);
    request.set_from_tick(w.next_tick);
    auto reader = conn.StreamTicks(request, deadline);
    v1::StreamTicksResponse response;
    bool too_slow = false;
    while (reader->Read(&response)) {
      if (response.has_keyframe()) {
        w.episode = response.keyframe().status();
      } else if (response.has_tick()) {
        const v1::Tick& tick = response.tick();
        w.episode = tick.status();
        if (tick.tick() < w.next_tick) continue;
        for (const auto& event : tick.events()) {
          if (agent_id.empty()) agent_id = event.agent_id();
          if (event.agent_id() == agent_id) meter->Add(tick.tick(), event);
        }
        w.next_tick = tick.tick() + 1;
      } else if (response.has_end()) {
        too_slow = response.end().reason() == v1::StreamEnd::REASON_TOO_SLOW;
      }
    }
    absl::Status status = reader->Finish();
    if (!too_slow) {
      w.status = status;
      return w;
    }
  }
  w.status = absl::UnavailableError(
      "the trial's watcher was dropped as too slow 10 times");
  return w;
}

}  // namespace umwelt::experiments
