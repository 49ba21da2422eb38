// Sweep specs: parsing, grid expansion, every rule of ResolveSweep, trial
// numbering and seeds, command templates and shards.
#include "experiments/spec.h"

#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "client/config_file.h"
#include "experiments/agent_kinds.h"
#include "experiments/settings.h"
#include "experiments/spec_words.h"
#include "gmock/gmock.h"
#include "google/protobuf/util/message_differencer.h"
#include "gtest/gtest.h"
#include "tests/paths.h"
#include "world/rng.h"

namespace umwelt::experiments {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

sweep::v1::SweepSpec Parse(const std::string& text) {
  auto spec = ParseSweepSpec(text, "test.txtpb");
  EXPECT_TRUE(spec.ok()) << spec.status();
  return spec.ok() ? *spec : sweep::v1::SweepSpec();
}

absl::StatusOr<Sweep> Resolve(const std::string& text,
                              const std::string& agent_cmd = "") {
  return ResolveSweep(Parse(text), agent_cmd);
}

std::vector<double> Expand(const std::string& text) {
  sweep::v1::ParameterValues values;
  EXPECT_TRUE(client::ParseConfigMessage(text, "values",
                                         client::ConfigFormat::kText, &values)
                  .ok());
  auto out = ExpandValues(values, "p");
  EXPECT_TRUE(out.ok()) << out.status();
  return out.ok() ? *out : std::vector<double>();
}

TEST(SweepSpecTest, ParseErrorsNameFileLineAndColumn) {
  auto spec = ParseSweepSpec("name: \"x\"\nrepetitons: 3\n", "my.txtpb");
  ASSERT_FALSE(spec.ok());
  EXPECT_THAT(spec.status().message(), HasSubstr("my.txtpb:2:1"));
  EXPECT_THAT(spec.status().message(), HasSubstr("repetitons"));

  auto json = ParseSweepSpec("{\"arms\": [{\"agnt\": 1}]}", "my.json");
  ASSERT_FALSE(json.ok());
  EXPECT_THAT(json.status().message(), HasSubstr("my.json"));
  EXPECT_THAT(json.status().message(), HasSubstr("agnt"));
}

TEST(SweepSpecTest, JsonAndTextGiveTheSameSpec) {
  const auto text = Parse(
      "repetitions: 2 arms { agent: AGENT_KIND_RL alpha { values: [0, 0.5] } "
      "}");
  auto json = ParseSweepSpec(
      R"({"repetitions": 2, "arms": [{"agent": "AGENT_KIND_RL",
          "alpha": {"values": [0, 0.5]}}]})",
      "spec.json");
  ASSERT_TRUE(json.ok()) << json.status();
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(text, *json));
}

TEST(SweepSpecTest, ExpandsListsRangesAndPowersOfTwoInOrder) {
  EXPECT_THAT(Expand("values: [3, 1]"), ElementsAre(3, 1));
  EXPECT_THAT(Expand("ranges { start: 2 step: 1 end: 5 }"),
              ElementsAre(2, 3, 4, 5));
  // Decimal steps are written as the user meant them.
  EXPECT_THAT(Expand("ranges { start: 0 step: 0.1 end: 0.3 }"),
              ElementsAre(0, 0.1, 0.2, 0.3));
  EXPECT_THAT(Expand("ranges { start: 0 step: 0.25 end: 0.6 }"),
              ElementsAre(0, 0.25, 0.5));
  EXPECT_THAT(Expand("powers_of_two { from_exponent: 1 to_exponent: 4 }"),
              ElementsAre(2, 4, 8, 16));
  EXPECT_THAT(Expand("powers_of_two { from_exponent: -1 to_exponent: 0 }"),
              ElementsAre(0.5, 1));
  EXPECT_THAT(Expand("values: 100 ranges { start: 1 step: 1 end: 2 } "
                     "powers_of_two { from_exponent: 2 to_exponent: 3 }"),
              ElementsAre(100, 1, 2, 4, 8));
  EXPECT_THAT(Expand(""), ElementsAre());
}

