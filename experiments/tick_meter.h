// Measuring a trial from its session's own tick stream: every kind of agent
// (built in or an external program) is counted the same way, by the
// server's account of each tick.
#ifndef UMWELT_EXPERIMENTS_TICK_METER_H_
#define UMWELT_EXPERIMENTS_TICK_METER_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/time/time.h"
#include "client/connection.h"
#include "experiments/results.h"

namespace umwelt::experiments {

// What the watcher saw.
struct Watched {
  absl::Status status;  // of the stream
  v1::EpisodeStatus episode = v1::EPISODE_STATUS_UNSPECIFIED;
  uint64_t next_tick = 0;  // ticks seen: 0 … next_tick - 1
};

// Reads the session's ticks from tick 0 until the session ends (or
// `deadline`), feeding the events of its first agent to `meter`. A watcher
// dropped as too slow comes back from the tick it needs, 10 times at most.
Watched WatchSession(const client::Connection& conn, const std::string& session,
                     absl::Time deadline, Meter* meter);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_TICK_METER_H_
