// Trials of the built-in agents over one batched ExperimentStream: the
// protocol's batching, used by the runner for the paper's sweeps. A driver
// keeps `lanes` trials in flight, each a session of its own with one agent.
// The lanes form `depth` groups, each with a request in flight: a request
// carries one experiment of every trial of its group, and its response one
// Result of each, in order; then each agent of the group decides for its
// trial and the group's next request goes out. While the server answers
// one group, the agents of another decide (the requests are pipelined on
// the stream). A trial that ends makes room for the next one in its lane.
//
// A trial is measured from its agent's own Results (experiment, success,
// tick; a scoped body's reward says when it eats) and, for an enactive
// body, which is not told, from the server's count of the food it ate at
// the end of each window (GetSession, or one ListSessions for the many
// trials whose windows end together): the same counts as the session's
// tick stream gives, without a watcher per trial.
//
// The stream survives a broken connection: the driver reconnects and
// resends the same request, whose experiments the server applies once.
//
//   BatchDriver driver(sweep, connect, {.lanes = 256}, done);
//   driver.Run(next_trial);   // until next_trial() returns null
//
// One thread runs a driver; several drivers may share a ResultsDir and a
// server.
#ifndef UMWELT_EXPERIMENTS_BATCH_DRIVER_H_
#define UMWELT_EXPERIMENTS_BATCH_DRIVER_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "client/connection.h"
#include "experiments/results.h"
#include "experiments/spec.h"

namespace umwelt::experiments {

struct BatchOptions {
  // Trials in flight on the stream.
  size_t lanes = 256;
  // Requests in flight on the stream (groups of lanes); at most `lanes`.
  size_t depth = 1;
  // Attach each policy's annotation (harness::Policy::Annotate) to its
  // experiments, so that recorded trials say what their agents meant.
  bool annotate = false;
  // When it points to true, the trials in flight are abandoned (their
  // sessions closed) and Run returns. Not owned; may be null.
  const std::atomic<bool>* interrupted = nullptr;
};

class BatchDriver {
 public:
  // Called on the driver's thread as each trial ends, with its session
  // (empty if it never had one): its result (wall_s set), or why it failed
  // (CANCELLED when interrupted).
  using TrialDone =
      std::function<void(const Trial& trial, const std::string& session,
                         absl::StatusOr<TrialResult>)>;
  // Hands out the next trial to run, or null when there is none; called on
  // the driver's thread, so it must be thread-safe when drivers share it.
  using NextTrial = std::function<const Trial*()>;

  BatchDriver(const Sweep& sweep, const client::ConnectOptions& connect,
              const BatchOptions& options, TrialDone done);
  ~BatchDriver();
  BatchDriver(const BatchDriver&) = delete;
  BatchDriver& operator=(const BatchDriver&) = delete;

  // Runs trials from `next` until it returns null and every trial has
  // ended, or until interrupted.
  void Run(const NextTrial& next);

 private:
  struct Lane;
  struct Group;
  class Stream;

  // Fills the group's empty lanes and sends its request; false when none
  // of its lanes has a trial left to run.
  bool Launch(Group& group, const NextTrial& next);
  // Fills the group's empty lanes with new trials; false when no lane
  // holds one.
  bool FillLanes(Group& group, const NextTrial& next);
  // Creates the trial's session and joins its agent.
  absl::Status StartTrial(const Trial& trial, Lane& lane);
  // Sends the group's request, with the experiment of each of its lanes in
  // flight; false when it has none (the lanes past their deadline end).
  bool Send(Group& group);
  // Reads the group's response and hands each lane its Result; the lanes
  // that could not be served end with the error.
  void Receive(Group& group);
  // The lane's Result: learn, count, and decide (or end the trial).
  absl::Status TakeResult(const v1::Result& result, Lane& lane);
  // The food each of `lanes` whose window just ended ate in it, from the
  // server's score (the lanes whose Results cannot tell).
  void CountFood(const std::vector<Lane*>& lanes);
  // Ends the lane's trial: with its result, or with `status` (the session
  // is closed).
  void EndTrial(Lane& lane, absl::Status status);
  bool Interrupted() const;

  const Sweep& sweep_;
  const client::ConnectOptions connect_;
  const BatchOptions options_;
  const TrialDone done_;
  std::unique_ptr<client::Connection> conn_;
  std::unique_ptr<Stream> stream_;
  std::vector<std::unique_ptr<Group>> groups_;
};

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_BATCH_DRIVER_H_