TEST(SweepSpecTest, BadValuesAreNamed) {
  struct Case {
    std::string values;
    std::string error;
  };
  for (const Case& c : std::vector<Case>{
           {"ranges { start: 0 step: 0 end: 1 }",
            "p.ranges[0]: step is 0; it must be > 0"},
           {"ranges { start: 0 step: -1 end: 1 }", "p.ranges[0]: step is -1"},
           {"ranges { start: 2 step: 1 end: 1 }",
            "p.ranges[0]: start 2 is after end 1"},
           {"ranges { start: 0 step: 1e-9 end: 1 }",
            "p.ranges[0]: more than 10000 values"},
           {"powers_of_two { from_exponent: 3 to_exponent: 1 }",
            "p.powers_of_two: exponents 3 … 1"},
           {"powers_of_two { from_exponent: 0 to_exponent: 61 }",
            "p.powers_of_two"},
           {"values: [1, 2] ranges { start: 2 step: 1 end: 3 }",
            "p: the value 2 is given twice"},
           {"values: inf", "p.values[0]: not finite"},
       }) {
    sweep::v1::ParameterValues values;
    ASSERT_TRUE(client::ParseConfigMessage(c.values, "v",
                                           client::ConfigFormat::kText, &values)
                    .ok())
        << c.values;
    auto out = ExpandValues(values, "p");
    ASSERT_FALSE(out.ok()) << c.values;
    EXPECT_THAT(out.status().message(), HasSubstr(c.error)) << c.values;
  }
}

