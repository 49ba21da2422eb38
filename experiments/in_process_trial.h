// A trial of a built-in agent with no server and no RPC at all: the world
// core stepped, and the agent's own policy (agent_kinds.h, the one every
// transport drives) told what a session would tell it — the same Join, the
// same Results (wire/body_kind.h), in the same order. It is
// the reference for the runner's determinism — its rows equal those of a
// run over gRPC — and the benchmark's measure of the agents' own work
// (umwelt sweep --transport in-process).
#ifndef UMWELT_EXPERIMENTS_IN_PROCESS_TRIAL_H_
#define UMWELT_EXPERIMENTS_IN_PROCESS_TRIAL_H_

#include "absl/status/statusor.h"
#include "experiments/results.h"
#include "experiments/spec.h"

namespace umwelt::experiments {

// What the trial measured (wall_s is left 0). FAILED_PRECONDITION for an
// arm whose agent is not built in; INVALID_ARGUMENT for settings the world
// or the agent refuses.
absl::StatusOr<TrialResult> RunTrialInProcess(const Sweep& sweep,
                                              const Trial& trial);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_IN_PROCESS_TRIAL_H_
