#include "tools/umwelt/recording_commands.h"

#include <algorithm>
#include <cstdio>
#include <deque>
#include <map>
#include <memory>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "client/describe.h"
#include "client/tick_display.h"
#include "google/protobuf/util/json_util.h"
#include "grpcpp/client_context.h"
#include "server/record/recording.h"
#include "server/record/resimulator.h"
#include "tools/umwelt/cli_checks.h"
#include "tools/umwelt/commands.h"
#include "umwelt/v1/recording.grpc.pb.h"
#include "wire/body_kind.h"
#include "wire/convert.h"

namespace umwelt::client {
namespace {

int Unreadable(std::ostream& err, const std::string& file,
               const absl::Status& status) {
  std::string message(status.message());
  if (message.rfind(file, 0) != 0) message = absl::StrCat(file, ": ", message);
  err << "umwelt: " << message << std::endl;
  return kExitUsage;
}

void Warnings(std::ostream& err, const std::string& file,
              const record::RecordingReader& reader) {
  for (const auto& s : reader.skipped()) {
    err << "umwelt: warning: " << file << ": " << s << std::endl;
  }
  if (auto w = reader.warning()) {
    err << "umwelt: warning: " << file << ": " << *w << std::endl;
  }
}

std::string ClockName(const v1::Clock& clock) {
  if (clock.mode() == v1::CLOCK_MODE_REALTIME) {
    return absl::StrCat("realtime, period ", clock.period_ms(), " ms");
  }
  return absl::StrCat("lockstep, deadline ", clock.deadline_ms(), " ms");
}

// Ends a reading of `file`: prints the reader's warnings; kExitError when
// the file is damaged mid-file, else kExitOk.
int ReadingDone(const std::string& file, const record::RecordingReader& reader,
                std::ostream& err) {
  Warnings(err, file, reader);
  if (!reader.status().ok()) {
    err << "umwelt: " << file << ": " << reader.status().message() << std::endl;
    return kExitError;
  }
  return kExitOk;
}

// What a summary tells of a recording's entries.
struct Contents {
  std::vector<v1::RecordedAgent> agents;
  std::map<std::string, uint64_t> left;  // agent id -> tick it left at
  std::optional<v1::Tick> last;
  std::optional<v1::RecordingEnd> end;
  std::optional<uint64_t> first_tick;
  uint64_t ticks = 0;
  uint64_t keyframes = 0;
};

// Reads the rest of the recording. A fork's agents are its header's.
Contents ReadContents(record::RecordingReader& reader) {
  Contents c;
  v1::RecordingEntry entry;
  while (reader.Next(&entry)) {
    if (entry.has_joined()) c.agents.push_back(entry.joined().agent());
    if (entry.has_left()) c.left[entry.left().agent_id()] = entry.left().tick();
    if (entry.has_keyframe()) ++c.keyframes;
    if (entry.has_end()) c.end = entry.end();
    if (entry.has_tick()) {
      ++c.ticks;
      if (!c.first_tick) c.first_tick = entry.tick().tick();
      c.last = entry.tick();
    }
  }
  const v1::RecordingHeader& h = reader.header();
  if (h.has_initial_state()) {
    c.agents.assign(h.agents().begin(), h.agents().end());
  }
  return c;
}

// The summary's lines on the file and the session's config.
void PrintSetup(const std::string& file, const record::RecordingReader& reader,
                std::ostream& out) {
  const v1::RecordingHeader& h = reader.header();
  const v1::SessionConfig& c = h.config();
  out << "recording   " << file << "\n";
  out << "format      version " << reader.format_version() << ", server "
      << h.server_version() << ", protocol " << h.protocol() << " revision "
      << h.protocol_revision() << "\n";
  out << "session     " << h.session_id();
  if (!c.name().empty()) out << " \"" << c.name() << "\"";
  out << "\n";
  if (h.has_initial_state()) {
    out << "forked      from a recorded state at tick " << h.start_tick()
        << "\n";
  }
  uint32_t width = 0, height = 0;
  if (auto sim = record::Resimulator::Create(h); sim.ok()) {
    width = static_cast<uint32_t>((*sim)->world().maze().width());
    height = static_cast<uint32_t>((*sim)->world().maze().height());
  }
  out << "maze        " << DescribeMazeSource(c.maze(), width, height) << "\n";
  out << "seed        " << c.seed() << "\n";
  out << "tick limit  " << c.tick_limit() << "\n";
  out << "clock       " << ClockName(c.clock()) << "\n";
  out << "food        " << c.food().initial() << " at tick 0, "
      << c.food().batch() << " every " << c.food().period() << " ticks\n";
}

// The summary's lines on the agents, the ticks and the last scores.
void PrintPlay(const Contents& c, std::ostream& out) {
  out << "agents      " << c.agents.size() << "\n";
  for (const auto& a : c.agents) {
    out << "  " << a.agent_id() << "  " << wire::BodyName(a.body());
    if (!a.name().empty()) out << "  \"" << a.name() << "\"";
    out << "  joined at tick " << a.joined_tick();
    if (auto it = c.left.find(a.agent_id()); it != c.left.end()) {
      out << ", left at tick " << it->second;
    }
    out << "\n";
  }
  if (c.first_tick) {
    out << "ticks       " << c.ticks << " (" << *c.first_tick << " to "
        << c.last->tick() << "), " << c.keyframes << " keyframes\n";
  } else {
    out << "ticks       0, " << c.keyframes << " keyframes\n";
  }
  if (c.last) {
    out << "scores      after tick " << c.last->tick() << "\n";
    for (const auto& s : c.last->scores()) {
      out << absl::StrFormat(
          "  %s  food %d  bumps %d  steps %d  idles %d  reward %.2f\n",
          s.agent_id(), s.food(), s.bumps(), s.steps(), s.idles(), s.reward());
    }
    out << absl::StrFormat("final hash  %016x\n", c.last->state_hash());
  }
}

// The summary's line on whether the file holds the whole session.
void PrintComplete(const std::optional<v1::RecordingEnd>& end,
                   const record::RecordingReader& reader, std::ostream& out) {
  const bool damaged = !reader.status().ok() || !reader.skipped().empty();
  if (end && !reader.warning() && !damaged) {
    out << "complete    yes: " << wire::EpisodeStatusName(end->status())
        << " at tick " << end->tick() << " (" << end->message() << ")\n";
  } else {
    out << "complete    no: "
        << (!reader.status().ok() ? "the file is damaged mid-file"
            : reader.warning()    ? "the file ends inside a record"
            : damaged             ? "damaged ranges were skipped"
            : end                 ? end->message()
                                  : "the file ends before the session's end")
        << "\n";
  }
}

int Summary(const ReplayFlags& flags, record::RecordingReader& reader,
            std::ostream& out, std::ostream& err) {
  const Contents contents = ReadContents(reader);
  PrintSetup(flags.file, reader, out);
  PrintPlay(contents, out);
  PrintComplete(contents.end, reader, out);
  out.flush();
  return ReadingDone(flags.file, reader, err);
}

int Export(const ReplayFlags& flags, record::RecordingReader& reader,
           std::ostream& out, std::ostream& err) {
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = false;
  options.preserve_proto_field_names = true;
  v1::RecordingEntry entry;
  std::string line;
  while (reader.Next(&entry)) {
    if (!entry.has_tick()) continue;
    const uint64_t t = entry.tick().tick();
    if (flags.from_tick && t < *flags.from_tick) continue;
    if (flags.to_tick && t > *flags.to_tick) break;
    line.clear();
    (void)google::protobuf::util::MessageToJsonString(entry.tick(), &line,
                                                      options);
    out << line << "\n";
  }
  out.flush();
  return ReadingDone(flags.file, reader, err);
}

// The display of a replay: frames on a terminal (unless --lines), sized
// as watch sizes them, else lines.
TickDisplay::Options ReplayDisplay(const ReplayFlags& flags,
                                   const v1::RecordingHeader& header) {
  TickDisplay::Options options;
  options.style = flags.terminal && !flags.lines ? TickDisplay::Style::kFrames
                                                 : TickDisplay::Style::kLines;
  options.render.tick_limit = header.config().tick_limit();
  if (flags.terminal_columns > 0 && flags.terminal_rows > 0) {
    // As watch does: room for the border, the status lines and the agents.
    const int agents = std::max(1, header.agents_size());
    options.render.max_columns = std::max(1, flags.terminal_columns - 2);
    options.render.max_rows =
        std::max(1, flags.terminal_rows - 2 - (agents + 4));
  }
  return options;
}

// A TickDisplay paced at `speed` ticks a second (0: as fast as they come)
// from tick `from` on.
class PacedDisplay {
 public:
  PacedDisplay(TickDisplay& display, double speed, uint64_t from)
      : display_(display), speed_(speed), from_(from) {}