TEST(SweepSpecTest, EveryRuleIsCheckedWithFieldAndReason) {
  struct Case {
    std::string spec;
    std::string error;
  };
  const std::string el = "arms { agent: AGENT_KIND_EL }";
  for (
      const Case& c : std::vector<Case>{
          {"", "arms: a sweep needs at least one arm"},
          {"arms { }", "arms[0].agent: missing"},
          {"arms { agent: AGENT_KIND_EL scope { values: 2 } }",
           "arms[0].scope: an EL arm has no scope"},
          {"arms { agent: AGENT_KIND_RL depth { values: 2 } }",
           "arms[0].depth: an RL arm has no depth"},
          {"arms { agent: AGENT_KIND_EL alpha { values: 1.5 } }",
           "arms[0].alpha: alpha 1.5 is not in [0, 1]"},
          {"arms { agent: AGENT_KIND_EL depth { values: 2.5 } }",
           "arms[0].depth: depth 2.5 is not a whole number in 1 … 64"},
          {"arms { agent: AGENT_KIND_EL depth { values: 0 } }",
           "depth 0 is not a whole number"},
          {"arms { agent: AGENT_KIND_RL scope { values: 0 } }",
           "arms[0].scope: scope 0 is not in (0, 1e6]"},
          {"arms { agent: AGENT_KIND_RL gamma: 1 }",
           "arms[0].gamma: 1 is not in [0, 1)"},
          {"arms { agent: AGENT_KIND_EL gamma: 0.5 }",
           "arms[0].gamma: applies to RL arms only"},
          {"arms { agent: AGENT_KIND_EL rl_algorithm: RL_ALGORITHM_Q }",
           "arms[0].rl_algorithm: applies to RL arms only"},
          {"arms { agent: AGENT_KIND_EL ties: RL_TIE_ORDER_RANDOM }",
           "arms[0].ties: applies to RL arms only"},
          {"arms { agent: AGENT_KIND_EL scope_mode: RL_SCOPE_MODE_FIXED_DISC }",
           "arms[0].scope_mode: applies to RL arms only"},
          {"arms { agent: AGENT_KIND_COMMAND command: \"x\" "
           "frontier_value: 1 }",
           "arms[0].frontier_value: applies to RL arms only"},
          {"arms { agent: AGENT_KIND_RL frontier_value: inf }",
           "arms[0].frontier_value: not finite"},
          {"arms { agent: AGENT_KIND_RL proclivity: "
           "EL_PROCLIVITY_WEIGHT_TIMES_VALENCE }",
           "arms[0].proclivity: applies to EL arms only"},
          {"arms { agent: AGENT_KIND_RL depth_counts: "
           "EL_DEPTH_COUNTS_LEARNED_STEPS }",
           "arms[0].depth_counts: applies to EL arms only"},
          {"arms { agent: AGENT_KIND_EL depth { values: 1 } depth_counts: "
           "EL_DEPTH_COUNTS_LEARNED_STEPS }",
           "arms[0].depth: depth 1 counts no learned composite"},
          {"arms { agent: AGENT_KIND_EL command: \"x\" }",
           "arms[0].command: applies to AGENT_KIND_COMMAND arms only"},
          {"arms { agent: AGENT_KIND_COMMAND }",
           "arms[0].command: an AGENT_KIND_COMMAND arm needs a command"},
          {"arms { agent: AGENT_KIND_COMMAND command: \"prog {nope}\" }",
           "arms[0].command: unknown placeholder {nope}"},
          {"arms { agent: AGENT_KIND_COMMAND command: \"prog {depth}\" }",
           "arms[0].command: {depth} is used but the arm has no depth"},
          {"arms { agent: AGENT_KIND_COMMAND command: \"prog {seed\" }",
           "arms[0].command: the '{' at column 6 is never closed"},
          {"arms { agent: AGENT_KIND_EL label: \"a b\" }",
           "arms[0].label: 'a b' must be 1 … 40 characters"},
          {el + " " + el, "arms[1].label: 'el' is the label of an earlier"},
          {el + " arms { agent: AGENT_KIND_EL label: \"b\" valences { step_ok: "
                "nan } }",
           "arms[1].valences.step_ok: not finite"},
          {el + " repetitions: 0", "repetitions: 0 is not in 1 … 100000"},
          {el + " ticks: 0", "ticks: 0 is not in 1 … 10000000"},
          {el + " ticks: 10 window: 11", "window: 11 is not in 1 … 10"},
          {el + " concurrency: 0", "concurrency: 0 is not in 1 … 4096"},
          {el + " trial_timeout_s: 0", "trial_timeout_s: 0 is not in"},
          {el + " session { seed: 3 }", "session.seed: each trial's seed"},
          {el + " session { tick_limit: 3 }", "session.tick_limit"},
          {el + " session { agents: 2 }", "session.agents"},
          {el + " session { maze { builtin: \"open-8x10\" } }", "session.maze"},
          {el + " session { clock { mode: CLOCK_MODE_REALTIME } }",
           "session.clock.mode: trials run lockstep"},
          {el + " maze { builtin: \"nowhere\" }", "maze or session:"},
          {el + " maze { text: \"S.\\n.x\" }", "line 2, column 2"},
          {el + " session { food { period: 0 } }", "config.food.period"},
          {"repetitions: 100000 arms { agent: AGENT_KIND_EL depth { ranges "
           "{ start: 2 step: 1 end: 20 } } }",
           "arms: the sweep has more than 1000000 trials"},
      }) {
    auto sweep = Resolve(c.spec);
    ASSERT_FALSE(sweep.ok()) << c.spec;
    EXPECT_EQ(sweep.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(sweep.status().message(), HasSubstr(c.error)) << c.spec;
  }
}

TEST(SweepSpecTest, AgentCmdMustFitEveryArm) {
  auto sweep = Resolve("arms { agent: AGENT_KIND_RL }", "prog --depth {depth}");
  ASSERT_FALSE(sweep.ok());
  EXPECT_THAT(sweep.status().message(),
              HasSubstr("arms[0]: --agent-cmd: {depth} is used"));
  EXPECT_TRUE(Resolve("arms { agent: AGENT_KIND_RL }",
                      "prog --scope {scope} --seed {agent_seed}")
                  .ok());
  EXPECT_TRUE(Resolve("arms { agent: AGENT_KIND_COMMAND }", "prog").ok());
}

TEST(SweepSpecTest, DefaultsAreFilledIn) {
  auto sweep = Resolve(
      "arms { agent: AGENT_KIND_EL } arms { agent: AGENT_KIND_RL } "
      "arms { agent: AGENT_KIND_COMMAND command: \"prog {alpha}\" }");
  ASSERT_TRUE(sweep.ok()) << sweep.status();
  const sweep::v1::SweepSpec& s = sweep->spec;
  EXPECT_EQ(s.repetitions(), 1u);
  EXPECT_EQ(s.base_seed(), 1u);
  EXPECT_EQ(s.ticks(), 1000u);
  EXPECT_EQ(s.window(), 100u);
  // Unset stays unset (it changes no result); the runner's default depends
  // on the agents.
  EXPECT_FALSE(s.has_concurrency());
  EXPECT_EQ(TrialsInFlight(s, /*built_in=*/true), kBuiltInConcurrency);
  EXPECT_GE(TrialsInFlight(s, /*built_in=*/false), 2u);
  EXPECT_EQ(s.trial_timeout_s(), 600);
  EXPECT_EQ(s.maze().builtin(), "paper-8x10");
  EXPECT_EQ(s.session().clock().mode(), v1::CLOCK_MODE_LOCKSTEP);
  EXPECT_EQ(s.session().clock().deadline_ms(), 600000u);
  EXPECT_EQ(s.arms(0).label(), "el");
  EXPECT_THAT(s.arms(0).alpha().values(), ElementsAre(0));
  EXPECT_THAT(s.arms(0).depth().values(), ElementsAre(4));
  EXPECT_FALSE(s.arms(0).has_scope());
  EXPECT_EQ(s.arms(0).valences().step_ok(), 10);
  EXPECT_EQ(s.arms(0).valences().turn_right(), -0.3);
  EXPECT_EQ(s.arms(1).label(), "rl");
  EXPECT_THAT(s.arms(1).scope().values(), ElementsAre(2));
  EXPECT_EQ(s.arms(1).gamma(), 0.9);
  EXPECT_EQ(s.arms(1).rl_algorithm(), sweep::v1::RL_ALGORITHM_PLANNER);
  // The open modelling choices are named (docs/paper.md argues them).
  EXPECT_EQ(s.arms(0).proclivity(), sweep::v1::EL_PROCLIVITY_EXPECTED_VALENCE);
  EXPECT_EQ(s.arms(0).depth_counts(),
            sweep::v1::EL_DEPTH_COUNTS_INTENDED_STEPS);
  EXPECT_EQ(s.arms(1).ties(), sweep::v1::RL_TIE_ORDER_STEP_FIRST);
  EXPECT_EQ(s.arms(1).scope_mode(), sweep::v1::RL_SCOPE_MODE_MOVING);
  EXPECT_FALSE(s.arms(1).has_frontier_value());
  EXPECT_EQ(s.arms(2).proclivity(), sweep::v1::EL_PROCLIVITY_UNSPECIFIED);
  EXPECT_EQ(s.arms(2).ties(), sweep::v1::RL_TIE_ORDER_UNSPECIFIED);
  EXPECT_EQ(s.arms(2).label(), "command");
  EXPECT_FALSE(s.arms(2).has_depth());
  EXPECT_EQ(sweep->trials.size(), 3u);

  // Resolving a resolved spec changes nothing (merge and resume rely on
  // spec.txtpb being a fixed point).
  auto again = ResolveSweep(s);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(SpecText(again->spec), SpecText(s));
}

TEST(SweepSpecTest, TrialsAreNumberedArmThenAlphaThenDepthThenRep) {
  auto sweep = Resolve(
      "repetitions: 2 base_seed: 7 "
      "arms { agent: AGENT_KIND_EL alpha { values: [0, 0.5] } depth { "
      "values: [2, 3] } } "
      "arms { agent: AGENT_KIND_RL scope { powers_of_two { from_exponent: 1 "
      "to_exponent: 2 } } }");
  ASSERT_TRUE(sweep.ok()) << sweep.status();
  ASSERT_EQ(sweep->trials.size(), 2u * 2 * 2 + 2 * 2);
  std::vector<std::string> got;
  for (const Trial& t : sweep->trials) {
    got.push_back(absl::StrCat(t.number, ":", t.arm, ":", t.alpha, ":",
                               t.depth.value_or(0), ":", t.scope.value_or(0),
                               ":", t.rep));
    EXPECT_EQ(t.seed, world::DeriveSeed(7, t.number));
    EXPECT_EQ(t.agent_seed, world::DeriveSeed(t.seed, 1));
  }
  EXPECT_THAT(got, ElementsAre("0:0:0:2:0:0", "1:0:0:2:0:1", "2:0:0:3:0:0",
                               "3:0:0:3:0:1", "4:0:0.5:2:0:0", "5:0:0.5:2:0:1",
                               "6:0:0.5:3:0:0", "7:0:0.5:3:0:1", "8:1:0:0:2:0",
                               "9:1:0:0:2:1", "10:1:0:0:4:0", "11:1:0:0:4:1"));
  // Seeds of nearby trials are unrelated, and differ from the base.
  EXPECT_NE(sweep->trials[0].seed, sweep->trials[1].seed);
  EXPECT_NE(sweep->trials[0].seed, 7u);
}

TEST(SweepSpecTest, TrialSessionIsTheSpecsSessionWithOneAgent) {
  auto sweep = Resolve(
      "ticks: 50 maze { builtin: \"open-8x10\" } session { food { initial: 3 "
      "} } arms { agent: AGENT_KIND_EL }");
  ASSERT_TRUE(sweep.ok()) << sweep.status();
  const auto config = TrialSession(sweep->spec, sweep->trials[0]);
  EXPECT_EQ(config.maze().builtin(), "open-8x10");
  EXPECT_EQ(config.seed(), sweep->trials[0].seed);
  EXPECT_EQ(config.tick_limit(), 50u);
  EXPECT_EQ(config.agents(), 1u);
  EXPECT_EQ(config.limits().max_agents(), 1u);
  EXPECT_EQ(config.food().initial(), 3u);
  EXPECT_EQ(config.clock().mode(), v1::CLOCK_MODE_LOCKSTEP);
}

TEST(SweepSpecTest, CommandTemplatesExpandEveryPlaceholder) {
  auto sweep = Resolve(
      "ticks: 20 arms { agent: AGENT_KIND_COMMAND command: \"p\" alpha { "
      "values: 0.25 } depth { values: 3 } scope { values: 1.5 } }");
  ASSERT_TRUE(sweep.ok()) << sweep.status();
  const Trial& t = sweep->trials[0];
  auto cmd = ExpandCommand(
      "p {server} {session} {seed} {agent_seed} {alpha} {depth} {scope} "
      "{ticks} {trial} {rep}",
      t, sweep->spec, "h:1", "s-1");
  ASSERT_TRUE(cmd.ok()) << cmd.status();
  EXPECT_EQ(*cmd, absl::StrCat("p h:1 s-1 ", t.seed, " ", t.agent_seed,
                               " 0.25 3 1.5 20 0 0"));
}

TEST(SweepSpecTest, FormatNumberIsShortestRoundTrip) {
  EXPECT_EQ(FormatNumber(0), "0");
  EXPECT_EQ(FormatNumber(0.5), "0.5");
  EXPECT_EQ(FormatNumber(2048), "2048");
  EXPECT_EQ(FormatNumber(0.1), "0.1");
  EXPECT_EQ(FormatNumber(-0.3), "-0.3");
}

TEST(SweepSpecTest, Shards) {
  auto shard = ParseShard("2/4");
  ASSERT_TRUE(shard.ok());
  EXPECT_TRUE(shard->Has(2));
  EXPECT_TRUE(shard->Has(6));
  EXPECT_FALSE(shard->Has(3));
  for (const char* bad : {"4/4", "1", "a/2", "0/0", "-1/2", "1/2/3", ""}) {
    auto s = ParseShard(bad);
    ASSERT_FALSE(s.ok()) << bad;
    EXPECT_THAT(s.status().message(), HasSubstr("must be I/N")) << bad;
  }
}

// deploy/sweeps/paper.txtpb says what `umwelt reproduce` runs.
TEST(SweepSpecTest, PaperSpecFileMatchesReproduce) {
  auto file = LoadSweepSpec(UMWELT_TEST_SOURCE("deploy/sweeps/paper.txtpb"));
  ASSERT_TRUE(file.ok()) << file.status();
  auto from_file = ResolveSweep(*file);
  auto from_code = ResolveSweep(PaperSpec(15, 1));
  ASSERT_TRUE(from_file.ok()) << from_file.status();
  ASSERT_TRUE(from_code.ok()) << from_code.status();
  EXPECT_EQ(SpecText(from_file->spec), SpecText(from_code->spec));
  EXPECT_EQ(from_code->trials.size(), 15u * (1 + 2 * 11 + 2 * 19));
}

TEST(SweepSpecTest, ExampleSpecsResolve) {
  for (const char* name :
       {"paper-rl.txtpb", "python-agent.txtpb", "sensitivity.txtpb"}) {
    auto spec =
        LoadSweepSpec(absl::StrCat(UMWELT_SOURCE_DIR, "/deploy/sweeps/", name));
    ASSERT_TRUE(spec.ok()) << spec.status();
    auto sweep = ResolveSweep(*spec);
    EXPECT_TRUE(sweep.ok()) << name << ": " << sweep.status();
  }
}

// The report's words for a resolved spec's numbers (spec_words.h).
TEST(SpecWords, ValueSetsAndSignedNumbers) {
  auto values = [](std::vector<double> v) {
    sweep::v1::ParameterValues p;
    for (double x : v) p.add_values(x);
    return p;
  };
  EXPECT_EQ(ValueSet(values({0, 0.5})), "{0, 0.5}");
  EXPECT_EQ(ValueSet(values({2, 3, 4, 5})), "{2 … 5}");
  EXPECT_EQ(ValueSet(values({2, 4, 8, 16})), "{2^1 … 2^4}");
  EXPECT_EQ(ValueSet(values({2, 4})), "{2, 4}");
  EXPECT_EQ(ValueSet(values({3, 6, 12})), "{3, 6, 12}");
  EXPECT_EQ(ValueSet(values({})), "{}");
  EXPECT_EQ(FirstValue(values({10})), "10");
  EXPECT_EQ(Signed(10), "+10");
  EXPECT_EQ(Signed(-0.3), "−0.3");
  EXPECT_EQ(Signed(0), "0");
  // The paper's experiments in words, from their resolved spec.
  auto sweep = ResolveSweep(PaperSpec(2, 1));
  ASSERT_TRUE(sweep.ok());
  const auto* rl = ArmNamed(sweep->spec, kRlForagingArm);
  const auto* el = ArmNamed(sweep->spec, kElForagingArm);
  ASSERT_TRUE(rl != nullptr && el != nullptr);
  EXPECT_EQ(ValueSet(rl->scope()), "{2^1 … 2^11}");
  EXPECT_EQ(ValueSet(el->depth()), "{2 … 20}");
  EXPECT_EQ(ValueSet(el->alpha()), "{0, 0.5}");
  EXPECT_EQ(ArmNamed(sweep->spec, "nope"), nullptr);
}

// Each kind of arm refuses the fields that are another kind's, naming
// them; an arm of no kind is refused too.
TEST(SweepSpecTest, AgentKindsOwnTheirFields) {
  auto refusal = [](const std::string& arm) {
    auto spec = ParseSweepSpec(absl::StrCat("arms { ", arm, " }"), "t.txtpb");
    EXPECT_TRUE(spec.ok());
    auto sweep = ResolveSweep(*spec);
    return sweep.ok() ? std::string() : std::string(sweep.status().message());
  };
  EXPECT_EQ(refusal("agent: AGENT_KIND_EL scope { values: 2 }"),
            "arms[0].scope: an EL arm has no scope (the enactive body "
            "perceives nothing); vary depth instead");
  EXPECT_EQ(refusal("agent: AGENT_KIND_RL depth { values: 2 }"),
            "arms[0].depth: an RL arm has no depth (that is the EL agent's "
            "d); vary scope instead");
  EXPECT_EQ(refusal("agent: AGENT_KIND_EL gamma: 0.5"),
            "arms[0].gamma: applies to RL arms only");
  EXPECT_EQ(refusal("agent: AGENT_KIND_RL depth_counts: "
                    "EL_DEPTH_COUNTS_LEARNED_STEPS"),
            "arms[0].depth_counts: applies to EL arms only");
  EXPECT_EQ(refusal("agent: AGENT_KIND_EL command: \"x\""),
            "arms[0].command: applies to AGENT_KIND_COMMAND arms only (to "
            "run every arm through a program, use --agent-cmd)");
  EXPECT_EQ(refusal("label: \"x\""),
            "arms[0].agent: missing; use AGENT_KIND_EL, AGENT_KIND_RL or "
            "AGENT_KIND_COMMAND");
  EXPECT_EQ(refusal("agent: AGENT_KIND_RL ties: 9"),
            "arms[0].ties: unknown value 9");
  auto el = ResolveSweep(*ParseSweepSpec("arms { agent: AGENT_KIND_EL }", ""));
  ASSERT_TRUE(el.ok());
  EXPECT_EQ(el->spec.arms(0).label(), "el");
  EXPECT_EQ(el->spec.arms(0).depth().values(0), el::Options().depth);
  EXPECT_TRUE(BuiltIn(el->spec.arms(0)));
}

}  // namespace
}  // namespace umwelt::experiments
