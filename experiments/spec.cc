#include "experiments/spec.h"

#include <charconv>
#include <cmath>
#include <thread>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "agents/el/valences.h"
#include "client/config_file.h"
#include "experiments/agent_kinds.h"
#include "google/protobuf/text_format.h"
#include "wire/config.h"
#include "world/rng.h"

namespace umwelt::experiments {
namespace {

absl::Status Invalid(absl::string_view path, absl::string_view why) {
  return absl::InvalidArgumentError(absl::StrCat(path, ": ", why));
}

// Rounds a computed range value to 12 significant digits, so that
// 0.1 + 2 × 0.1 is written "0.3", as the user meant it.
double Tidy(double value) {
  double tidy = 0;
  if (!absl::SimpleAtod(absl::StrFormat("%.12g", value), &tidy)) return value;
  return tidy;
}

bool IsWhole(double v) { return std::isfinite(v) && v == std::floor(v); }

// Expands one parameter of one arm and checks its values.
enum class Param { kAlpha, kDepth, kScope };

absl::StatusOr<std::vector<double>> ExpandParam(
    const sweep::v1::ParameterValues& values, const std::string& path,
    Param param) {
  auto expanded = ExpandValues(values, path);
  if (!expanded.ok()) return expanded.status();
  for (double v : *expanded) {
    switch (param) {
      case Param::kAlpha:
        if (!(v >= 0 && v <= 1)) {
          return Invalid(path, absl::StrCat("alpha ", FormatNumber(v),
                                            " is not in [0, 1]"));
        }
        break;
      case Param::kDepth:
        if (!IsWhole(v) || v < 1 || v > 64) {
          return Invalid(path,
                         absl::StrCat("depth ", FormatNumber(v),
                                      " is not a whole number in 1 … 64"));
        }
        break;
      case Param::kScope:
        if (!(v > 0 && v <= 1e6)) {
          return Invalid(path, absl::StrCat("scope ", FormatNumber(v),
                                            " is not in (0, 1e6]"));
        }
        break;
    }
  }
  return expanded;
}

void SetValues(sweep::v1::ParameterValues* values,
               const std::vector<double>& list) {
  values->Clear();
  for (double v : list) values->add_values(v);
}

bool ValidLabel(absl::string_view label) {
  if (label.empty() || label.size() > 40) return false;
  for (char c : label) {
    if (!(absl::ascii_isalnum(c) || c == '_' || c == '.' || c == '-')) {
      return false;
    }
  }
  return true;
}

// The placeholders a command template may use for a trial of `arm`.
absl::Status CheckTemplate(absl::string_view command, const std::string& path,
                           const sweep::v1::SweepArm& arm) {
  Trial probe;
  if (arm.depth().values_size() > 0) probe.depth = 2;
  if (arm.scope().values_size() > 0) probe.scope = 1;
  sweep::v1::SweepSpec spec;
  auto expanded = ExpandCommand(command, probe, spec, "HOST:PORT", "SESSION");
  if (!expanded.ok()) return Invalid(path, expanded.status().message());
  if (absl::StripAsciiWhitespace(command).empty()) {
    return Invalid(path, "the command is empty");
  }
  return absl::OkStatus();
}

// The arm's label: its kind's name by default, valid, and not in `labels`
// (the earlier arms'), to which it is added.
absl::Status ResolveLabel(const AgentKind& kind, sweep::v1::SweepArm* arm,
                          const std::string& path,
                          absl::flat_hash_set<std::string>* labels) {
  if (arm->label().empty()) arm->set_label(kind.label);
  if (!ValidLabel(arm->label())) {
    return Invalid(path + ".label",
                   absl::StrCat("'", arm->label(),
                                "' must be 1 … 40 characters of "
                                "[A-Za-z0-9_.-]"));
  }
  if (!labels->insert(arm->label()).second) {
    return Invalid(path + ".label",
                   absl::StrCat("'", arm->label(),
                                "' is the label of an earlier arm too; give "
                                "each arm its own"));
  }
  return absl::OkStatus();
}

// The arm's grid: its alpha, depth and scope values expanded into lists
// (alpha 0 by default; its kind fills in its own parameter's default); an
// arm without depth or scope values has no such field.
absl::Status ResolveGrid(sweep::v1::SweepArm* arm, const std::string& path) {
  auto alpha = ExpandParam(arm->alpha(), path + ".alpha", Param::kAlpha);
  if (!alpha.ok()) return alpha.status();
  if (alpha->empty()) alpha->push_back(0);
  SetValues(arm->mutable_alpha(), *alpha);

  auto depth = ExpandParam(arm->depth(), path + ".depth", Param::kDepth);
  if (!depth.ok()) return depth.status();
  SetValues(arm->mutable_depth(), *depth);
  if (depth->empty()) arm->clear_depth();

  auto scope = ExpandParam(arm->scope(), path + ".scope", Param::kScope);
  if (!scope.ok()) return scope.status();
  SetValues(arm->mutable_scope(), *scope);
  if (scope->empty()) arm->clear_scope();
  return absl::OkStatus();
}

// The arm's valences: the paper's by default, every one finite.
absl::Status ResolveValences(sweep::v1::SweepArm* arm,
                             const std::string& path) {
  auto* val = arm->mutable_valences();
  const el::Valences paper;
  for (auto [has, set, get, name, fallback] :
       {std::tuple{val->has_step_ok(), &sweep::v1::Valences::set_step_ok,
                   &sweep::v1::Valences::step_ok, "step_ok", paper.step_ok},
        std::tuple{val->has_step_fail(), &sweep::v1::Valences::set_step_fail,
                   &sweep::v1::Valences::step_fail, "step_fail",
                   paper.step_fail},
        std::tuple{val->has_turn_left(), &sweep::v1::Valences::set_turn_left,
                   &sweep::v1::Valences::turn_left, "turn_left",
                   paper.turn_left},
        std::tuple{val->has_turn_right(), &sweep::v1::Valences::set_turn_right,
                   &sweep::v1::Valences::turn_right, "turn_right",
                   paper.turn_right}}) {
    if (!has) (val->*set)(fallback);
    if (!std::isfinite((val->*get)())) {
      return Invalid(absl::StrCat(path, ".valences.", name), "not finite");
    }
  }
  return absl::OkStatus();
}

// The command that runs the arm's trials, if any: --agent-cmd for every
// arm, or else an AGENT_KIND_COMMAND arm's own, whose placeholders the arm
// can fill.
absl::Status CheckCommand(const sweep::v1::SweepArm& arm,
                          const std::string& path,
                          absl::string_view agent_cmd) {
  if (!agent_cmd.empty()) {
    absl::Status status = CheckTemplate(agent_cmd, "--agent-cmd", arm);
    if (!status.ok()) {
      return Invalid(path, status.message());
    }
  } else if (arm.agent() == sweep::v1::AGENT_KIND_COMMAND) {
    if (arm.command().empty()) {
      return Invalid(path + ".command",
                     "an AGENT_KIND_COMMAND arm needs a command (or give "
                     "--agent-cmd)");
    }
    absl::Status status = CheckTemplate(arm.command(), path + ".command", arm);
    if (!status.ok()) return status;
  }
  return absl::OkStatus();
}

absl::Status ResolveArm(sweep::v1::SweepArm* arm, const std::string& path,
                        absl::string_view agent_cmd,
                        absl::flat_hash_set<std::string>* labels) {
  auto kind = KindOf(arm->agent(), path);
  if (!kind.ok()) return kind.status();
  if (absl::Status s = ResolveLabel(**kind, arm, path, labels); !s.ok()) {
    return s;
  }
  if (absl::Status s = CheckFieldsOfKind(*arm, path); !s.ok()) return s;
  if (absl::Status s = ResolveGrid(arm, path); !s.ok()) return s;
  if (absl::Status s = (*kind)->resolve(path, arm); !s.ok()) return s;
  if (absl::Status s = ResolveValences(arm, path); !s.ok()) return s;
  return CheckCommand(*arm, path, agent_cmd);
}

absl::Status ResolveSession(sweep::v1::SweepSpec* spec) {
  auto* session = spec->mutable_session();
  if (session->has_maze()) {
    return Invalid("session.maze", "set the spec's own maze field instead");
  }
  if (session->has_seed()) {
    return Invalid("session.seed",
                   "each trial's seed is derived from base_seed; set that");
  }
  if (session->has_tick_limit()) {
    return Invalid("session.tick_limit", "set the spec's ticks field instead");
  }
  if (session->has_agents()) {
    return Invalid("session.agents", "a trial is one agent's session");
  }
  auto* clock = session->mutable_clock();
  if (clock->mode() == v1::CLOCK_MODE_REALTIME) {
    return Invalid("session.clock.mode",
                   "trials run lockstep so that their ticks never depend on "
                   "timing; REALTIME is not allowed");
  }
  clock->set_mode(v1::CLOCK_MODE_LOCKSTEP);
  if (!clock->has_deadline_ms()) clock->set_deadline_ms(600000);
  return absl::OkStatus();
}

// The sweep's own settings: repetitions, seed, ticks, maze, window,
// concurrency and trial timeout, with their defaults.
absl::Status ResolveSettings(sweep::v1::SweepSpec* spec) {
  if (!spec->has_repetitions()) spec->set_repetitions(1);
  if (spec->repetitions() < 1 || spec->repetitions() > 100000) {
    return Invalid("repetitions",
                   absl::StrCat(spec->repetitions(), " is not in 1 … 100000"));
  }
  if (!spec->has_base_seed()) spec->set_base_seed(1);
  if (!spec->has_ticks()) spec->set_ticks(world::WorldConfig().tick_limit);
  if (spec->ticks() < 1 || spec->ticks() > 10'000'000) {
    return Invalid("ticks",
                   absl::StrCat(spec->ticks(), " is not in 1 … 10000000"));
  }
  if (!spec->has_maze()) spec->mutable_maze()->set_builtin("paper-8x10");
  if (!spec->has_window()) {
    spec->set_window(
        static_cast<uint32_t>(std::min<uint64_t>(100, spec->ticks())));
  }
  if (spec->window() < 1 || spec->window() > spec->ticks()) {
    return Invalid("window", absl::StrCat(spec->window(), " is not in 1 … ",
                                          spec->ticks(), " (ticks)"));
  }
  // Unset stays unset: how many trials run at once depends on the agents
  // (TrialsInFlight) and changes no result.
  if (spec->has_concurrency() &&
      (spec->concurrency() < 1 || spec->concurrency() > kMaxConcurrency)) {
    return Invalid(
        "concurrency",
        absl::StrCat(spec->concurrency(), " is not in 1 … ", kMaxConcurrency));
  }
  if (!spec->has_trial_timeout_s()) spec->set_trial_timeout_s(600);
  if (!(spec->trial_timeout_s() >= 1 && spec->trial_timeout_s() <= 86400)) {
    return Invalid("trial_timeout_s",
                   absl::StrCat(FormatNumber(spec->trial_timeout_s()),
                                " is not in 1 … 86400"));
  }
  return absl::OkStatus();
}

// How many trials the resolved spec has, at most kMaxTrials.
absl::StatusOr<uint64_t> CountTrials(const sweep::v1::SweepSpec& spec) {
  uint64_t total = 0;
  for (const auto& arm : spec.arms()) {
    const uint64_t points = static_cast<uint64_t>(arm.alpha().values_size()) *
                            std::max(1, arm.depth().values_size()) *
                            std::max(1, arm.scope().values_size());
    total += points * spec.repetitions();
    if (total > kMaxTrials) {
      return Invalid("arms", absl::StrCat("the sweep has more than ",
                                          kMaxTrials, " trials"));
    }
  }
  return total;
}

// A parameter's values, or one nullopt for a parameter the arm lacks.
std::vector<std::optional<double>> OptionalValues(
    const sweep::v1::ParameterValues& v) {
  std::vector<std::optional<double>> out;
  for (double x : v.values()) out.push_back(x);
  if (out.empty()) out.push_back(std::nullopt);
  return out;
}

// The trials of the resolved spec (`total` of them, skipped arms'
// included), numbered in order: arm by arm, then alpha, depth, scope and
// repetition; each with its seeds. A skipped arm's trials take their
// numbers and are left out.
std::vector<Trial> ListTrials(const sweep::v1::SweepSpec& spec,
                              uint64_t total) {
  std::vector<Trial> trials;
  trials.reserve(total);
  uint64_t number = 0;
  for (int a = 0; a < spec.arms_size(); ++a) {
    const auto& arm = spec.arms(a);
    for (double alpha : arm.alpha().values()) {
      for (auto depth : OptionalValues(arm.depth())) {
        for (auto scope : OptionalValues(arm.scope())) {
          for (uint32_t rep = 0; rep < spec.repetitions(); ++rep) {
            if (arm.skipped()) {
              ++number;
              continue;
            }
            Trial t;
            t.number = number++;
            t.arm = a;
            t.alpha = alpha;
            if (depth) t.depth = static_cast<int>(*depth);
            t.scope = scope;
            t.rep = rep;
            t.seed = world::DeriveSeed(spec.base_seed(), t.number);
            t.agent_seed = world::DeriveSeed(t.seed, 1);
            trials.push_back(t);
          }
        }
      }
    }
  }
  return trials;
}

}  // namespace

el::Valences ElValences(const sweep::v1::Valences& v) {
  return {v.step_ok(), v.step_fail(), v.turn_left(), v.turn_right()};
}

std::string FormatNumber(double value) {
  char buf[64];
  auto [end, ec] = std::to_chars(buf, buf + sizeof(buf), value);
  if (ec != std::errc()) return absl::StrFormat("%.17g", value);
  return std::string(buf, end);
}

absl::StatusOr<sweep::v1::SweepSpec> ParseSweepSpec(absl::string_view text,
                                                    absl::string_view source) {
  sweep::v1::SweepSpec spec;
  absl::Status status = client::ParseConfigMessage(
      text, source, client::FormatForPath(source), &spec);
  if (!status.ok()) return status;
  return spec;
}

absl::StatusOr<sweep::v1::SweepSpec> LoadSweepSpec(const std::string& path) {
  auto text = client::ReadTextFile(path);
  if (!text.ok()) return text.status();
  return ParseSweepSpec(*text, path);
}

absl::StatusOr<std::vector<double>> ExpandValues(
    const sweep::v1::ParameterValues& values, absl::string_view path) {
  std::vector<double> out;
  for (int i = 0; i < values.values_size(); ++i) {
    const double v = values.values(i);
    if (!std::isfinite(v)) {
      return Invalid(absl::StrCat(path, ".values[", i, "]"), "not finite");
    }
    out.push_back(v);
  }
  for (int i = 0; i < values.ranges_size(); ++i) {
    const auto& r = values.ranges(i);
    const std::string where = absl::StrCat(path, ".ranges[", i, "]");
    if (!std::isfinite(r.start()) || !std::isfinite(r.step()) ||
        !std::isfinite(r.end())) {
      return Invalid(where, "start, step and end must be finite");
    }
    if (!(r.step() > 0)) {
      return Invalid(where, absl::StrCat("step is ", FormatNumber(r.step()),
                                         "; it must be > 0"));
    }
    if (r.start() > r.end()) {
      return Invalid(where,
                     absl::StrCat("start ", FormatNumber(r.start()),
                                  " is after end ", FormatNumber(r.end())));
    }
    const double span = (r.end() - r.start()) / r.step();
    if (span > 9999 + 1e-9) {
      return Invalid(where, "more than 10000 values");
    }
    const int64_t n = static_cast<int64_t>(std::floor(span + 1e-9)) + 1;
    for (int64_t k = 0; k < n; ++k) {
      double v = Tidy(r.start() + static_cast<double>(k) * r.step());
      if (std::abs(v - r.end()) <= 1e-9 * r.step()) v = r.end();
      out.push_back(v);
    }
  }
  if (values.has_powers_of_two()) {
    const auto& p = values.powers_of_two();
    const std::string where = absl::StrCat(path, ".powers_of_two");
    if (p.from_exponent() < -60 || p.to_exponent() > 60 ||
        p.from_exponent() > p.to_exponent()) {
      return Invalid(where, absl::StrCat("exponents ", p.from_exponent(), " … ",
                                         p.to_exponent(),
                                         " must satisfy -60 ≤ from ≤ to ≤ 60"));
    }
    for (int e = p.from_exponent(); e <= p.to_exponent(); ++e) {
      out.push_back(std::ldexp(1.0, e));
    }
  }
  absl::flat_hash_set<double> seen;
  for (double v : out) {
    if (!seen.insert(v).second) {
      return Invalid(
          path, absl::StrCat("the value ", FormatNumber(v), " is given twice"));
    }
  }
  return out;
}

absl::StatusOr<Sweep> ResolveSweep(sweep::v1::SweepSpec spec,
                                   absl::string_view agent_cmd) {
  if (spec.name().size() > 200) {
    return Invalid("name", "longer than 200 characters");
  }
  if (spec.arms_size() == 0) {
    return Invalid("arms", "a sweep needs at least one arm");
  }
  absl::flat_hash_set<std::string> labels;
  for (int i = 0; i < spec.arms_size(); ++i) {
    absl::Status status =
        ResolveArm(spec.mutable_arms(i), absl::StrCat("arms[", i, "]"),
                   agent_cmd, &labels);
    if (!status.ok()) return status;
  }
  if (absl::Status s = ResolveSettings(&spec); !s.ok()) return s;
  absl::Status session = ResolveSession(&spec);
  if (!session.ok()) return session;

  auto total = CountTrials(spec);
  if (!total.ok()) return total.status();
  Sweep sweep;
  sweep.trials = ListTrials(spec, *total);
  if (sweep.trials.empty()) {
    return Invalid("arms", "every arm is skipped: there is no trial to run");
  }

  // The maze and the rest of the session are checked here, with the
  // server's default limits, so that a bad one stops the sweep before its
  // first trial (a server with other limits may still refuse it).
  auto resolved = wire::Resolve(TrialSession(spec, sweep.trials.front()),
                                wire::Limits(), sweep.trials.front().seed);
  if (!resolved.ok()) {
    return Invalid("maze or session", resolved.status().message());
  }
  sweep.spec = std::move(spec);
  return sweep;
}

v1::SessionConfig TrialSession(const sweep::v1::SweepSpec& spec,
                               const Trial& trial) {
  v1::SessionConfig config = spec.session();
  config.set_name(absl::StrCat(spec.name().empty() ? "sweep" : spec.name(),
                               " trial ", trial.number));
  if (config.name().size() > 200) config.mutable_name()->resize(200);
  *config.mutable_maze() = spec.maze();
  config.set_seed(trial.seed);
  config.set_tick_limit(spec.ticks());
  config.set_agents(1);
  config.mutable_limits()->set_max_agents(1);
  return config;
}

std::string SpecText(const sweep::v1::SweepSpec& spec) {
  // Without concurrency, which changes no result: shards run on machines of
  // other sizes and resumed runs with another --concurrency hold the same
  // spec.
  sweep::v1::SweepSpec written = spec;
  written.clear_concurrency();
  std::string text;
  google::protobuf::TextFormat::Printer printer;
  printer.PrintToString(written, &text);
  return text;
}

uint32_t TrialsInFlight(const sweep::v1::SweepSpec& spec, bool built_in) {
  if (spec.has_concurrency()) return spec.concurrency();
  return built_in
             ? kBuiltInConcurrency
             : std::max(2u,
                        2 * std::max(1u, std::thread::hardware_concurrency()));
}

absl::StatusOr<std::string> ExpandCommand(absl::string_view command_template,
                                          const Trial& trial,
                                          const sweep::v1::SweepSpec& spec,
                                          absl::string_view server,
                                          absl::string_view session) {
  std::string out;
  size_t i = 0;
  while (i < command_template.size()) {
    const char c = command_template[i];
    if (c != '{') {
      out.push_back(c);
      ++i;
      continue;
    }
    const size_t close = command_template.find('}', i);
    if (close == absl::string_view::npos) {
      return absl::InvalidArgumentError(
          absl::StrCat("the '{' at column ", i + 1, " is never closed"));
    }
    const absl::string_view name =
        command_template.substr(i + 1, close - i - 1);
    if (name == "server") {
      absl::StrAppend(&out, server);
    } else if (name == "session") {
      absl::StrAppend(&out, session);
    } else if (name == "seed") {
      absl::StrAppend(&out, trial.seed);
    } else if (name == "agent_seed") {
      absl::StrAppend(&out, trial.agent_seed);
    } else if (name == "alpha") {
      absl::StrAppend(&out, FormatNumber(trial.alpha));
    } else if (name == "depth" && trial.depth) {
      absl::StrAppend(&out, *trial.depth);
    } else if (name == "scope" && trial.scope) {
      absl::StrAppend(&out, FormatNumber(*trial.scope));
    } else if (name == "ticks") {
      absl::StrAppend(&out, spec.ticks());
    } else if (name == "trial") {
      absl::StrAppend(&out, trial.number);
    } else if (name == "rep") {
      absl::StrAppend(&out, trial.rep);
    } else if (name == "depth" || name == "scope") {
      return absl::InvalidArgumentError(absl::StrCat(
          "{", name, "} is used but the arm has no ", name, " values"));
    } else {
      return absl::InvalidArgumentError(absl::StrCat(
          "unknown placeholder {", name,
          "} (known: {server} {session} {seed} {agent_seed} {alpha} {depth} "
          "{scope} {ticks} {trial} {rep})"));
    }
    i = close + 1;
  }
  return out;
}

absl::StatusOr<Shard> ParseShard(absl::string_view text) {
  const size_t slash = text.find('/');
  Shard shard;
  if (slash == absl::string_view::npos ||
      !absl::SimpleAtoi(text.substr(0, slash), &shard.index) ||
      !absl::SimpleAtoi(text.substr(slash + 1), &shard.count) ||
      shard.count < 1 || shard.count > 100000 || shard.index >= shard.count) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--shard '", text,
        "' must be I/N with 0 ≤ I < N ≤ 100000, e.g. 0/4 (shard 0 of 4)"));
  }
  return shard;
}

}  // namespace umwelt::experiments
