#include "wire/config.h"

#include <cmath>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"

namespace umwelt::wire {
namespace {

absl::Status Exhausted(absl::string_view what, uint64_t value,
                       absl::string_view limit, uint64_t max) {
  return absl::ResourceExhaustedError(absl::StrCat(
      what, " is ", value, ", over the server limit ", limit, "=", max));
}

absl::Status CheckFinite(absl::string_view field, double v) {
  if (!std::isfinite(v)) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, " must be a finite number"));
  }
  return absl::OkStatus();
}

// A maze error under `field`; one over a size limit names the server's
// limits as GetServerInfo reports them.
absl::Status MazeError(absl::string_view field, const absl::Status& s,
                       const Limits& limits) {
  std::string message = absl::StrCat(field, ": ", s.message());
  if (absl::IsResourceExhausted(s)) {
    absl::StrAppend(&message,
                    " (server limits max_maze_side=", limits.maze.max_side,
                    ", max_maze_cells=", limits.maze.max_cells, ")");
  }
  return absl::Status(s.code(), message);
}

absl::StatusOr<std::shared_ptr<const world::Maze>> ResolveMaze(
    v1::MazeSource* maze, const Limits& limits) {
  absl::StatusOr<std::shared_ptr<const world::Maze>> m;
  switch (maze->source_case()) {
    case v1::MazeSource::SOURCE_NOT_SET:
      maze->set_builtin("paper-8x10");
      [[fallthrough]];
    case v1::MazeSource::kBuiltin:
      m = world::Maze::Builtin(maze->builtin());
      if (!m.ok()) {
        return absl::InvalidArgumentError(
            absl::StrCat("config.maze.builtin: ", m.status().message()));
      }
      return m;
    case v1::MazeSource::kText:
      m = world::Maze::Parse(maze->text(), "inline", limits.maze);
      if (!m.ok()) return MazeError("config.maze.text", m.status(), limits);
      return m;
    case v1::MazeSource::kGenerated: {
      auto* g = maze->mutable_generated();
      if (!g->has_wall_density()) g->set_wall_density(0.2);
      if (g->width() > static_cast<uint32_t>(limits.maze.max_side) ||
          g->height() > static_cast<uint32_t>(limits.maze.max_side)) {
        return Exhausted("config.maze.generated size",
                         std::max(g->width(), g->height()), "max_maze_side",
                         limits.maze.max_side);
      }
      m = world::Maze::Generate(static_cast<int32_t>(g->width()),
                                static_cast<int32_t>(g->height()), g->seed(),
                                g->wall_density(), limits.maze);
      if (!m.ok()) {
        return MazeError("config.maze.generated", m.status(), limits);
      }
      return m;
    }
  }
  return absl::InvalidArgumentError("config.maze: unknown source");
}

// config.food: the paper's schedule by default, within the maze.
absl::Status ResolveFood(ResolvedConfig* r) {
  auto* food = r->config.mutable_food();
  if (!food->has_initial()) food->set_initial(18);
  if (!food->has_batch()) food->set_batch(20);
  if (!food->has_period()) food->set_period(200);
  if (food->period() < 1) {
    return absl::InvalidArgumentError("config.food.period must be at least 1");
  }
  const uint64_t cells = static_cast<uint64_t>(r->world.maze->cell_count());
  if (food->initial() > cells || food->batch() > cells) {
    return absl::InvalidArgumentError(absl::StrCat(
        "config.food: initial (", food->initial(), ") and batch (",
        food->batch(), ") may not exceed the maze's ", cells, " cells"));
  }
  r->world.food = {food->initial(), food->batch(), food->period()};
  return absl::OkStatus();
}

// config.tick_limit: 1000 by default, within the server's limit.
absl::Status ResolveTickLimit(const Limits& limits, ResolvedConfig* r) {
  v1::SessionConfig& c = r->config;
  if (!c.has_tick_limit()) c.set_tick_limit(1000);
  if (c.tick_limit() < 1) {
    return absl::InvalidArgumentError("config.tick_limit must be at least 1");
  }
  if (c.tick_limit() > limits.max_tick_limit) {
    return Exhausted("config.tick_limit", c.tick_limit(), "max_tick_limit",
                     limits.max_tick_limit);
  }
  r->world.tick_limit = c.tick_limit();
  return absl::OkStatus();
}

