// Session configs: defaults, validation against the server's limits, and
// the world config they describe.
//
// A SessionConfig on the wire may leave any field unset; Resolve() fills
// every default (the paper's settings), checks every field and returns the
// complete config together with the maze and the world config it makes.
// The server, the in-process driver and the replay verifier all resolve
// configs here, so that they agree on what a config means.
#ifndef UMWELT_WIRE_CONFIG_H_
#define UMWELT_WIRE_CONFIG_H_

#include <cstdint>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "umwelt/v1/session.pb.h"
#include "umwelt/v1/umwelt.pb.h"
#include "wire/annotation.h"
#include "world/maze.h"
#include "world/world.h"

namespace umwelt::wire {

// The server's limits (its command-line flags). Over a limit:
// RESOURCE_EXHAUSTED naming the limit.
struct Limits {
  uint32_t max_sessions = 256;
  uint32_t max_agents_per_session = 16;
  uint32_t max_watchers_per_session = 32;
  world::MazeLimits maze;
  uint64_t max_tick_limit = 10'000'000;
  uint32_t max_message_bytes = 4 << 20;
  uint32_t max_batch = 1024;
  // Per connection, unary and streamed together; 0: no limit. None for
  // servers embedded in a process (tests, benchmarks, --embedded runs,
  // sweeps); umwelt-server sets its own default (--max-experiments-per-
  // second).
  uint32_t max_experiments_per_second = 0;
  // The largest Experiment.annotation, serialized (wire/annotation.h); 0:
  // annotations are refused.
  uint32_t max_annotation_bytes = kDefaultMaxAnnotationBytes;
};

void ToProto(const Limits& limits, v1::ServerLimits* out);

struct ResolvedConfig {
  // Every field set.
  v1::SessionConfig config;
  world::WorldConfig world;
  uint32_t agents = 1;
  uint32_t max_agents = 1;
  uint32_t max_watchers = 1;
  uint32_t keyframe_interval = 100;
  v1::ClockMode clock = v1::CLOCK_MODE_LOCKSTEP;
  uint32_t deadline_ms = 5000;
  uint32_t period_ms = 100;
};

// Fills defaults and validates. `seed_if_unset` is used when the config
// has no seed. Errors: INVALID_ARGUMENT naming the field (for example
// "config.food.period must be at least 1" or "config.maze.text: maze line
// 2, column 4: …"), RESOURCE_EXHAUSTED for a value over a server limit.
absl::StatusOr<ResolvedConfig> Resolve(const v1::SessionConfig& config,
                                       const Limits& limits,
                                       uint64_t seed_if_unset);

}  // namespace umwelt::wire

#endif  // UMWELT_WIRE_CONFIG_H_
