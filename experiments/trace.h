// Enaction traces: the sequence of an agent's enactions at a glance, as
// Georgeon and his co-authors draw them in their papers on enactive agents
// — one column per tick, the enacted primitive as a glyph (one shape per
// experiment, filled when it succeeded), its valence as a bar below it,
// and above it the intention the agent said it was enacting
// (Experiment.annotation) as a bracket over the ticks it took.
//
// A trace is made from per-tick rows: read from a recording
// (ReadRecordingTrace), taken from tick stream messages (AddTraceRows), or
// made by hand. WriteTrace draws them into a PNG (with gnuplot) and writes
// them as CSV beside it; a long run folds into bands of `ticks_per_row`
// ticks, one band per agent and row.
//
//   TraceSelection only{.agent = "agent-1"};
//   auto rows = ReadRecordingTrace("s-0001.umwrec", only, el::Valences());
//   if (!rows.ok()) return rows.status();
//   absl::Status s = WriteTrace(*rows, TraceOptions(), "out/trace.png");
//   // out/trace.png and out/trace.csv
//
// Brackets come from the annotation values "step" (the experiment's place
// in its intention, 0-based) and "length" (the intention's primitive
// steps), and the text (its label); "random" = 1 draws the bracket of an
// intention picked at random (α) in another colour. Rows without them
// (an agent that does not annotate, an RL agent) get glyphs and bars
// only. Pure functions but for the files and the gnuplot child they
// name; safe from any thread.
#ifndef UMWELT_EXPERIMENTS_TRACE_H_
#define UMWELT_EXPERIMENTS_TRACE_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "agents/el/valences.h"
#include "umwelt/v1/world.pb.h"
#include "world/world.h"

namespace umwelt::experiments {

// One agent's tick.
struct TraceRow {
  uint64_t tick = 0;
  std::string agent;
  // Unset when the body idled.
  std::optional<world::Experiment> experiment;
  bool success = false;
  // The enacted primitive's valence; unset when idle.
  std::optional<double> valence;
  // What the agent said of its experiment; empty when nothing.
  v1::Annotation annotation;
};

// Which rows of a tick stream or recording a trace keeps.
struct TraceSelection {
  std::string agent;  // empty: every agent
  std::optional<uint64_t> from_tick;
  std::optional<uint64_t> to_tick;  // inclusive

  bool Keeps(uint64_t tick, const std::string& agent_id) const;
};

// Appends the rows of `tick` that `selection` keeps, one per agent event,
// with valences under `valences`.
void AddTraceRows(const v1::Tick& tick, const TraceSelection& selection,
                  const el::Valences& valences, std::vector<TraceRow>* rows);

// The rows of the recording `file`. INVALID_ARGUMENT (a usage error) for a
// file that cannot be read or is not a recording (the reader's message),
// an agent the recording does not hold (naming those it holds), or a
// selection that holds no tick (naming the ticks it has); DATA_LOSS for a
// recording damaged mid-file.
absl::StatusOr<std::vector<TraceRow>> ReadRecordingTrace(
    const std::string& file, const TraceSelection& selection,
    const el::Valences& valences);

struct TraceOptions {
  // Ticks per band; a longer run folds into more bands. 10 to 1000.
  uint32_t ticks_per_row = 100;
  // The gnuplot program (looked up on PATH without a '/').
  std::string gnuplot = "gnuplot";
  // Above the picture; empty: none.
  std::string title;
  // What a valence bar's scale is made from (the largest |valence|).
  el::Valences valences;
};

// The CSV of `rows`: a header line, then one line per row:
//   tick,agent,experiment,success,valence,text,<value names>
// experiment is step, turn_left, turn_right or idle (success and valence
// empty then); success 1 or 0; text the annotation's; then one column per
// annotation value name, in the order they first appear in `rows` (a
// name that is also one of the columns before it gets "annotation."
// before it), empty where a row does not have it.
std::string TraceCsv(absl::Span<const TraceRow> rows);

// The PNG's pixel size for `rows`: as WriteTrace makes it.
struct TraceSize {
  int width = 0;
  int height = 0;
  int bands = 0;
};
TraceSize TraceSizeOf(absl::Span<const TraceRow> rows,
                      const TraceOptions& options);

// The most bands a picture holds (past it WriteTrace refuses: narrow the
// selection).
inline constexpr int kMaxTraceBands = 200;

// Writes the trace of `rows` to `png` (a path ending in ".png"), the CSV
// beside it (the same path ending in ".csv"), and, for gnuplot, the script
// and data (".gp", ".dat", removed once drawn). INVALID_ARGUMENT for no
// rows, a path that does not end in ".png", options out of range or more
// than kMaxTraceBands bands; FAILED_PRECONDITION when gnuplot cannot run;
// INTERNAL when it fails (its messages quoted); the file's error when a
// file cannot be written.
absl::Status WriteTrace(absl::Span<const TraceRow> rows,
                        const TraceOptions& options, const std::string& png);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_TRACE_H_
