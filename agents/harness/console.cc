#include "agents/harness/console.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "wire/body_kind.h"
#include "wire/convert.h"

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

}  // namespace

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
  out_ << "agent " << join.agent_id() << " \"" << name << "\": "
       << wire::BodyName(join.body().spec(), wire::BodyText::kExplained)
       << ", first tick " << join.next_tick();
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
       << wire::EpisodeStatusName(r.status) << "\n";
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

}  // namespace umwelt::harness
