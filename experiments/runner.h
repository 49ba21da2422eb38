// Running a sweep's trials: each trial is a session of its own on an
// umwelt server (embedded in this process on a loopback port, or at
// --server), with one agent.
//
// The built-in EL and RL agents run in this process and share a few
// batched ExperimentStreams (batch_driver.h): one request per round carries
// one experiment of every trial in flight. On the embedded server these
// streams use gRPC's in-process channel (SweepOptions.over_tcp: the loopback
// port instead). They are measured from their
// Results and the server's count of their food. An external program (an
// agent command) is one process per trial, measured by a watcher on the
// session's tick stream (tick_meter.h). Both ways give the same counts.
//
// Two more transports exist for the built-in agents, for benchmarks and
// checks: one thread and one round trip per tick per trial, with a
// watcher (the runner's first design), and in process with no server at
// all (in_process_trial.h). All three write the same rows.
//
//   auto sweep = ResolveSweep(*LoadSweepSpec(path));
//   SweepOptions options{.out_dir = "out/rl"};
//   auto summary = RunSweep(*sweep, options);
//
// Trials run `concurrency` at a time; rows are appended as each trial ends
// (results.h). When `interrupted` turns true, the trials in flight are
// stopped (their sessions closed), nothing more starts, and RunSweep
// returns with what is done: the directory can be resumed.
#ifndef UMWELT_EXPERIMENTS_RUNNER_H_
#define UMWELT_EXPERIMENTS_RUNNER_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/time/time.h"
#include "client/connection.h"
#include "experiments/progress.h"
#include "experiments/results.h"
#include "experiments/spec.h"

namespace umwelt::experiments {

// How the built-in agents reach their trials (agent commands always run as
// processes against the server).
enum class TrialTransport {
  kBatched,   // a few batched streams (the default)
  kPerTrial,  // a thread, a stream and a watcher per trial
  kInProcess  // no server: the world and the agents called directly
};
// "batched", "per-trial", "in-process"; INVALID_ARGUMENT otherwise.
absl::StatusOr<TrialTransport> ParseTransport(absl::string_view name);

struct SweepOptions {
  std::string out_dir = "sweep-out";
  TrialTransport transport = TrialTransport::kBatched;
  // Batched streams (kBatched) or worker threads (kInProcess); 0: one per
  // core of this machine.
  uint32_t streams = 0;
  // Requests in flight on each batched stream (BatchOptions.depth); 0: one
  // on the embedded server (there a second makes no run faster and costs
  // CPU), two on a given one (to hide the network's round trip).
  uint32_t depth = 0;
  // HOST:PORT of a server to run on; empty: an embedded one on 127.0.0.1.
  std::string server;
  // The batched streams reach the embedded server over TCP on 127.0.0.1,
  // as agent commands and the per-trial transport do, instead of gRPC's
  // in-process channel (the same service and messages, without sockets).
  // For measuring what the sockets cost; the rows are the same.
  bool over_tcp = false;
  // How to reach `server`: its TLS and tokens (the command line's
  // client::ResolveConnection); `remote.server` is ignored.
  client::ConnectOptions remote;
  // The command of every trial's agent instead of the built-in agents (see
  // SweepArm.command); empty: the arms' own.
  std::string agent_cmd;
  Shard shard;
  ResultsDir::Mode mode = ResultsDir::Mode::kNew;
  // Records every trial of the embedded server into
  // OUT/recordings/trial-K.umwrec (docs/recordings.md), the built-in
  // agents' experiments annotated with what they meant (`umwelt trace`
  // draws it). A server given with `server` records as its own
  // --record-dir says.
  bool record = false;
  // Where progress goes (stderr by default); a terminal gets a bar redrawn
  // in place, anything else a line every 10 % or 10 seconds.
  FILE* progress = stderr;
  bool progress_is_terminal = false;
  // When set, the trials count into this progress (one bar for several
  // sweeps) instead of one of this sweep's own; not owned.
  Progress* shared_progress = nullptr;
  // Not owned; may be null.
  const std::atomic<bool>* interrupted = nullptr;
};

struct Failure {
  uint64_t trial = 0;
  std::string why;
};

struct RunSummary {
  uint64_t total = 0;        // trials of this shard
  uint64_t done_before = 0;  // already in the directory (--resume)
  uint64_t done = 0;         // run now
  std::vector<Failure> failures;
  bool interrupted = false;
  absl::Duration wall;
  std::string server;  // where the trials ran
};

// Runs the trials of `options.shard` that are not done yet. Errors before
// any trial runs: the directory's (ResultsDir::Open), the server's
// (unreachable, incompatible); INVALID_ARGUMENT for `record` with `server`. A
// trial that fails is reported in RunSummary::failures and not written; the
// others go on.
absl::StatusOr<RunSummary> RunSweep(const Sweep& sweep,
                                    const SweepOptions& options);

// The text of spec.txtpb for `sweep` run with `agent_cmd`.
std::string SpecFileText(const Sweep& sweep, const std::string& agent_cmd);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_RUNNER_H_