// config.clock: lockstep by default, its deadline and period in range.
absl::Status ResolveClock(ResolvedConfig* r) {
  auto* clock = r->config.mutable_clock();
  if (clock->mode() == v1::CLOCK_MODE_UNSPECIFIED) {
    clock->set_mode(v1::CLOCK_MODE_LOCKSTEP);
  }
  if (!v1::ClockMode_IsValid(clock->mode())) {
    return absl::InvalidArgumentError(
        absl::StrCat("config.clock.mode ", static_cast<int>(clock->mode()),
                     " is unknown; use LOCKSTEP or REALTIME"));
  }
  if (!clock->has_deadline_ms()) clock->set_deadline_ms(5000);
  if (!clock->has_period_ms()) clock->set_period_ms(100);
  for (auto [name, v] : {std::pair{"deadline_ms", clock->deadline_ms()},
                         std::pair{"period_ms", clock->period_ms()}}) {
    if (v < 1 || v > 3'600'000) {
      return absl::InvalidArgumentError(absl::StrCat(
          "config.clock.", name, " is ", v, "; it must be 1 … 3600000"));
    }
  }
  r->clock = clock->mode();
  r->deadline_ms = clock->deadline_ms();
  r->period_ms = clock->period_ms();
  return absl::OkStatus();
}

// config.limits: the server's per-session limits by default, never over
// them.
absl::Status ResolveSessionLimits(const Limits& limits, ResolvedConfig* r) {
  auto* limits_cfg = r->config.mutable_limits();
  if (!limits_cfg->has_max_agents()) {
    limits_cfg->set_max_agents(limits.max_agents_per_session);
  }
  if (limits_cfg->max_agents() < 1) {
    return absl::InvalidArgumentError(
        "config.limits.max_agents must be at least 1");
  }
  if (limits_cfg->max_agents() > limits.max_agents_per_session) {
    return Exhausted("config.limits.max_agents", limits_cfg->max_agents(),
                     "max_agents_per_session", limits.max_agents_per_session);
  }
  if (!limits_cfg->has_max_watchers()) {
    limits_cfg->set_max_watchers(limits.max_watchers_per_session);
  }
  if (limits_cfg->max_watchers() > limits.max_watchers_per_session) {
    return Exhausted("config.limits.max_watchers", limits_cfg->max_watchers(),
                     "max_watchers_per_session",
                     limits.max_watchers_per_session);
  }
  r->max_agents = limits_cfg->max_agents();
  r->max_watchers = limits_cfg->max_watchers();
  return absl::OkStatus();
}

// config.agents: 1 by default, at most r->max_agents (resolved before).
// `own_max_agents`: whether the config set limits.max_agents itself.
absl::Status ResolveAgents(bool own_max_agents, const Limits& limits,
                           ResolvedConfig* r) {
  v1::SessionConfig& c = r->config;
  if (!c.has_agents()) c.set_agents(1);
  if (c.agents() < 1) {
    return absl::InvalidArgumentError("config.agents must be at least 1");
  }
  // Over the server's limit: RESOURCE_EXHAUSTED; over the config's own
  // limits.max_agents: the config is at odds with itself.
  if (c.agents() > r->max_agents && !own_max_agents) {
    return Exhausted("config.agents", c.agents(), "max_agents_per_session",
                     limits.max_agents_per_session);
  }
  if (c.agents() > r->max_agents) {
    return absl::InvalidArgumentError(
        absl::StrCat("config.agents is ", c.agents(),
                     ", more than the config's own "
                     "limits.max_agents=",
                     r->max_agents));
  }
  r->agents = c.agents();
  return absl::OkStatus();
}

