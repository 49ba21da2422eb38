#include "agents/harness/console.h"

#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"

namespace umwelt::harness {
namespace {

std::string MazeName(const v1::SessionConfig& config) {
  const v1::MazeSource& maze = config.maze();
  switch (maze.source_case()) {
    case v1::MazeSource::kBuiltin:
      return maze.builtin();
    case v1::MazeSource::kText:
      return "from text";
    case v1::MazeSource::kGenerated:
      return absl::StrCat("generated, seed ", maze.generated().seed());
    case v1::MazeSource::SOURCE_NOT_SET:
      break;
  }
  return "paper-8x10";
}

std::string BodyName(const v1::BodyDescription& body) {
  if (body.spec().has_scoped()) {
    return absl::StrCat("scoped body, scope ", body.spec().scoped().scope(),
                        " (perceives the cells within it; gets rewards)");
  }
  return "enactive body (perceives only its results; no reward)";
}

char HeadingGlyph(v1::Heading h) {
  switch (h) {
    case v1::HEADING_NORTH:
      return '^';
    case v1::HEADING_EAST:
      return '>';
    case v1::HEADING_SOUTH:
      return 'v';
    case v1::HEADING_WEST:
      return '<';
    default:
      return '?';
  }
}

const char* HeadingWord(v1::Heading h) {
  switch (h) {
    case v1::HEADING_NORTH:
      return "north";
    case v1::HEADING_EAST:
      return "east";
    case v1::HEADING_SOUTH:
      return "south";
    case v1::HEADING_WEST:
      return "west";
    default:
      return "?";
  }
}

}  // namespace

std::string StatusName(v1::EpisodeStatus status) {
  switch (status) {
    case v1::EPISODE_STATUS_WAITING:
      return "WAITING";
    case v1::EPISODE_STATUS_RUNNING:
      return "RUNNING";
    case v1::EPISODE_STATUS_TRUNCATED:
      return "TRUNCATED";
    case v1::EPISODE_STATUS_CLOSED:
      return "CLOSED";
    default:
      return "UNSPECIFIED";
  }
}

void Console::OnJoined(const v1::JoinResponse& join,
                       const v1::SessionInfo& session) {
  const v1::SessionConfig& c = session.config();
  const bool realtime = c.clock().mode() == v1::CLOCK_MODE_REALTIME;
  out_ << "session " << join.session_id() << " (maze " << MazeName(c) << ", "
       << session.width() << "x" << session.height() << ", world seed "
       << c.seed() << ", " << c.tick_limit() << " ticks, "
       << (realtime ? "realtime" : "lockstep") << ", " << c.agents()
       << (c.agents() == 1 ? " agent" : " agents") << " to start)\n";
  std::string name;
  for (const auto& a : session.agents()) {
    if (a.agent_id() == join.agent_id()) name = a.name();
  }
  out_ << "agent " << join.agent_id() << " \"" << name
       << "\": " << BodyName(join.body()) << ", first tick "
       << join.next_tick();
  if (join.status() == v1::EPISODE_STATUS_WAITING) {
    out_ << "; waiting for the session's other agents";
  }
  out_ << "\n" << std::flush;
}

void Console::OnWindow(const WindowReport& w) {
  if (!header_printed_) {
    header_printed_ = true;
    out_ << "\nper " << window_ << "-tick window: negative = "
         << (kind_ == ValueKind::kValence ? "enactions of negative valence"
                                          : "ticks of negative reward")
         << ", bumps = failed steps, steps = successful steps,\n"
         << "food = eaten since the start (the server's count), memory = "
         << memory_name_ << " at the window's end\n";
    out_ << absl::StrFormat("%11s %9s %6s %6s %6s %8s\n", "ticks", "negative",
                            "bumps", "steps", "food", "memory");
  }
  const std::string food =
      w.food_so_far.has_value() ? absl::StrCat(*w.food_so_far) : "?";
  out_ << absl::StrFormat("%11s %9d %6d %6d %6s %8d\n",
                          absl::StrCat(w.first_tick, "-", w.last_tick),
                          w.totals.negatives, w.totals.bumps, w.totals.steps,
                          food, w.memory)
       << std::flush;
}

void Console::PrintSummary(const Report& r) {
  const Totals& t = r.totals;
  const bool valence = r.value_kind == ValueKind::kValence;
  out_ << "\n" << r.agent_id << " played " << t.ticks << " ticks";
  if (t.ticks > 0) {
    out_ << " (" << r.first_tick << "-" << r.last_tick << ")";
  }
  out_ << " of session " << r.session_id << "; the episode is "
       << StatusName(r.status) << "\n";
  const uint64_t turns = t.ticks - t.bumps - t.steps;
  out_ << absl::StrFormat(
      "  %-28s %d of %d ticks\n",
      valence ? "negative-valence enactions" : "ticks of negative reward",
      t.negatives, t.ticks);
  out_ << absl::StrFormat("  %-28s %d\n", "bumps (failed steps)", t.bumps);
  out_ << absl::StrFormat("  %-28s %d\n", "steps (successful)", t.steps);
  out_ << absl::StrFormat("  %-28s %d\n", "turns", turns);
  out_ << absl::StrFormat("  %-28s %d (the server's count)\n", "food eaten",
                          r.score.food());
  out_ << absl::StrFormat("  %-28s %.2f\n",
                          valence ? "total valence" : "total reward", t.value);
  out_ << absl::StrFormat("  %-28s %d %s\n", "memory", r.policy.memory,
                          r.memory_name);
  if (r.policy.longest_intention.has_value()) {
    out_ << absl::StrFormat(
        "  %-28s %d steps; %.0f%% of intentions enacted as intended\n",
        "longest intention", *r.policy.longest_intention,
        100 * r.policy.intention_success_rate.value_or(0));
  }
  out_ << absl::StrFormat("  %-28s %d\n", "random decisions (alpha)",
                          r.policy.random_decisions);
  if (r.reconnects > 0 || r.missed_ticks > 0 || r.score.idles() > 0) {
    out_ << absl::StrFormat(
        "  %-28s %d reconnection(s), %d tick(s) idle (the server's count)\n",
        "interruptions", r.reconnects, r.score.idles());
  }
  out_ << std::flush;
}

std::string DrawMaze(const v1::Keyframe& keyframe) {
  std::vector<std::string> rows;
  for (absl::string_view line : absl::StrSplit(keyframe.maze_text(), '\n')) {
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty() || line.front() == ';') continue;
    std::string row;
    for (char c : line) row.push_back(c == '#' ? '#' : '.');
    rows.push_back(std::move(row));
  }
  auto at = [&rows](const v1::Position& p) -> char* {
    if (p.y() < 0 || p.y() >= static_cast<int>(rows.size())) return nullptr;
    std::string& row = rows[static_cast<size_t>(p.y())];
    if (p.x() < 0 || p.x() >= static_cast<int>(row.size())) return nullptr;
    return &row[static_cast<size_t>(p.x())];
  };
  for (const auto& food : keyframe.food()) {
    if (char* c = at(food)) *c = '*';
  }
  int active = 0;
  for (const auto& body : keyframe.bodies()) {
    if (!body.active()) continue;
    ++active;
    if (char* c = at(body.position())) *c = HeadingGlyph(body.heading());
  }
  std::string out;
  for (const auto& row : rows) absl::StrAppend(&out, row, "\n");
  absl::StrAppend(&out, "# wall  . free  * food (", keyframe.food_size(),
                  keyframe.food_size() == 1 ? " unit" : " units", ")  ^ > v < ",
                  active == 1 ? "the agent" : "agents", ", by heading\n");
  if (keyframe.bodies_size() > 1) {
    for (const auto& body : keyframe.bodies()) {
      absl::StrAppend(&out, "  ", body.agent_id(), " at (", body.position().x(),
                      ",", body.position().y(), ") facing ",
                      HeadingWord(body.heading()),
                      body.active() ? "" : " (left)", "\n");
    }
  }
  return out;
}

}  // namespace umwelt::harness
