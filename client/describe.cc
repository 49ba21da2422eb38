#include "client/describe.h"

#include <algorithm>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/time/time.h"
#include "client/render.h"
#include "google/protobuf/util/json_util.h"
#include "wire/body_kind.h"
#include "wire/convert.h"

namespace umwelt::client {
namespace {

std::string ClockText(const v1::Clock& clock) {
  if (clock.mode() == v1::CLOCK_MODE_REALTIME) {
    return absl::StrCat("realtime, a tick every ", clock.period_ms(), " ms");
  }
  return absl::StrCat("lockstep, deadline ", clock.deadline_ms(),
                      " ms per tick");
}

int ActiveAgents(const v1::SessionInfo& s) {
  int n = 0;
  for (const auto& a : s.agents()) n += a.active() ? 1 : 0;
  return n;
}

std::string TickText(const v1::SessionInfo& s) {
  return absl::StrCat(s.tick(), "/", s.config().tick_limit());
}

// Rows of cells, each column as wide as its widest cell, two spaces apart.
std::string Table(const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> widths;
  for (const auto& row : rows) {
    widths.resize(std::max(widths.size(), row.size()), 0);
    for (size_t i = 0; i < row.size(); ++i) {
      widths[i] = std::max(widths[i], row[i].size());
    }
  }
  std::string out;
  for (const auto& row : rows) {
    std::string line;
    for (size_t i = 0; i < row.size(); ++i) {
      if (i + 1 == row.size()) {
        absl::StrAppend(&line, row[i]);
      } else {
        absl::StrAppend(&line, absl::StrFormat("%-*s  ", widths[i], row[i]));
      }
    }
    while (!line.empty() && line.back() == ' ') line.pop_back();
    absl::StrAppend(&out, line, "\n");
  }
  return out;
}

}  // namespace

std::string ToJson(const google::protobuf::Message& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  options.always_print_primitive_fields = true;
  std::string out;
  // Printing a message of a compiled-in type cannot fail.
  const auto status =
      google::protobuf::util::MessageToJsonString(message, &out, options);
  if (!status.ok()) {
    return absl::StrCat(
        "{\"error\": \"",
        std::string(status.message().data(), status.message().size()), "\"}\n");
  }
  if (out.empty() || out.back() != '\n') out.push_back('\n');
  return out;
}

std::string DescribeStatus(const absl::Status& status) {
  return absl::StrCat(absl::StatusCodeToString(status.code()), ": ",
                      status.message());
}

std::string DescribeServerInfo(const v1::GetServerInfoResponse& info,
                               absl::string_view server) {
  const v1::ServerLimits& l = info.limits();
  std::vector<std::vector<std::string>> rows = {
      {"server",
       absl::StrCat("umwelt-server ", info.server_version(), " at ", server)},
      {"protocol",
       absl::StrCat(info.protocol(), " revision ", info.protocol_revision())},
      {"capabilities", absl::StrJoin(info.capabilities(), ", ")},
      {"builtin mazes", absl::StrJoin(info.builtin_mazes(), ", ")},
      {"limits",
       absl::StrCat(l.max_sessions(), " sessions, ", l.max_agents_per_session(),
                    " agents and ", l.max_watchers_per_session(),
                    " watchers per session")},
      {"", absl::StrCat("mazes up to ", l.max_maze_cells(), " cells, ",
                        l.max_maze_side(), " per side; tick limit up to ",
                        l.max_tick_limit())},
      {"",
       absl::StrCat("messages up to ", l.max_message_bytes(),
                    " bytes, batches up to ", l.max_batch(), " experiments")},
  };
  return Table(rows);
}

std::string DescribeMazeSource(const v1::MazeSource& maze, uint32_t width,
                               uint32_t height) {
  const std::string size = absl::StrCat(width, "x", height);
  switch (maze.source_case()) {
    case v1::MazeSource::kBuiltin:
      return absl::StrCat("builtin ", maze.builtin(), " (", size, ")");
    case v1::MazeSource::kText:
      return absl::StrCat("from text (", size, ")");
    case v1::MazeSource::kGenerated: {
      const v1::GeneratedMaze& g = maze.generated();
      std::string out = absl::StrCat("generated ", g.width(), "x", g.height(),
                                     ", seed ", g.seed());
      if (g.has_wall_density()) {
        absl::StrAppend(&out, ", wall density ", g.wall_density());
      }
      return out;
    }
    case v1::MazeSource::SOURCE_NOT_SET:
      break;
  }
  return absl::StrCat("default (", size, ")");
}

std::string DescribeSessionSummary(const v1::SessionInfo& s) {
  const v1::SessionConfig& c = s.config();
  std::vector<std::vector<std::string>> rows = {
      {"session", s.config().name().empty()
                      ? s.session_id()
                      : absl::StrCat(s.session_id(), " \"", c.name(), "\"")},
      {"status", absl::StrCat(wire::EpisodeStatusName(s.status()), " at tick ",
                              TickText(s))},
      {"maze", absl::StrCat(DescribeMazeSource(c.maze(), s.width(), s.height()),
                            ", seed ", c.seed())},
      {"clock", ClockText(c.clock())},
      {"agents",
       absl::StrCat(ActiveAgents(s), " joined, ", c.agents(),
                    " needed to start, at most ", c.limits().max_agents())},
  };
  return Table(rows);
}

namespace {

// "recording s-0001-….umwrec (12 ticks, 3456 bytes)", "off", …
std::string DescribeRecording(const v1::RecordingStatus& r) {
  const std::string sizes =
      absl::StrCat(r.name(), " (", r.ticks_written(), " ticks, ",
                   r.bytes_written(), " bytes)");
  switch (r.state()) {
    case v1::RecordingStatus::STATE_RECORDING:
      return absl::StrCat("recording ", sizes);
    case v1::RecordingStatus::STATE_COMPLETE:
      return absl::StrCat("complete ", sizes);
    case v1::RecordingStatus::STATE_FELL_BEHIND:
      return absl::StrCat("fell behind ", sizes, ": ", r.message());
    case v1::RecordingStatus::STATE_FAILED:
      return absl::StrCat("failed ", sizes, ": ", r.message());
    case v1::RecordingStatus::STATE_OFF:
      return "off";
    default:
      return "unknown";
  }
}

}  // namespace

std::string DescribeSession(const v1::SessionInfo& s) {
  const v1::SessionConfig& c = s.config();
  const v1::FoodSchedule& f = c.food();
  const v1::RewardTable& r = c.rewards();
  std::vector<std::vector<std::string>> rows = {
      {"session", s.session_id()},
      {"name", c.name()},
      {"status", absl::StrCat(wire::EpisodeStatusName(s.status()), " at tick ",
                              TickText(s))},
      {"created", absl::FormatTime("%Y-%m-%d %H:%M:%S UTC",
                                   absl::FromUnixSeconds(s.created_unix_s()),
                                   absl::UTCTimeZone())},
      {"maze", DescribeMazeSource(c.maze(), s.width(), s.height())},
      {"seed", absl::StrCat(c.seed())},
      {"clock", ClockText(c.clock())},
      {"food", absl::StrCat(f.initial(), " at tick 0, then ", f.batch(),
                            " every ", f.period(), " ticks")},
      {"rewards",
       absl::StrCat("food ", r.food(), ", free ", r.free(), ", obstacle ",
                    r.obstacle(), ", turn ", r.turn())},
      {"keyframes", absl::StrCat("every ", c.keyframe_interval(), " ticks")},
      {"watchers", absl::StrCat(s.watchers(), " (at most ",
                                c.limits().max_watchers(), ")")},
      {"recording", DescribeRecording(s.recording())},
      {"agents",
       absl::StrCat(ActiveAgents(s), " active, ", s.agents_size(), " joined, ",
                    c.agents(), " needed to start, at most ",
                    c.limits().max_agents())},
  };
  std::string out = Table(rows);
  if (s.agents_size() == 0) return out;
  std::vector<std::vector<std::string>> agents = {{"  AGENT", "NAME", "BODY",
                                                   "STATE", "FOOD", "BUMPS",
                                                   "STEPS", "IDLES", "REWARD"}};
  for (const v1::AgentInfo& a : s.agents()) {
    const v1::AgentScore& sc = a.score();
    agents.push_back({absl::StrCat("  ", a.agent_id()),
                      a.name().empty() ? "-" : a.name(),
                      wire::BodyName(a.body(), wire::BodyText::kShort),
                      !a.active()   ? "left"
                      : a.lagging() ? "lagging"
                                    : "active",
                      absl::StrCat(sc.food()), absl::StrCat(sc.bumps()),
                      absl::StrCat(sc.steps()), absl::StrCat(sc.idles()),
                      wire::ReceivesReward(a.body()) ? absl::StrCat(sc.reward())
                                                     : std::string("-")});
  }
  absl::StrAppend(&out, Table(agents));
  return out;
}

std::string DescribeSessionList(const v1::ListSessionsResponse& list) {
  if (list.sessions_size() == 0) return "no sessions\n";
  std::vector<std::vector<std::string>> rows = {
      {"ID", "STATUS", "TICK", "AGENTS", "WATCHERS", "MAZE", "NAME"}};
  for (const v1::SessionInfo& s : list.sessions()) {
    rows.push_back(
        {s.session_id(), wire::EpisodeStatusName(s.status()), TickText(s),
         absl::StrCat(ActiveAgents(s), "/", s.config().agents()),
         absl::StrCat(s.watchers()), absl::StrCat(s.width(), "x", s.height()),
         s.config().name()});
  }
  return Table(rows);
}

}  // namespace umwelt::client
