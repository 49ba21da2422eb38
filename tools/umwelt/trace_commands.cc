#include "tools/umwelt/trace_commands.h"

#include <sys/stat.h>

#include <algorithm>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "client/config_file.h"
#include "client/describe.h"
#include "client/exit_codes.h"
#include "experiments/trace.h"
#include "tools/umwelt/cli_checks.h"

namespace umwelt::client {
namespace {

using experiments::TraceRow;
using experiments::TraceSelection;

// A failure's exit code: a usage error (the command line or a file it
// names) for INVALID_ARGUMENT, else a runtime error.
int Fail(std::ostream& err, const absl::Status& status) {
  err << "umwelt: " << status.message() << std::endl;
  return absl::IsInvalidArgument(status) ? kExitUsage : kExitError;
}

// The --valences file, read as umwelt-el reads it; a file that cannot be
// read is a usage error.
absl::StatusOr<el::Valences> LoadValences(const std::string& file) {
  if (file.empty()) return el::Valences();
  auto text = client::ReadTextFile(file);
  if (!text.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("--valences: ", text.status().message()));
  }
  return el::ParseValences(*text, file);
}

absl::Status CheckFlags(const TraceFlags& flags) {
  if (flags.from_tick && flags.to_tick && *flags.to_tick < *flags.from_tick) {
    return absl::InvalidArgumentError(
        absl::StrCat("--to-tick ", *flags.to_tick, " lies before --from-tick ",
                     *flags.from_tick, ": the range is empty"));
  }
  if (!absl::EndsWith(flags.out, ".png")) {
    return absl::InvalidArgumentError(
        absl::StrCat("--out ", flags.out,
                     " must end in .png (the CSV is written beside it)"));
  }
  return absl::OkStatus();
}

// Whether `source` names a recording file rather than a session.
bool IsFile(const std::string& source) {
  struct stat st {};
  return stat(source.c_str(), &st) == 0 || absl::EndsWith(source, ".umwrec") ||
         source.find('/') != std::string::npos;
}

// INVALID_ARGUMENT unless the session holds the agent asked for.
absl::Status CheckAgent(const v1::SessionInfo& info,
                        const TraceSelection& selection) {
  if (selection.agent.empty()) return absl::OkStatus();
  std::vector<std::string> ids;
  for (const v1::AgentInfo& a : info.agents()) {
    if (a.agent_id() == selection.agent) return absl::OkStatus();
    ids.push_back(a.agent_id());
  }
  return absl::InvalidArgumentError(absl::StrCat(
      "session ", info.session_id(), " has no agent '", selection.agent,
      "' (its agents: ", ids.empty() ? "none" : absl::StrJoin(ids, ", "), ")"));
}

// The session's last resolved tick the trace reads to, or why there is
// none in the range asked for.
absl::StatusOr<uint64_t> LastTick(const v1::SessionInfo& info,
                                  const TraceSelection& selection) {
  if (info.tick() == 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "session ", info.session_id(), " has resolved no tick yet"));
  }
  uint64_t last = info.tick() - 1;
  if (selection.to_tick) last = std::min(last, *selection.to_tick);
  if (selection.from_tick.value_or(0) > last) {
    return absl::InvalidArgumentError(absl::StrCat(
        "session ", info.session_id(), " has resolved ticks up to ",
        info.tick() - 1, "; --from-tick ", *selection.from_tick,
        " lies past them"));
  }
  return last;
}

// The rows of a session, from its tick stream: from --from-tick (or 0) to
// the last tick resolved when it was asked.
absl::StatusOr<std::vector<TraceRow>> ReadSessionTrace(
    const Connection& conn, const std::string& id,
    const TraceSelection& selection, const el::Valences& valences) {
  auto info = conn.GetSession(id);
  if (!info.ok()) return info.status();
  if (absl::Status s = CheckAgent(*info, selection); !s.ok()) return s;
  auto last = LastTick(*info, selection);
  if (!last.ok()) return last.status();
  v1::StreamTicksRequest request;
  request.set_session_id(id);
  request.set_from_tick(selection.from_tick.value_or(0));
  auto reader = conn.StreamTicks(
      request,
      absl::Now() + std::max(conn.options().timeout, absl::Minutes(2)));
  std::vector<TraceRow> rows;
  v1::StreamTicksResponse msg;
  while (reader->Read(&msg)) {
    if (!msg.has_tick()) continue;
    experiments::AddTraceRows(msg.tick(), selection, valences, &rows);
    if (msg.tick().tick() >= *last) {
      reader->Stop();
      return rows;
    }
  }
  if (absl::Status s = reader->Finish(); !s.ok()) {
    return absl::Status(
        s.code(),
        absl::StrCat(s.message(), absl::IsFailedPrecondition(s)
                                      ? " (--from-tick chooses where to start)"
                                      : ""));
  }
  return rows;
}

