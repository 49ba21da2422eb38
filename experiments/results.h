// What a trial measured, the CSV files a sweep writes, and its output
// directory.
//
// OUT/spec.txtpb   the resolved spec (every default filled in)
// OUT/trials.csv   one row per trial, appended as each trial ends:
//   trial             the trial's number (see sweep.proto)
//   agent             the arm's label
//   alpha,depth,scope the grid point (empty where the arm has none)
//   rep               the repetition, from 0
//   seed              the trial's seed (its session's world seed)
//   ticks             ticks the agent played (not idle)
//   food              food the agent ate
//   bumps             failed steps
//   negative_valence  enacted primitive interactions whose valence is < 0
//   valence           the sum of the valences of the enacted interactions
//   memory            what the agent learned (EL composites, RL states);
//                     empty for an external agent
//   wall_s            seconds the trial took
//   steps,turns,idles successful steps, turns, idle ticks
//   food_placed       food units the world placed in the trial (the maze's,
//                     the initial ones and every batch; fewer than the
//                     schedule asks when the maze had no room); empty when
//                     the server does not report it
// OUT/windows.csv  one row per window of `window` ticks of each trial:
//   trial,window,tick_begin,tick_end  window k covers [tick_begin, tick_end)
//   food,bumps,negative_valence,valence,steps,turns  as above, per window
// OUT/enactions.csv  when an arm has record_enactions: one row per trial of
//   such an arm, `trial,enactions`, a letter per tick (EnactionLetter)
// Every column but wall_s is determined by the spec: two runs of one spec
// write the same rows, in the order the trials end.
// Valences are the arm's (sweep.proto Valences), for every kind of agent.
//
// A trial's window rows are written before its trial row, so a trial is
// done exactly when its row is in trials.csv; a crash loses at most the
// trials in flight. Opening a directory to resume drops the rows of
// trials not done and a torn last line.
#ifndef UMWELT_EXPERIMENTS_RESULTS_H_
#define UMWELT_EXPERIMENTS_RESULTS_H_

#include <array>
#include <cstdint>
#include <cstdio>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_set.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "agents/el/valences.h"
#include "experiments/spec.h"
#include "umwelt/v1/world.pb.h"

namespace umwelt::experiments {

// Counts over some ticks of one agent.
struct Counts {
  uint64_t ticks = 0;
  uint64_t food = 0;
  uint64_t bumps = 0;
  uint64_t steps = 0;
  uint64_t turns = 0;
  uint64_t idles = 0;
  uint64_t negative_valence = 0;
  double valence = 0;
};

// What a trial measured, from the session's own tick stream.
struct TrialResult {
  Counts total;
  std::vector<Counts> windows;  // window k: ticks [k·window, (k+1)·window)
  std::optional<uint64_t> memory;
  // SessionInfo.food_placed at the trial's end.
  std::optional<uint64_t> food_placed;
  double wall_s = 0;
  // With SweepArm.record_enactions: the letter of each tick's enaction,
  // tick k at position k (EnactionLetter; 'i' for an idle tick).
  std::string enactions;
};

// The letter of an enaction in enactions.csv: 'S' a successful step, 'b'
// a bump, 'L' and 'R' the turns ('l' and 'r' had they failed).
char EnactionLetter(world::Experiment experiment, bool success);

// Accumulates a TrialResult tick by tick: from the agent's events in the
// session's tick stream (Add(tick, event)), or from what the agent's own
// Results say (Enacted) with the food counted by the server added per
// window (AddFood), which gives the same counts.
class Meter {
 public:
  // `record_enactions`: also keep TrialResult::enactions.
  Meter(const sweep::v1::Valences& valences, uint32_t window,
        bool record_enactions = false);
  // One tick of the tick stream.
  void Add(uint64_t tick, const v1::AgentEvent& event);
  // The agent tried `experiment` at `tick` (it succeeded or not), and ate
  // food or not.
  void Enacted(uint64_t tick, world::Experiment experiment, bool success,
               bool ate_food);
  void Idled(uint64_t tick);
  // `food` units eaten in the window that holds `tick`.
  void AddFood(uint64_t tick, uint64_t food);

  uint32_t window() const { return window_; }
  const TrialResult& result() const { return result_; }
  TrialResult& result() { return result_; }

 private:
  // The total and the window of `tick`.
  std::array<Counts*, 2> CountsAt(uint64_t tick);

  // Writes `letter` at position `tick` of the enactions.
  void Note(uint64_t tick, char letter);

