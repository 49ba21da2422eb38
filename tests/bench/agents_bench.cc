// umwelt-agents-bench: what the agents' decisions cost, in-process, with no
// server: the EL agent's decision cost and memory after a trial for
// d = 2 … 20, and the RL agent's planning cost for δ = 2^1 … 2^11.
//
//   umwelt-agents-bench [--ticks 1000] [--seeds 10]
//
// Each trial drives the agent against the world core directly (paper-8x10,
// the paper's food schedule); only the agent's own calls are timed.
#include <chrono>
#include <cstdio>
#include <optional>
#include <vector>

#include "CLI/CLI.hpp"
#include "agents/el/agent.h"
#include "agents/rl/agent.h"
#include "world/world.h"

namespace {

using Clock = std::chrono::steady_clock;
using umwelt::world::Experiment;

std::unique_ptr<umwelt::world::World> NewWorld(
    std::shared_ptr<const umwelt::world::Maze> maze, uint64_t seed,
    uint64_t ticks) {
  umwelt::world::WorldConfig config;
  config.maze = std::move(maze);
  config.seed = seed;
  config.tick_limit = ticks;
  auto world = *umwelt::world::World::Create(config);
  (void)*world->AddAgent();
  return world;
}

struct Totals {
  double agent_s = 0;
  double ticks = 0;
  double decisions = 0;
  double memory = 0;
  double food = 0;
  double extra = 0;  // EL: negative valences; RL: plans
};

Totals RunEl(int depth, uint64_t seed, uint64_t ticks,
             std::shared_ptr<const umwelt::world::Maze> maze) {
  auto world = NewWorld(maze, seed, ticks);
  umwelt::el::Options options;
  options.depth = depth;
  options.seed = umwelt::world::DeriveSeed(seed, 1);
  auto agent = *umwelt::el::Agent::Create(options);
  std::vector<std::optional<Experiment>> intents(1);
  Totals t;
  Clock::duration spent{};
  for (uint64_t i = 0; i < ticks; ++i) {
    auto start = Clock::now();
    intents[0] = agent.NextExperiment();
    spent += Clock::now() - start;
    auto report = *world->Step(intents);
    start = Clock::now();
    auto step = *agent.OnResult(report.outcomes[0].success);
    spent += Clock::now() - start;
    t.memory = static_cast<double>(step.memory_size);
  }
  t.agent_s = std::chrono::duration<double>(spent).count();
  t.ticks = static_cast<double>(ticks);
  t.decisions = static_cast<double>(agent.stats().decisions);
  t.food = static_cast<double>(world->bodies()[0].score.food);
  t.extra = static_cast<double>(agent.stats().negatives);
  return t;
}

Totals RunRl(double scope, uint64_t seed, uint64_t ticks,
             std::shared_ptr<const umwelt::world::Maze> maze) {
  auto world = NewWorld(maze, seed, ticks);
  umwelt::rl::Options options;
  options.scope = scope;
  options.seed = umwelt::world::DeriveSeed(seed, 1);
  auto agent = *umwelt::rl::Agent::Create(options);
  std::vector<std::optional<Experiment>> intents(1);
  std::optional<umwelt::rl::Result> previous;
  Totals t;
  Clock::duration spent{};
  for (uint64_t i = 0; i < ticks; ++i) {
    const auto percept = world->Perceive(0, scope);
    const auto start = Clock::now();
    const Experiment e = *agent->Act(previous, percept);
    spent += Clock::now() - start;
    intents[0] = e;
    auto report = *world->Step(intents);
    const auto& o = report.outcomes[0];
    previous = umwelt::rl::Result{e, o.success, o.reward};
  }
  t.agent_s = std::chrono::duration<double>(spent).count();
  t.ticks = static_cast<double>(ticks);
  t.decisions = static_cast<double>(agent->statistics().decisions);
  t.memory = static_cast<double>(agent->statistics().max_states);
  t.food = static_cast<double>(world->bodies()[0].score.food);
  t.extra = static_cast<double>(agent->statistics().plans);
  return t;
}

template <typename Run>
Totals Mean(int seeds, Run run) {
  Totals sum;
  for (int s = 1; s <= seeds; ++s) {
    const Totals t = run(static_cast<uint64_t>(s));
    sum.agent_s += t.agent_s;
    sum.ticks += t.ticks;
    sum.decisions += t.decisions;
    sum.memory += t.memory / seeds;
    sum.food += t.food / seeds;
    sum.extra += t.extra / seeds;
  }
  return sum;
}

}  // namespace

int main(int argc, char** argv) {
  uint64_t ticks = 1000;
  int seeds = 10;
  CLI::App app{"umwelt-agents-bench: the EL and RL agents' decision costs"};
  app.add_option("--ticks", ticks, "ticks per trial")
      ->check(CLI::Range(uint64_t{10}, uint64_t{1000000}));
  app.add_option("--seeds", seeds, "trials per setting")
      ->check(CLI::Range(1, 1000));
  CLI11_PARSE(app, argc, argv);

  auto paper = *umwelt::world::Maze::Builtin("paper-8x10");
  std::printf("EL agent, paper-8x10, alpha 0, %d trials of %llu ticks\n", seeds,
              static_cast<unsigned long long>(ticks));
  std::printf("%4s %14s %16s %12s %10s %8s\n", "d", "us per tick",
              "us per decision", "composites", "negatives", "food");
  for (int d = 2; d <= 20; d += (d < 4 ? 1 : 2)) {
    const Totals t =
        Mean(seeds, [&](uint64_t s) { return RunEl(d, s, ticks, paper); });
    std::printf("%4d %14.3f %16.3f %12.1f %10.1f %8.1f\n", d,
                1e6 * t.agent_s / t.ticks, 1e6 * t.agent_s / t.decisions,
                t.memory, t.extra, t.food);
  }

  auto large = *umwelt::world::Maze::Generate(128, 128, 7);
  for (const auto& [maze, name, n] :
       {std::tuple{paper, "paper-8x10", seeds},
        std::tuple{large, "generated 128x128", std::max(1, seeds / 5)}}) {
    std::printf("\nRL agent (planner), %s, alpha 0, %d trials of %llu ticks\n",
                name, n, static_cast<unsigned long long>(ticks));
    std::printf("%6s %14s %12s %12s %8s\n", "scope", "us per tick",
                "max states", "plans", "food");
    for (int k = 1; k <= 11; ++k) {
      const double scope = static_cast<double>(1 << k);
      const Totals t =
          Mean(n, [&](uint64_t s) { return RunRl(scope, s, ticks, maze); });
      std::printf("%6.0f %14.3f %12.0f %12.1f %8.1f\n", scope,
                  1e6 * t.agent_s / t.ticks, t.memory, t.extra, t.food);
    }
  }
  return 0;
}
