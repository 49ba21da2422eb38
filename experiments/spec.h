// Sweep specs (proto/umwelt/sweep/v1/sweep.proto): reading one, checking it and
// filling in its defaults, and expanding it into numbered trials.
//
//   auto spec = LoadSweepSpec("rl-scope.txtpb");        // syntax, names
//   auto sweep = ResolveSweep(*spec);                    // rules, defaults
//   for (const Trial& t : sweep->trials) …               // 0, 1, 2, …
//
// Errors are INVALID_ARGUMENT with the field's path and the reason, e.g.
// "arms[1].scope.ranges[0]: step is 0; it must be > 0". Pure functions
// apart from LoadSweepSpec's file read; safe from any thread.
#ifndef UMWELT_EXPERIMENTS_SPEC_H_
#define UMWELT_EXPERIMENTS_SPEC_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "agents/el/valences.h"
#include "umwelt/sweep/v1/sweep.pb.h"

namespace umwelt::experiments {

inline constexpr uint64_t kMaxTrials = 1'000'000;
inline constexpr uint32_t kMaxConcurrency = 4096;
// Trials of built-in agents in flight when the spec does not say: they
// share a few batched streams, so many cost little.
inline constexpr uint32_t kBuiltInConcurrency = 512;

// One trial: a grid point of one arm and a repetition.
struct Trial {
  uint64_t number = 0;
  int arm = 0;  // index into SweepSpec.arms
  double alpha = 0;
  std::optional<int> depth;
  std::optional<double> scope;
  uint32_t rep = 0;         // 0-based
  uint64_t seed = 0;        // DeriveSeed(base_seed, number): the world seed
  uint64_t agent_seed = 0;  // DeriveSeed(seed, 1): the built-in agent's
};

// A checked spec, every default filled in, and its trials in order.
struct Sweep {
  sweep::v1::SweepSpec spec;
  std::vector<Trial> trials;
};

// Parses a spec in text format or JSON (by the file name, else by content);
// `source` names it in errors ("FILE:LINE:COLUMN: …").
absl::StatusOr<sweep::v1::SweepSpec> ParseSweepSpec(absl::string_view text,
                                                    absl::string_view source);
absl::StatusOr<sweep::v1::SweepSpec> LoadSweepSpec(const std::string& path);

// The values `values` stands for, in order; `path` names it in errors.
// `integer` demands whole numbers. An empty list is returned as is.
absl::StatusOr<std::vector<double>> ExpandValues(
    const sweep::v1::ParameterValues& values, absl::string_view path);

// Checks `spec`, fills in its defaults and numbers its trials.
// `agent_cmd` (umwelt sweep --agent-cmd; may be empty) counts as the
// command of every arm: it must be a valid command template.
absl::StatusOr<Sweep> ResolveSweep(sweep::v1::SweepSpec spec,
                                   absl::string_view agent_cmd = "");

// The session of trial `trial`: the spec's session with its maze, the
// trial's seed, the tick limit and one agent.
v1::SessionConfig TrialSession(const sweep::v1::SweepSpec& spec,
                               const Trial& trial);

// The resolved spec in text format, as written to OUT/spec.txtpb (without
// `concurrency`, which changes no result).
std::string SpecText(const sweep::v1::SweepSpec& spec);

// Trials to run at once: the spec's concurrency, else kBuiltInConcurrency
// for built-in agents (`built_in`) and twice the machine's cores for agent
// commands.
uint32_t TrialsInFlight(const sweep::v1::SweepSpec& spec, bool built_in);

// A number as the CSV files and command templates write it: the shortest
// decimal that reads back as the same double ("0.5", "2048", "1e-05").
std::string FormatNumber(double value);

// An arm's valences (resolved: every field set) as the EL agent's.
el::Valences ElValences(const sweep::v1::Valences& v);

// The command of trial `trial` of `sweep`: the template (the arm's command,
// or `agent_cmd` when not empty) with its placeholders replaced.
// INVALID_ARGUMENT for an unknown placeholder or an unclosed '{'.
absl::StatusOr<std::string> ExpandCommand(absl::string_view command_template,
                                          const Trial& trial,
                                          const sweep::v1::SweepSpec& spec,
                                          absl::string_view server,
                                          absl::string_view session);

// Which trials shard `index` of `count` runs: those whose number is
// `index` modulo `count`.
struct Shard {
  uint32_t index = 0;
  uint32_t count = 1;
  bool Has(uint64_t trial) const { return trial % count == index; }
};
// Parses "I/N" with 0 ≤ I < N ≤ 100000.
absl::StatusOr<Shard> ParseShard(absl::string_view text);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_SPEC_H_
