// Conversions between the world core's types and umwelt.v1 messages.
// Pure functions; safe from any thread.
#ifndef UMWELT_WIRE_CONVERT_H_
#define UMWELT_WIRE_CONVERT_H_

#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "umwelt/v1/world.pb.h"
#include "world/world.h"

namespace umwelt::wire {

v1::Heading ToProto(world::Heading h);
// INVALID_ARGUMENT for HEADING_UNSPECIFIED or an unknown value.
absl::StatusOr<world::Heading> FromProto(v1::Heading h);

v1::ExperimentType ToProto(world::Experiment e);
// INVALID_ARGUMENT naming the value for UNSPECIFIED or an unknown one.
absl::StatusOr<world::Experiment> FromProto(v1::ExperimentType e);

v1::Position ToProto(world::Cell c);
world::Cell FromProto(const v1::Position& p);

v1::CellKind ToProto(world::CellKind k);
world::CellKind FromProto(v1::CellKind k);

// `packed`: the cells as Percept.packed instead of Percept.cells.
void ToProto(const world::Percept& p, v1::Percept* out, bool packed = false);
// Either form. INVALID_ARGUMENT for packed cells whose `kinds` does not
// hold width × height bytes (or more than 2^26), or hold a byte that is not
// a cell kind; unknown kinds of listed cells read as FREE.
absl::StatusOr<world::Percept> FromProto(const v1::Percept& p);

void ToProto(const world::Score& s, v1::AgentScore* out);

// Whether the episode is over: TRUNCATED (its tick limit) or CLOSED.
inline bool EpisodeEnded(v1::EpisodeStatus status) {
  return status == v1::EPISODE_STATUS_TRUNCATED ||
         status == v1::EPISODE_STATUS_CLOSED;
}

// "WAITING", "RUNNING", "TRUNCATED", "CLOSED", "UNSPECIFIED"; "status N"
// for a number the protocol does not define.
std::string EpisodeStatusName(v1::EpisodeStatus status);

}  // namespace umwelt::wire

#endif  // UMWELT_WIRE_CONVERT_H_