// config.rewards: the paper's table (world::RewardTable) by default, but
// for a turn, which gets what a free cell does unless set; every reward
// finite.
absl::Status ResolveRewards(ResolvedConfig* r) {
  const world::RewardTable paper;
  auto* rw = r->config.mutable_rewards();
  if (!rw->has_food()) rw->set_food(paper.food);
  if (!rw->has_free()) rw->set_free(paper.free);
  if (!rw->has_obstacle()) rw->set_obstacle(paper.obstacle);
  if (!rw->has_turn()) rw->set_turn(rw->free());
  for (auto [name, v] : {std::pair{"config.rewards.food", rw->food()},
                         std::pair{"config.rewards.free", rw->free()},
                         std::pair{"config.rewards.obstacle", rw->obstacle()},
                         std::pair{"config.rewards.turn", rw->turn()}}) {
    if (auto s = CheckFinite(name, v); !s.ok()) return s;
  }
  r->world.rewards = {rw->food(), rw->free(), rw->obstacle(), rw->turn()};
  return absl::OkStatus();
}

// What watchers get: config.keyframe_interval (100 by default) and
// config.watch_access (PUBLIC by default).
absl::Status ResolveWatching(ResolvedConfig* r) {
  v1::SessionConfig& c = r->config;
  if (!c.has_keyframe_interval()) c.set_keyframe_interval(100);
  if (c.keyframe_interval() < 1) {
    return absl::InvalidArgumentError(
        "config.keyframe_interval must be at least 1");
  }
  r->keyframe_interval = c.keyframe_interval();
  if (c.watch_access() == v1::WATCH_ACCESS_UNSPECIFIED) {
    c.set_watch_access(v1::WATCH_ACCESS_PUBLIC);
  }
  if (!v1::WatchAccess_IsValid(c.watch_access())) {
    return absl::InvalidArgumentError(
        absl::StrCat("config.watch_access ", c.watch_access(),
                     " is not a WatchAccess (PUBLIC or TOKEN)"));
  }
  return absl::OkStatus();
}

}  // namespace

void ToProto(const Limits& limits, v1::ServerLimits* out) {
  out->set_max_sessions(limits.max_sessions);
  out->set_max_agents_per_session(limits.max_agents_per_session);
  out->set_max_watchers_per_session(limits.max_watchers_per_session);
  out->set_max_maze_cells(static_cast<uint64_t>(limits.maze.max_cells));
  out->set_max_maze_side(static_cast<uint32_t>(limits.maze.max_side));
  out->set_max_tick_limit(limits.max_tick_limit);
  out->set_max_message_bytes(limits.max_message_bytes);
  out->set_max_batch(limits.max_batch);
  out->set_max_experiments_per_second(limits.max_experiments_per_second);
  out->set_max_annotation_bytes(limits.max_annotation_bytes);
}

absl::StatusOr<ResolvedConfig> Resolve(const v1::SessionConfig& in,
                                       const Limits& limits,
                                       uint64_t seed_if_unset) {
  ResolvedConfig r;
  v1::SessionConfig& c = r.config;
  c = in;
  if (c.name().size() > 200) {
    return absl::InvalidArgumentError(absl::StrCat(
        "config.name has ", c.name().size(), " characters; at most 200"));
  }

  auto maze = ResolveMaze(c.mutable_maze(), limits);
  if (!maze.ok()) return maze.status();
  r.world.maze = *std::move(maze);

  if (!c.has_seed()) c.set_seed(seed_if_unset);
  r.world.seed = c.seed();

  if (absl::Status s = ResolveFood(&r); !s.ok()) return s;
  if (absl::Status s = ResolveTickLimit(limits, &r); !s.ok()) return s;
  if (absl::Status s = ResolveClock(&r); !s.ok()) return s;
  if (absl::Status s = ResolveSessionLimits(limits, &r); !s.ok()) return s;
  if (absl::Status s = ResolveAgents(in.limits().has_max_agents(), limits, &r);
      !s.ok()) {
    return s;
  }
  if (absl::Status s = ResolveRewards(&r); !s.ok()) return s;
  if (absl::Status s = ResolveWatching(&r); !s.ok()) return s;
  return r;
}

}  // namespace umwelt::wire