  el::Valences valences_;
  uint32_t window_;
  bool record_enactions_;
  TrialResult result_;
};

inline constexpr char kTrialsHeader[] =
    "trial,agent,alpha,depth,scope,rep,seed,ticks,food,bumps,negative_"
    "valence,valence,memory,wall_s,steps,turns,idles,food_placed";
inline constexpr char kWindowsHeader[] =
    "trial,window,tick_begin,tick_end,food,bumps,negative_valence,valence,"
    "steps,turns";
inline constexpr char kEnactionsHeader[] = "trial,enactions";

// The rows of one trial (each with its '\n'); EnactionsRow is empty for a
// trial of an arm that does not record its enactions.
std::string TrialRow(const Sweep& sweep, const Trial& trial,
                     const TrialResult& result);
std::string WindowRows(const Sweep& sweep, const Trial& trial,
                       const TrialResult& result);
std::string EnactionsRow(const Sweep& sweep, const Trial& trial,
                         const TrialResult& result);
// Whether some arm of `spec` records its enactions (enactions.csv exists).
bool RecordsEnactions(const sweep::v1::SweepSpec& spec);

// A CSV file read back: its header's columns and its rows' fields. Fields
// are never quoted (labels exclude commas).
struct Table {
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;
  // The index of `name` in columns, or -1.
  int Column(absl::string_view name) const;
};
// Reads `path`; a last line without '\n' (torn by a crash) is left out.
// INVALID_ARGUMENT naming the file and line for a row with the wrong
// number of fields; `expected_header` (when not empty) must be the header.
absl::StatusOr<Table> ReadTable(const std::string& path,
                                absl::string_view expected_header);

// Writes `text` to `path` through a temporary file and a rename.
absl::Status WriteFileAtomically(const std::string& path,
                                 absl::string_view text);

// A sweep's output directory, open for appending. Thread-safe.
class ResultsDir {
 public:
  enum class Mode {
    // A directory that already holds trials is an error
    // (FAILED_PRECONDITION: "add --resume or choose another --out").
    kNew,
    // spec.txtpb must be the same spec (FAILED_PRECONDITION otherwise); the
    // trials already in trials.csv are done, and the rows of unfinished
    // trials are dropped.
    kResume,
    // Whatever the directory holds is replaced.
    kOverwrite,
  };
  // Creates `dir` if needed and writes spec.txtpb and the CSV headers (or
  // keeps what it resumes). `spec_text` is what spec.txtpb holds
  // (SpecText, and the --agent-cmd as a comment when one is given).
  static absl::StatusOr<std::unique_ptr<ResultsDir>> Open(
      const std::string& dir, const Sweep& sweep, const std::string& spec_text,
      Mode mode);
  ~ResultsDir();

  const std::string& dir() const { return dir_; }
  bool Done(uint64_t trial) const;
  uint64_t done_count() const;

  // Appends the trial's window rows, then its row, and flushes both.
  // INTERNAL naming the file when a write fails.
  absl::Status Append(const Trial& trial, const TrialResult& result);

 private:
  ResultsDir(std::string dir, const Sweep& sweep) : dir_(dir), sweep_(sweep) {}

  const std::string dir_;
  const Sweep& sweep_;
  mutable absl::Mutex mu_;
  absl::flat_hash_set<uint64_t> done_ ABSL_GUARDED_BY(mu_);
  FILE* trials_ ABSL_GUARDED_BY(mu_) = nullptr;
  FILE* windows_ ABSL_GUARDED_BY(mu_) = nullptr;
  FILE* enactions_ ABSL_GUARDED_BY(mu_) = nullptr;  // null: none recorded
};

// The numbers of the trials a resolved spec runs, in order (those of
// skipped arms left out).
std::vector<uint64_t> TrialNumbers(const sweep::v1::SweepSpec& spec);

// `umwelt merge`: joins the output directories of a sharded sweep (or of
// any runs of one spec) into `out`: the spec, then every trial's rows once,
// sorted by trial (and window). The directories must hold the same
// spec.txtpb (FAILED_PRECONDITION naming the first that differs); a trial
// found twice must have the same rows but for wall_s (FAILED_PRECONDITION
// naming it otherwise). `missing` is set to the trials of the spec that no
// directory holds.
absl::Status Merge(const std::vector<std::string>& dirs, const std::string& out,
                   std::vector<uint64_t>* missing);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_RESULTS_H_