  absl::Status Show(const v1::StreamTicksResponse& msg) {
    if (msg.has_tick() && speed_ > 0 && msg.tick().tick() >= from_) {
      absl::SleepFor(next_ - absl::Now());
      next_ = std::max(next_, absl::Now() - absl::Seconds(1)) +
              absl::Seconds(1.0 / speed_);
    }
    return display_.Take(msg);
  }

 private:
  TickDisplay& display_;
  const double speed_;
  const uint64_t from_;
  absl::Time next_ = absl::Now();
};

// How the reading of a replay ended.
struct ReplayEnd {
  bool stopped = false;    // at --to-tick
  uint64_t last_tick = 0;  // one past the last tick read
  std::optional<v1::RecordingEnd> end;
};

// Shows the recording's keyframes and ticks. Messages from the newest
// keyframe at or before --from-tick are held until the first one past it,
// then everything is shown as it is read, up to --to-tick. The display's
// error, if it fails.
absl::Status ReplayEntries(const ReplayFlags& flags,
                           record::RecordingReader& reader,
                           PacedDisplay& display, ReplayEnd* how) {
  const uint64_t from = flags.from_tick.value_or(0);
  std::deque<v1::StreamTicksResponse> held;
  bool started = false;
  how->last_tick = reader.header().start_tick();
  v1::RecordingEntry entry;
  while (!how->stopped && reader.Next(&entry)) {
    if (entry.has_end()) how->end = entry.end();
    v1::StreamTicksResponse msg;
    if (entry.has_keyframe()) {
      if (!started && entry.keyframe().tick() <= from) held.clear();
      *msg.mutable_keyframe() = entry.keyframe();
    } else if (entry.has_tick()) {
      how->last_tick = entry.tick().tick() + 1;
      *msg.mutable_tick() = entry.tick();
    } else {
      continue;
    }
    if (!started) {
      held.push_back(std::move(msg));
      const bool past = held.back().has_tick()
                            ? held.back().tick().tick() >= from
                            : held.back().keyframe().tick() > from;
      if (!past) continue;
      started = true;
      for (const auto& m : held) {
        if (auto s = display.Show(m); !s.ok()) return s;
      }
      held.clear();
    } else if (auto s = display.Show(msg); !s.ok()) {
      return s;
    }
    if (flags.to_tick && entry.has_tick() &&
        entry.tick().tick() >= *flags.to_tick) {
      how->stopped = true;
    }
  }
  for (const auto& m : held) (void)display.Show(m);
  return absl::OkStatus();
}

// The end of stream a replay closes with: why it stopped where it did.
v1::StreamTicksResponse ReplayEndMessage(const ReplayFlags& flags,
                                         const record::RecordingReader& reader,
                                         const ReplayEnd& how) {
  v1::StreamTicksResponse last;
  auto* e = last.mutable_end();
  e->set_reason(v1::StreamEnd::REASON_SESSION_ENDED);
  if (how.stopped) {
    e->set_message(absl::StrCat("replay stopped after tick ", *flags.to_tick,
                                " (--to-tick)"));
  } else if (how.end && !reader.warning()) {
    e->set_message(absl::StrCat("recording of session ",
                                reader.header().session_id(), " ends at tick ",
                                how.last_tick, ": ", how.end->message()));
  } else {
    e->set_message(absl::StrCat("recording of session ",
                                reader.header().session_id(),
                                " ends early, at tick ", how.last_tick));
  }
  return last;
}

int Show(const ReplayFlags& flags, record::RecordingReader& reader,
         std::ostream& out, std::ostream& err) {
  const bool frames = flags.terminal && !flags.lines;
  TickDisplay display(ReplayDisplay(flags, reader.header()), &out, &err);
  PacedDisplay paced(display,
                     flags.speed ? *flags.speed : (frames ? 10.0 : 0.0),
                     flags.from_tick.value_or(0));
  ReplayEnd how;
  if (absl::Status s = ReplayEntries(flags, reader, paced, &how); !s.ok()) {
    display.Close();
    err << "umwelt: " << flags.file << ": " << s.message() << std::endl;
    return kExitError;
  }
  (void)display.Take(ReplayEndMessage(flags, reader, how));
  display.Close();
  out.flush();
  return ReadingDone(flags.file, reader, err);
}

}  // namespace

int ReplayCommand(const ReplayFlags& flags, std::ostream& out,
                  std::ostream& err) {
  if (!flags.export_format.empty() && flags.export_format != "jsonl") {
    err << "umwelt: --export " << flags.export_format
        << " is not a known format (jsonl)" << std::endl;
    return kExitUsage;
  }
  if (flags.from_tick && flags.to_tick && *flags.to_tick < *flags.from_tick) {
    err << "umwelt: --to-tick " << *flags.to_tick << " lies before --from-tick "
        << *flags.from_tick << std::endl;
    return kExitUsage;
  }
  auto reader =
      record::RecordingReader::OpenFile(flags.file, {.salvage = flags.salvage});
  if (!reader.ok()) return Unreadable(err, flags.file, reader.status());
  if (flags.summary) return Summary(flags, **reader, out, err);
  if (!flags.export_format.empty()) return Export(flags, **reader, out, err);
  return Show(flags, **reader, out, err);
}

int VerifyCommand(const std::string& file, std::ostream& out,
                  std::ostream& err) {
  auto reader = record::RecordingReader::OpenFile(file);
  if (!reader.ok()) return Unreadable(err, file, reader.status());
  auto sim = record::Resimulator::Create((*reader)->header());
  if (!sim.ok()) return Unreadable(err, file, sim.status());
  v1::RecordingEntry entry;
  uint64_t offset = 0;
  while ((*reader)->Next(&entry, &offset)) {
    if (auto s = (*sim)->Apply(entry); !s.ok()) {
      err << "umwelt: " << file << ": byte offset " << offset << ": "
          << s.message() << std::endl;
      return kExitUsage;
    }
    if (const auto& d = (*sim)->divergence()) {
      out << file << ": diverges at tick " << d->tick << " (" << d->what << ")"
          << std::endl;
      err << "umwelt: " << file << ": the re-simulation diverges at tick "
          << d->tick << std::endl;
      return kExitError;
    }
  }
  if (!(*reader)->status().ok()) {
    err << "umwelt: " << file << ": " << (*reader)->status().message()
        << std::endl;
    return kExitUsage;
  }
  Warnings(err, file, **reader);
  const uint64_t start = (*reader)->header().start_tick();
  out << file << ": " << (*sim)->ticks_checked() << " ticks re-simulated";
  if ((*sim)->ticks_checked() > 0) {
    out << " (" << start << " to " << (*sim)->tick() - 1 << ")";
  }
  out << ", every state hash identical";
  if ((*reader)->warning()) out << " (the file ends early)";
  out << std::endl;
  return kExitOk;
}

namespace {

// Re-simulates the recording `reader` reads up to the start of --at-tick,
// into `sim`. The exit code when it cannot get there, else nullopt.
std::optional<int> ResimulateTo(const ForkFlags& flags,
                                record::RecordingReader& reader,
                                record::Resimulator& sim, std::ostream& err) {
  v1::RecordingEntry entry;
  while (reader.Next(&entry)) {
    // Stop before the input log of the tick: the joins while it was open
    // belong to the state.
    if (sim.tick() == flags.at_tick &&
        (entry.has_inputs() || entry.has_tick() || entry.has_end())) {
      break;
    }
    if (auto s = sim.Apply(entry); !s.ok()) {
      return Unreadable(err, flags.file, s);
    }
    if (const auto& d = sim.divergence()) {
      err << "umwelt: " << flags.file
          << ": the recording does not re-simulate (" << d->what
          << "); `umwelt verify` tells more" << std::endl;
      return kExitError;
    }
  }
  if (sim.tick() != flags.at_tick) {
    err << "umwelt: " << flags.file << " holds ticks up to " << sim.tick()
        << "; --at-tick " << flags.at_tick << " is past its end" << std::endl;
    return kExitUsage;
  }
  if (!reader.status().ok()) {
    return Unreadable(err, flags.file, reader.status());
  }
  return std::nullopt;
}

// The new session and the bodies its agents take over.
void PrintFork(const ForkFlags& flags, const v1::ForkSessionRequest& req,
               const v1::ForkSessionResponse& resp, std::ostream& out) {
  if (flags.json) {
    out << ToJson(resp.session());
    return;
  }
  out << resp.session().session_id() << "\n";
  out << "forked from " << flags.file << " at tick " << flags.at_tick
      << "; agents join as usual and take over these bodies in order:\n";
  for (const auto& b : req.state().bodies()) {
    if (!b.active()) continue;
    out << "  " << b.agent_id() << "  " << wire::BodyName(b.spec()) << "\n";
  }
  out.flush();
}

}  // namespace

int ForkCommand(const ConnectOptions& connect, const ForkFlags& flags,
                std::ostream& out, std::ostream& err) {
  auto reader = record::RecordingReader::OpenFile(flags.file);
  if (!reader.ok()) return Unreadable(err, flags.file, reader.status());
  const v1::RecordingHeader& header = (*reader)->header();
  if (flags.at_tick >= header.config().tick_limit()) {
    err << "umwelt: --at-tick " << flags.at_tick
        << " is not before the session's tick limit "
        << header.config().tick_limit() << std::endl;
    return kExitUsage;
  }
  if (flags.at_tick < header.start_tick()) {
    err << "umwelt: --at-tick " << flags.at_tick << " lies before tick "
        << header.start_tick() << ", where this recording starts" << std::endl;
    return kExitUsage;
  }
  auto sim = record::Resimulator::Create(header);
  if (!sim.ok()) return Unreadable(err, flags.file, sim.status());
  if (std::optional<int> code = ResimulateTo(flags, **reader, **sim, err)) {
    return *code;
  }
  v1::ForkSessionRequest req;
  *req.mutable_config() = header.config();
  *req.mutable_state() = (*sim)->State();
  req.mutable_state()->set_session_id(header.session_id());
  req.set_name(flags.name.empty()
                   ? absl::StrCat("fork of ", header.session_id(), " at tick ",
                                  flags.at_tick)
                   : flags.name);
  auto conn = Connection::Open(connect);
  if (!conn.ok()) {
    err << "umwelt: " << DescribeStatus(conn.status()) << std::endl;
    return kExitError;
  }
  auto forked = (*conn)->ForkSession(req);
  if (!forked.ok()) {
    err << "umwelt: " << DescribeStatus(forked.status()) << std::endl;
    return kExitError;
  }
  PrintFork(flags, req, *forked, out);
  return kExitOk;
}

int ListRecordingsCommand(const ConnectOptions& connect, bool json,
                          std::ostream& out, std::ostream& err) {
  auto conn = Connection::Open(connect);
  if (!conn.ok()) {
    err << "umwelt: " << DescribeStatus(conn.status()) << std::endl;
    return kExitError;
  }
  auto list = (*conn)->ListRecordings();
  if (!list.ok()) {
    err << "umwelt: " << DescribeStatus(list.status()) << std::endl;
    return kExitError;
  }
  const v1::ListRecordingsResponse& resp = *list;
  if (json) {
    out << ToJson(resp);
    return kExitOk;
  }
  if (resp.recordings().empty()) {
    out << "no recordings\n";
    return kExitOk;
  }
  for (const auto& r : resp.recordings()) {
    out << r.name() << "  " << r.size_bytes() << " bytes";
    if (!r.error().empty()) {
      out << "  unreadable: " << r.error();
    } else if (!r.config().name().empty()) {
      out << "  \"" << r.config().name() << "\"";
    }
    out << "\n";
  }
  return kExitOk;
}

// The command line ----------------------------------------------------------

RecordingCommands::RecordingCommands(CLI::App& app) {
  AddReplay(app);
  verify_cmd_ = app.add_subcommand(
      "verify",
      "re-simulate a recording from its header and input log and check "
      "every tick's state hash");
  verify_cmd_->add_option("file", verify_file_, "a recording (.umwrec)")
      ->required();
  verify_cmd_->footer(
      "Exit status: 0 when every hash is identical, 1 naming the first "
      "divergent tick, 2 for an unreadable or damaged file.");

  fork_cmd_ = app.add_subcommand(
      "fork",
      "open a live session on the server in a recording's state at a tick; "
      "agents then join it as usual and take over the recorded bodies");
  fork_cmd_->add_option("file", fork_.file, "a recording (.umwrec)")
      ->required();
  fork_cmd_->add_option("--at-tick", fork_.at_tick, "the tick to start at")
      ->required()
      ->check(WholeNumber());
  fork_cmd_->add_option("--name", fork_.name, "a label for the new session");
  fork_cmd_->add_flag("--json", fork_.json,
                      "print the new session's SessionInfo as JSON");

  recordings_cmd_ = app.add_subcommand(
      "recordings", "the recordings the server keeps (its --record-dir)");
  recordings_cmd_->add_flag("--json", json_, "print the response as JSON");
}

void RecordingCommands::AddReplay(CLI::App& app) {
  replay_cmd_ = app.add_subcommand(
      "replay",
      "show a recording as watch shows a live session (frames on a "
      "terminal, lines otherwise), or summarise or export it");
  replay_cmd_->add_option("file", replay_.file, "a recording (.umwrec)")
      ->required();
  speed_opt_ =
      replay_cmd_
          ->add_option("--speed", speed_,
                       "ticks per second; 0 as fast as possible (default: "
                       "10 in frames, 0 in lines)")
          ->check(CLI::Range(0.0, 1e6));
  from_opt_ =
      replay_cmd_
          ->add_option("--from-tick", from_tick_,
                       "start at the newest keyframe at or before this tick, "
                       "paced from this tick on")
          ->check(WholeNumber());
  to_opt_ =
      replay_cmd_->add_option("--to-tick", to_tick_, "stop after this tick")
          ->check(WholeNumber());
  replay_cmd_->add_flag("--summary", replay_.summary,
                        "print config, agents, ticks, scores and whether the "
                        "file is complete");
  replay_cmd_
      ->add_option("--export", replay_.export_format,
                   "jsonl: one JSON object (a Tick) per line on stdout")
      ->check(CLI::IsMember({"jsonl"}));
  replay_cmd_->add_flag("--salvage", replay_.salvage,
                        "skip damaged ranges of the file instead of stopping");
  replay_cmd_->add_flag("--lines", replay_.lines,
                        "one plain line per tick even on a terminal");
  replay_cmd_->footer(
      "Exit status: 0; 1 when the file is damaged mid-file (what comes "
      "before is shown; the error names the byte offset); 2 when it cannot "
      "be read at all. A file cut short (a server killed) is a warning.");
}

std::optional<int> RecordingCommands::Run(const ConnectOptions& connect,
                                          std::ostream& out,
                                          std::ostream& err) {
  if (replay_cmd_->parsed()) {
    if (speed_opt_->count() > 0) replay_.speed = speed_;
    if (from_opt_->count() > 0) replay_.from_tick = from_tick_;
    if (to_opt_->count() > 0) replay_.to_tick = to_tick_;
    const Terminal terminal = StdoutTerminal();
    replay_.terminal = terminal.is_terminal;
    replay_.terminal_columns = terminal.columns;
    replay_.terminal_rows = terminal.rows;
    return ReplayCommand(replay_, out, err);
  }
  if (verify_cmd_->parsed()) return VerifyCommand(verify_file_, out, err);
  if (fork_cmd_->parsed()) return ForkCommand(connect, fork_, out, err);
  if (recordings_cmd_->parsed()) {
    return ListRecordingsCommand(connect, json_, out, err);
  }
  return std::nullopt;
}

}  // namespace umwelt::client