absl::StatusOr<std::vector<TraceRow>> ReadRows(const ConnectOptions& connect,
                                               const TraceFlags& flags,
                                               const el::Valences& valences) {
  TraceSelection selection{flags.agent, flags.from_tick, flags.to_tick};
  if (IsFile(flags.source)) {
    return experiments::ReadRecordingTrace(flags.source, selection, valences);
  }
  auto conn = Connection::Open(connect);
  if (!conn.ok()) return conn.status();
  auto rows = ReadSessionTrace(**conn, flags.source, selection, valences);
  if (rows.ok() && rows->empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("session ", flags.source, " holds no tick of ",
                     flags.agent.empty() ? "any agent" : flags.agent,
                     " in the range asked for"));
  }
  return rows;
}

}  // namespace

int TraceCommand(const ConnectOptions& connect, const TraceFlags& flags,
                 std::ostream& out, std::ostream& err) {
  if (absl::Status s = CheckFlags(flags); !s.ok()) return Fail(err, s);
  auto valences = LoadValences(flags.valences_file);
  if (!valences.ok()) return Fail(err, valences.status());
  auto rows = ReadRows(connect, flags, *valences);
  if (!rows.ok()) {
    if (absl::IsInvalidArgument(rows.status()) ||
        absl::IsDataLoss(rows.status())) {
      return Fail(err, rows.status());
    }
    err << "umwelt: " << DescribeStatus(rows.status()) << std::endl;
    return kExitError;
  }
  experiments::TraceOptions options;
  options.ticks_per_row = flags.ticks_per_row;
  options.gnuplot = flags.gnuplot;
  options.valences = *valences;
  options.title = absl::StrCat("enaction trace of ", flags.source,
                               flags.agent.empty() ? "" : ", ", flags.agent);
  if (absl::Status s = experiments::WriteTrace(*rows, options, flags.out);
      !s.ok()) {
    return Fail(err, s);
  }
  const experiments::TraceSize size = experiments::TraceSizeOf(*rows, options);
  const std::string csv = flags.out.substr(0, flags.out.size() - 4) + ".csv";
  out << flags.out << ": " << size.width << "x" << size.height << ", "
      << size.bands << (size.bands == 1 ? " band" : " bands") << " of "
      << flags.ticks_per_row << " ticks\n"
      << csv << ": " << rows->size() << " rows\n";
  return kExitOk;
}

TraceCommands::TraceCommands(CLI::App& app) {
  trace_cmd_ = app.add_subcommand(
      "trace",
      "draw an agent's enaction trace (a glyph per enacted primitive, its "
      "valence, the intention it belonged to) from a recording or a "
      "session, as a PNG and a CSV beside it");
  trace_cmd_
      ->add_option("source", flags_.source,
                   "a recording (.umwrec), or the id of a session on --server")
      ->required();
  trace_cmd_
      ->add_option("--out", flags_.out,
                   "the PNG to write (and the CSV "
                   "beside it, .csv for .png)")
      ->capture_default_str();
  trace_cmd_->add_option("--agent", flags_.agent,
                         "only this agent (default: every agent)");
  from_opt_ =
      trace_cmd_
          ->add_option("--from-tick", from_tick_, "the first tick to trace")
          ->check(WholeNumber());
  to_opt_ =
      trace_cmd_->add_option("--to-tick", to_tick_, "the last tick to trace")
          ->check(WholeNumber());
  trace_cmd_->add_option("--valences", flags_.valences_file,
                         "the valences the bars show (umwelt-el --valences; "
                         "default the paper's)");
  trace_cmd_
      ->add_option("--ticks-per-row", flags_.ticks_per_row,
                   "ticks per row: a longer run folds into more rows")
      ->capture_default_str()
      ->check(CLI::Range(10u, 1000u));
  trace_cmd_->add_option("--gnuplot", flags_.gnuplot, "the gnuplot program")
      ->capture_default_str();
  trace_cmd_->footer(
      "Exit status: 0; 2 for a bad flag, a file that is not a recording, an "
      "agent it does not hold or a range without ticks; 1 when a call "
      "fails, the recording is damaged mid-file or gnuplot cannot draw.");
}

std::optional<int> TraceCommands::Run(const ConnectOptions& connect,
                                      std::ostream& out, std::ostream& err) {
  if (!trace_cmd_->parsed()) return std::nullopt;
  if (from_opt_->count() > 0) flags_.from_tick = from_tick_;
  if (to_opt_->count() > 0) flags_.to_tick = to_tick_;
  return TraceCommand(connect, flags_, out, err);
}

}  // namespace umwelt::client
