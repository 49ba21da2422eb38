// Tests of the EL agent library (agents/el): the valence file format, the
// memory, each phase of the decision cycle on hand-built memories, and the
// agent driven by scripted results and by a tiny simulated corridor.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "agents/el/agent.h"
#include "agents/el/memory.h"
#include "agents/el/valences.h"
#include "gtest/gtest.h"
#include "world/rng.h"
#include "world/world.h"

namespace umwelt::el {
namespace {

using world::Experiment;

constexpr InteractionId kStepOk = Memory::PrimitiveId(Experiment::kStep, true);
constexpr InteractionId kStepFail =
    Memory::PrimitiveId(Experiment::kStep, false);
constexpr InteractionId kLeft =
    Memory::PrimitiveId(Experiment::kTurnLeft, true);
constexpr InteractionId kLeftFail =
    Memory::PrimitiveId(Experiment::kTurnLeft, false);
constexpr InteractionId kRight =
    Memory::PrimitiveId(Experiment::kTurnRight, true);

std::string Message(const absl::Status& status) {
  return std::string(status.message());
}

// Every learned composite (weight ≥ 1) as label -> weight.
std::map<std::string, uint32_t> Learned(const Memory& memory) {
  std::map<std::string, uint32_t> learned;
  for (InteractionId id = Memory::kPrimitiveCount; id < memory.size(); ++id) {
    if (memory.at(id).weight > 0)
      learned[memory.Label(id)] = memory.at(id).weight;
  }
  return learned;
}

// A 1-D corridor of `length` cells: the body starts at the west end facing
// east; a step moves one cell along the corridor and fails at either end;
// either turn faces the body the other way (and always succeeds).
class Corridor {
 public:
  explicit Corridor(int length) : length_(length) {}

  bool Enact(Experiment experiment) {
    if (experiment != Experiment::kStep) {
      direction_ = -direction_;
      return true;
    }
    const int next = x_ + direction_;
    if (next < 0 || next >= length_) return false;
    x_ = next;
    return true;
  }

 private:
  int length_;
  int x_ = 0;
  int direction_ = 1;
};

Agent MakeAgent(const Options& options) {
  absl::StatusOr<Agent> agent = Agent::Create(options);
  EXPECT_TRUE(agent.ok()) << agent.status();
  return *std::move(agent);
}

StepRecord Tick(Agent& agent, bool success) {
  absl::StatusOr<StepRecord> record = agent.OnResult(success);
  EXPECT_TRUE(record.ok()) << record.status();
  return record.ok() ? *record : StepRecord{};
}

// Runs `agent` for `steps` ticks in `corridor` and returns the records.
std::vector<StepRecord> RunIn(Agent& agent, Corridor& corridor, int steps) {
  std::vector<StepRecord> records;
  for (int i = 0; i < steps; ++i) {
    records.push_back(Tick(agent, corridor.Enact(agent.NextExperiment())));
  }
  return records;
}

// ---------------------------------------------------------------- Valences

TEST(ValencesTest, DefaultsAreThePapers) {
  const Valences v;
  EXPECT_EQ(v.Of(Experiment::kStep, true), 10.0);
  EXPECT_EQ(v.Of(Experiment::kStep, false), -1.0);
  EXPECT_EQ(v.Of(Experiment::kTurnLeft, true), -0.3);
  EXPECT_EQ(v.Of(Experiment::kTurnRight, true), -0.3);
}

TEST(ValencesTest, FailedTurnHasTheTurnsValence) {
  Valences v;
  v.turn_left = -0.5;
  v.turn_right = 2.0;
  EXPECT_EQ(v.Of(Experiment::kTurnLeft, false), -0.5);
  EXPECT_EQ(v.Of(Experiment::kTurnRight, false), 2.0);
}

TEST(ValencesTest, ParsesCommentsBlankLinesTabsAndCrlf) {
  absl::StatusOr<Valences> v = ParseValences(
      "# a model\n"
      "\n"
      "turn_right\t-0.25   # trailing comment\r\n"
      "  step_ok 12.5\n"
      "step_fail -2\n"
      "turn_left 1e-1");
  ASSERT_TRUE(v.ok()) << v.status();
  EXPECT_EQ(v->step_ok, 12.5);
  EXPECT_EQ(v->step_fail, -2.0);
  EXPECT_EQ(v->turn_left, 0.1);
  EXPECT_EQ(v->turn_right, -0.25);
}

TEST(ValencesTest, FormatRoundTrips) {
  Valences v{.step_ok = 0.1,
             .step_fail = -1.0 / 3.0,
             .turn_left = -0.3,
             .turn_right = 1e-300};
  const std::string text = FormatValences(v);
  EXPECT_EQ(text,
            "step_ok 0.1\nstep_fail -0.3333333333333333\nturn_left -0.3\n"
            "turn_right 1e-300\n");
  absl::StatusOr<Valences> back = ParseValences(text);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(*back, v);
  absl::StatusOr<Valences> paper = ParseValences(FormatValences(Valences{}));
  ASSERT_TRUE(paper.ok()) << paper.status();
  EXPECT_EQ(*paper, Valences{});
}

struct BadValences {
  const char* text;
  const char* message;
};

TEST(ValencesTest, EveryErrorNamesTheLineAndTheProblem) {
  constexpr char kRest[] = "step_fail -1\nturn_left -0.3\nturn_right -0.3\n";
  const std::vector<BadValences> cases = {
      {"step_ok 10\njump 3\n",
       "my.val line 2: unknown name 'jump' (expected one of step_ok, "
       "step_fail, turn_left, turn_right)"},
      {"step_ok\n", "my.val line 1: expected 'NAME VALUE', got 1 field(s)"},
      {"# c\nstep_ok 1 2\n",
       "my.val line 2: expected 'NAME VALUE', got 3 field(s)"},
      {"step_ok ten\n", "my.val line 1: 'ten' is not a number (step_ok)"},
      {"step_ok 10x\n", "my.val line 1: '10x' is not a number (step_ok)"},
      {"step_ok inf\n", "my.val line 1: step_ok must be finite, got 'inf'"},
      {"step_ok nan\n", "my.val line 1: step_ok must be finite, got 'nan'"},
      {"step_ok 1\n\nstep_ok 2\n",
       "my.val line 3: step_ok is given twice (first on line 1)"},
      {"step_ok 10\nstep_fail -1\nturn_left -0.3\n",
       "my.val: turn_right is missing"},
      {"", "my.val: step_ok is missing"},
      {"STEP_OK 10\n",
       "my.val line 1: unknown name 'STEP_OK' (expected one of step_ok, "
       "step_fail, turn_left, turn_right)"},
  };
  for (const BadValences& c : cases) {
    absl::StatusOr<Valences> v = ParseValences(c.text, "my.val");
    ASSERT_FALSE(v.ok()) << c.text;
    EXPECT_EQ(v.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(Message(v.status()), c.message);
  }
  // The same errors are found mid-file, after valid lines.
  absl::StatusOr<Valences> v =
      ParseValences(std::string(kRest) + "step_ok x\n", "f");
  ASSERT_FALSE(v.ok());
  EXPECT_EQ(Message(v.status()), "f line 4: 'x' is not a number (step_ok)");
}

// ------------------------------------------------------------------ Memory

TEST(MemoryTest, PrimitivesHaveFixedIdsValencesAndLabels) {
  const Memory memory(Valences{});
  ASSERT_EQ(memory.size(), 6u);
  EXPECT_EQ(memory.learned_count(), 0u);
  const std::array<const char*, 6> labels = {"step_ok",    "step_fail",
                                             "turn_left",  "turn_left_fail",
                                             "turn_right", "turn_right_fail"};
  const std::array<double, 6> valences = {10, -1, -0.3, -0.3, -0.3, -0.3};
  for (InteractionId id = 0; id < 6; ++id) {
    EXPECT_TRUE(memory.at(id).primitive());
    EXPECT_EQ(memory.Label(id), labels[id]);
    EXPECT_EQ(memory.at(id).valence, valences[id]);
    EXPECT_EQ(memory.at(id).length, 1u);
    EXPECT_EQ(memory.at(id).success, id % 2 == 0);
  }
}

TEST(MemoryTest, CompositeSumsValenceAndLengthAndCountsWeight) {
  Memory memory(Valences{});
  const InteractionId pair = memory.Reinforce(kLeft, kStepOk);
  EXPECT_EQ(memory.at(pair).weight, 1u);
  EXPECT_DOUBLE_EQ(memory.at(pair).valence, 9.7);
  EXPECT_EQ(memory.at(pair).length, 2u);
  EXPECT_EQ(memory.at(pair).experiment, Experiment::kTurnLeft);
  EXPECT_EQ(memory.Reinforce(kLeft, kStepOk), pair);
  EXPECT_EQ(memory.at(pair).weight, 2u);
  const InteractionId triple = memory.Reinforce(kStepFail, pair);
  EXPECT_DOUBLE_EQ(memory.at(triple).valence, 8.7);
  EXPECT_EQ(memory.at(triple).length, 3u);
  EXPECT_EQ(memory.Label(triple), "<step_fail <turn_left step_ok>>");
  EXPECT_EQ(memory.Find(kStepFail, pair), triple);
  EXPECT_FALSE(memory.Find(pair, kStepFail).has_value());
  EXPECT_EQ(memory.learned_count(), 2u);
  std::vector<InteractionId> steps;
  memory.AppendSteps(triple, &steps);
  EXPECT_EQ(steps, (std::vector<InteractionId>{kStepFail, kLeft, kStepOk}));
}

TEST(MemoryTest, RecordedCompositeIsNotLearnedUntilReinforced) {
  Memory memory(Valences{});
  const InteractionId id = memory.Record(kStepOk, kStepFail);
  EXPECT_EQ(memory.at(id).weight, 0u);
  EXPECT_EQ(memory.learned_count(), 0u);
  EXPECT_TRUE(memory.LearnedWithPre(kStepOk).empty());
  EXPECT_EQ(memory.Record(kStepOk, kStepFail), id);
  EXPECT_EQ(memory.Reinforce(kStepOk, kStepFail), id);
  EXPECT_EQ(memory.at(id).weight, 1u);
  EXPECT_EQ(memory.learned_count(), 1u);
  EXPECT_EQ(memory.LearnedWithPre(kStepOk).size(), 1u);
}

TEST(MemoryTest, AlternatesAreDistinctAndNeverTheIntentionItself) {
  Memory memory(Valences{});
  memory.AddAlternate(kStepOk, kStepFail);
  memory.AddAlternate(kStepOk, kStepFail);
  memory.AddAlternate(kStepOk, kStepOk);
  EXPECT_EQ(memory.at(kStepOk).alternates,
            std::vector<InteractionId>{kStepFail});
}

// ------------------------------------------------- Phases 1-4 in isolation

TEST(ContextTest, EmptyAtTheStart) {
  const Memory memory(Valences{});
  EXPECT_TRUE(BuildContext(memory, History{}).empty());
}

TEST(ContextTest, PrimitiveEnactedWithoutSuper) {
  const Memory memory(Valences{});
  EXPECT_EQ(BuildContext(memory, History{.previous = kLeft}),
            std::vector<InteractionId>{kLeft});
}

TEST(ContextTest, CompositeEnactedBringsItsPostAndTheSuperInteraction) {
  Memory memory(Valences{});
  const InteractionId enacted = memory.Reinforce(kLeft, kStepOk);
  const InteractionId super = memory.Reinforce(kStepFail, enacted);
  const History history{
      .previous = enacted, .penultimate = kStepFail, .super = super};
  EXPECT_EQ(BuildContext(memory, history),
            (std::vector<InteractionId>{enacted, kStepOk, super}));
}

TEST(ContextTest, LearnMovesTheHistoryOn) {
  Memory memory(Valences{});
  History history;
  Learn(memory, history, kStepOk, 4);
  EXPECT_EQ(BuildContext(memory, history), std::vector<InteractionId>{kStepOk});
  Learn(memory, history, kLeft, 4);
  const InteractionId super = *memory.Find(kStepOk, kLeft);
  EXPECT_EQ(history.previous, kLeft);
  EXPECT_EQ(history.penultimate, kStepOk);
  EXPECT_EQ(history.super, super);
  EXPECT_EQ(BuildContext(memory, history),
            (std::vector<InteractionId>{kLeft, super}));
}

TEST(ContextTest, NoSuperInteractionWhenItWouldBeLongerThanDepth) {
  Memory memory(Valences{});
  History history;
  const InteractionId pair = memory.Reinforce(kLeft, kStepOk);
  Learn(memory, history, kStepOk, 2);
  Learn(memory, history, pair, 2);  // ⟨step_ok, pair⟩ is 3 steps > 2
  EXPECT_EQ(history.super, kNoInteraction);
  EXPECT_EQ(BuildContext(memory, history),
            (std::vector<InteractionId>{pair, kStepOk}));
}

TEST(ActivationTest, LearnedCompositesWhosePreIsInTheContext) {
  Memory memory(Valences{});
  const InteractionId a = memory.Reinforce(kStepOk, kStepOk);
  const InteractionId b = memory.Reinforce(kLeft, kStepOk);
  const InteractionId c = memory.Reinforce(kStepOk, kLeft);
  const InteractionId d = memory.Reinforce(a, kRight);
  memory.Record(kStepOk, kRight);      // weight 0: not activated
  memory.Reinforce(kStepFail, kLeft);  // pre not in the context
  EXPECT_EQ(Activate(memory, std::vector<InteractionId>{kStepOk}),
            (std::vector<InteractionId>{a, c}));
  EXPECT_EQ(Activate(memory, std::vector<InteractionId>{kLeft, a}),
            (std::vector<InteractionId>{b, d}));
  EXPECT_TRUE(Activate(memory, std::vector<InteractionId>{kRight}).empty());
  EXPECT_TRUE(Activate(memory, {}).empty());
}

TEST(ProposalTest, ZeroProposalForEveryPrimitiveExperiment) {
  const Memory memory(Valences{});
  for (Proclivity mode :
       {Proclivity::kWeightTimesValence, Proclivity::kExpectedValence}) {
    const std::vector<Proposal> proposals = Propose(memory, {}, mode);
    ASSERT_EQ(proposals.size(), 3u);
    EXPECT_EQ(proposals[0].intention, kStepOk);
    EXPECT_EQ(proposals[1].intention, kLeft);
    EXPECT_EQ(proposals[2].intention, kRight);
    for (const Proposal& p : proposals) EXPECT_EQ(p.proclivity, 0.0);
  }
}

TEST(ProposalTest, UntriedExperimentsAreChosenFromAnEmptyMemory) {
  std::array<int, 3> chosen{};
  for (uint64_t seed = 0; seed < 60; ++seed) {
    Agent agent = MakeAgent({.seed = seed});
    ++chosen[static_cast<int>(agent.NextExperiment())];
  }
  for (int count : chosen) EXPECT_GT(count, 5);
}

TEST(ProposalTest, ProposalsForOneInteractionAreSummed) {
  Memory memory(Valences{});
  const InteractionId a = memory.Reinforce(kStepOk, kLeft);
  memory.Reinforce(kStepOk, kLeft);  // weight 2
  const InteractionId pair = memory.Reinforce(kLeft, kStepOk);
  const InteractionId b = memory.Reinforce(kRight, kLeft);
  memory.Reinforce(kRight, kLeft);
  memory.Reinforce(kRight, kLeft);  // weight 3
  const InteractionId c = memory.Reinforce(kStepOk, pair);
  const std::vector<Proposal> proposals =
      Propose(memory, std::vector<InteractionId>{a, b, c},
              Proclivity::kWeightTimesValence);
  ASSERT_EQ(proposals.size(), 4u);  // step, left (summed), right, pair
  EXPECT_EQ(proposals[1].intention, kLeft);
  EXPECT_DOUBLE_EQ(proposals[1].proposed, (2 + 3) * -0.3);
  EXPECT_DOUBLE_EQ(proposals[1].proclivity, (2 + 3) * -0.3);
  EXPECT_EQ(proposals[0].proclivity, 0.0);
  EXPECT_EQ(proposals[2].proclivity, 0.0);
  EXPECT_EQ(proposals[3].intention, pair);
  EXPECT_DOUBLE_EQ(proposals[3].proclivity, 1 * 9.7);
  world::Rng rng(1);
  EXPECT_EQ(SelectIntention(proposals, rng), pair);
}

TEST(ProposalTest, ExpectedFailureCountsAgainstTheIntention) {
  Memory memory(Valences{});
  // In the context kRight the agent has seen step succeed twice and fail
  // three times, and step_ok was once enacted as step_fail.
  const InteractionId ok = memory.Reinforce(kRight, kStepOk);
  memory.Reinforce(kRight, kStepOk);
  const InteractionId fail = memory.Reinforce(kRight, kStepFail);
  memory.Reinforce(kRight, kStepFail);
  memory.Reinforce(kRight, kStepFail);
  const std::vector<InteractionId> activated = {ok, fail};

  std::vector<Proposal> before =
      Propose(memory, activated, Proclivity::kWeightTimesValence);
  EXPECT_DOUBLE_EQ(before[0].proclivity, 2 * 10.0);  // no alternate yet
  EXPECT_EQ(before[0].expected_failure, 0.0);

  memory.AddAlternate(kStepOk, kStepFail);
  std::vector<Proposal> after =
      Propose(memory, activated, Proclivity::kWeightTimesValence);
  ASSERT_EQ(after[0].intention, kStepOk);
  EXPECT_DOUBLE_EQ(after[0].proposed, 2 * 10.0);
  EXPECT_DOUBLE_EQ(after[0].expected_failure, 3 * -1.0);
  EXPECT_DOUBLE_EQ(after[0].proclivity, 17.0);
  // step_fail itself is a proposal too (as in radical interactionism).
  ASSERT_EQ(after.size(), 4u);
  EXPECT_EQ(after[3].intention, kStepFail);
  EXPECT_DOUBLE_EQ(after[3].proclivity, -3.0);
}

// The paper's r × P: each intention's expected valence, its outcomes
// weighted by how strongly the context predicts each.
TEST(ProposalTest, ExpectedValenceNormalisesPerIntention) {
  Memory memory(Valences{});
  // Context kRight: step succeeded twice and failed three times; step_ok
  // was once enacted as step_fail.
  const InteractionId ok = memory.Reinforce(kRight, kStepOk);
  memory.Reinforce(kRight, kStepOk);
  const InteractionId fail = memory.Reinforce(kRight, kStepFail);
  memory.Reinforce(kRight, kStepFail);
  memory.Reinforce(kRight, kStepFail);
  memory.AddAlternate(kStepOk, kStepFail);
  const std::vector<Proposal> p =
      Propose(memory, std::vector<InteractionId>{ok, fail},
              Proclivity::kExpectedValence);
  ASSERT_EQ(p[0].intention, kStepOk);
  EXPECT_DOUBLE_EQ(p[0].weight, 2);
  EXPECT_DOUBLE_EQ(p[0].alternate_weight, 3);
  // (2 × 10 + 3 × −1) / 5.
  EXPECT_DOUBLE_EQ(p[0].proclivity, 17.0 / 5);
  // Intentions nothing predicts are worth 0, as with weight × valence.
  EXPECT_EQ(p[1].proclivity, 0.0);
  EXPECT_EQ(p[2].proclivity, 0.0);
  ASSERT_EQ(p[3].intention, kStepFail);
  EXPECT_DOUBLE_EQ(p[3].proclivity, -1.0);
}

// Under weight × valence the turn enacted more often in a context weighs
// more and so is worse; under expected valence both turns are worth their
// valence, however often they were enacted, and the tie is drawn.
TEST(ProposalTest, TheMoreFrequentTurnIsNotTheWorseUnderExpectedValence) {
  Memory memory(Valences{});
  const InteractionId left = memory.Reinforce(kStepFail, kLeft);
  memory.Reinforce(kStepFail, kLeft);
  memory.Reinforce(kStepFail, kLeft);                               // weight 3
  const InteractionId right = memory.Reinforce(kStepFail, kRight);  // 1
  memory.AddAlternate(kStepOk, kStepFail);
  const InteractionId bump = memory.Reinforce(kStepFail, kStepFail);
  const std::vector<InteractionId> activated = {left, right, bump};

  const auto weighted =
      Propose(memory, activated, Proclivity::kWeightTimesValence);
  EXPECT_DOUBLE_EQ(weighted[1].proclivity, 3 * -0.3);
  EXPECT_DOUBLE_EQ(weighted[2].proclivity, 1 * -0.3);
  const auto expected =
      Propose(memory, activated, Proclivity::kExpectedValence);
  EXPECT_DOUBLE_EQ(expected[1].proclivity, -0.3);
  EXPECT_DOUBLE_EQ(expected[2].proclivity, -0.3);
  // The step predicted to bump is worse than either turn in both.
  EXPECT_DOUBLE_EQ(expected[0].proclivity, -1.0);

  std::array<int, Memory::kPrimitiveCount> chosen{};
  for (uint64_t seed = 0; seed < 200; ++seed) {
    world::Rng rng(seed);
    ++chosen[SelectIntention(expected, rng)];
    world::Rng again(seed);
    EXPECT_EQ(SelectIntention(weighted, again), kRight);
  }
  EXPECT_EQ(chosen[kStepOk], 0);
  EXPECT_GT(chosen[kLeft], 60);
  EXPECT_GT(chosen[kRight], 60);
}

// The trap of a few bumps: with P the raw share, three bumps in a context
// make a step worth the bump's valence for good, below a turn's, and at
// α = 0 nothing tries it again. Laplace's rule adds one imagined success
// and one imagined failure, so the step is still worth trying.
TEST(ProposalTest, LaplacesRuleKeepsAFewBumpsFromFixingTheStepAtABump) {
  Memory memory(Valences{});
  memory.AddAlternate(kStepOk, kStepFail);
  const InteractionId bump = memory.Reinforce(kLeft, kStepFail);
  memory.Reinforce(kLeft, kStepFail);
  memory.Reinforce(kLeft, kStepFail);
  const std::vector<InteractionId> activated = {bump};
  const auto share = Propose(memory, activated, Proclivity::kExpectedValence,
                             Probability::kShare);
  ASSERT_EQ(share[0].intention, kStepOk);
  EXPECT_DOUBLE_EQ(share[0].proclivity, -1.0);
  const auto laplace = Propose(memory, activated, Proclivity::kExpectedValence,
                               Probability::kLaplace);
  // (3 × −1 + 10 − 1) / (3 + 2).
  EXPECT_DOUBLE_EQ(laplace[0].proclivity, 6.0 / 5);
  for (uint64_t seed = 0; seed < 20; ++seed) {
    // Intending the step's success or its failure is trying the step.
    world::Rng rng(seed);
    const InteractionId turn = SelectIntention(share, rng);
    EXPECT_TRUE(turn == kLeft || turn == kRight) << turn;
    world::Rng again(seed);
    const InteractionId step = SelectIntention(laplace, again);
    EXPECT_TRUE(step == kStepOk || step == kStepFail) << step;
  }
  // Weight × valence has no P: the estimate changes nothing there.
  EXPECT_EQ(Propose(memory, activated, Proclivity::kWeightTimesValence,
                    Probability::kLaplace)[0]
                .proclivity,
            Propose(memory, activated, Proclivity::kWeightTimesValence)[0]
                .proclivity);
}

TEST(ProposalTest, ProbabilityNamesReadBackAndOthersAreRefused) {
  for (Probability p : {Probability::kShare, Probability::kLaplace}) {
    EXPECT_EQ(*ParseProbability(ProbabilityName(p)), p);
  }
  const auto bad = ParseProbability("bayes");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("share or laplace"), std::string::npos);
}

TEST(ProposalTest, AnAlternateNobodyPredictsCostsNothing) {
  Memory memory(Valences{});
  memory.AddAlternate(kStepOk, kStepFail);
  const InteractionId ok = memory.Reinforce(kRight, kStepOk);
  memory.Reinforce(kLeft, kStepFail);  // not activated
  const std::vector<Proposal> proposals = Propose(
      memory, std::vector<InteractionId>{ok}, Proclivity::kWeightTimesValence);
  EXPECT_EQ(proposals[0].expected_failure, 0.0);
  EXPECT_DOUBLE_EQ(proposals[0].proclivity, 10.0);
}

TEST(ProposalTest, ExpectedFailuresCanMakeTheAgentAvoidAStep) {
  Memory memory(Valences{});
  memory.AddAlternate(kStepOk, kStepFail);
  const InteractionId fail = memory.Reinforce(kStepFail, kStepFail);
  const InteractionId left = memory.Reinforce(kStepFail, kLeft);
  const std::vector<Proposal> proposals =
      Propose(memory, std::vector<InteractionId>{fail, left},
              Proclivity::kWeightTimesValence);
  // step_ok: 0 - 1 (expected failure); turn_left: -0.3; turn_right: 0.
  EXPECT_DOUBLE_EQ(proposals[0].proclivity, -1.0);
  EXPECT_DOUBLE_EQ(proposals[1].proclivity, -0.3);
  world::Rng rng(3);
  EXPECT_EQ(SelectIntention(proposals, rng), kRight);
}

TEST(SelectionTest, UniqueBestDrawsNothing) {
  const std::vector<Proposal> proposals = {
      {.intention = kStepOk, .proclivity = 1.0},
      {.intention = kLeft, .proclivity = 2.0},
      {.intention = kRight, .proclivity = -5.0}};
  world::Rng rng(9);
  const world::Rng before = rng;
  EXPECT_EQ(SelectIntention(proposals, rng), kLeft);
  EXPECT_TRUE(rng == before);
}

TEST(SelectionTest, TiesAreBrokenByTheRngAmongTheBestOnly) {
  const std::vector<Proposal> proposals = {
      {.intention = kStepOk, .proclivity = 3.0},
      {.intention = kLeft, .proclivity = -1.0},
      {.intention = kRight, .proclivity = 3.0},
      {.intention = kStepFail, .proclivity = 3.0}};
  std::map<InteractionId, int> chosen;
  world::Rng rng(5);
  for (int i = 0; i < 3000; ++i) ++chosen[SelectIntention(proposals, rng)];
  EXPECT_EQ(chosen.count(kLeft), 0u);
  for (InteractionId id : {kStepOk, kRight, kStepFail}) {
    EXPECT_GT(chosen[id], 900) << id;
    EXPECT_LT(chosen[id], 1100) << id;
  }
  // The choice is the k-th tied proposal, k = Uniform(3) of the same Rng.
  world::Rng a(77);
  world::Rng b(77);
  const std::array<InteractionId, 3> tied = {kStepOk, kRight, kStepFail};
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(SelectIntention(proposals, a), tied[b.Uniform(3)]);
  }
}

// ---------------------------------------------------------- Phase 5: rebuild

TEST(RebuildTest, CompletedIntentionIsItself) {
  Memory memory(Valences{});
  const InteractionId pair = memory.Reinforce(kLeft, kStepOk);
  const InteractionId intended = memory.Reinforce(kStepOk, pair);
  absl::StatusOr<InteractionId> enacted = RebuildEnacted(
      memory, intended, std::vector<InteractionId>{kStepOk, kLeft, kStepOk});
  ASSERT_TRUE(enacted.ok()) << enacted.status();
  EXPECT_EQ(*enacted, intended);
}

TEST(RebuildTest, AbortInThePostComposesThePrefixWithTheUnexpectedStep) {
  Memory memory(Valences{});
  const InteractionId pair = memory.Reinforce(kLeft, kStepOk);
  const InteractionId intended = memory.Reinforce(kStepOk, pair);
  const size_t learned = memory.learned_count();
  absl::StatusOr<InteractionId> enacted = RebuildEnacted(
      memory, intended, std::vector<InteractionId>{kStepOk, kLeft, kStepFail});
  ASSERT_TRUE(enacted.ok()) << enacted.status();
  EXPECT_EQ(memory.Label(*enacted), "<step_ok <turn_left step_fail>>");
  EXPECT_EQ(memory.at(*enacted).weight, 0u);
  EXPECT_EQ(memory.at(*enacted).length, 3u);
  EXPECT_DOUBLE_EQ(memory.at(*enacted).valence, 10 - 0.3 - 1);
  EXPECT_EQ(memory.learned_count(), learned);  // recorded, not learned
}

TEST(RebuildTest, AbortInThePreIsWhatThePreBecame) {
  Memory memory(Valences{});
  const InteractionId pair = memory.Reinforce(kStepOk, kStepOk);
  const InteractionId intended = memory.Reinforce(pair, kLeft);
  absl::StatusOr<InteractionId> enacted = RebuildEnacted(
      memory, intended, std::vector<InteractionId>{kStepOk, kStepFail});
  ASSERT_TRUE(enacted.ok()) << enacted.status();
  EXPECT_EQ(memory.Label(*enacted), "<step_ok step_fail>");
  absl::StatusOr<InteractionId> first =
      RebuildEnacted(memory, intended, std::vector<InteractionId>{kStepFail});
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_EQ(*first, kStepFail);
}

TEST(RebuildTest, MalformedStepsAreRejected) {
  Memory memory(Valences{});
  const InteractionId pair = memory.Reinforce(kStepOk, kLeft);
  using Steps = std::vector<InteractionId>;
  for (const Steps& steps : {Steps{}, Steps{kStepOk},  // stops too early
                             Steps{kStepFail, kLeft},  // goes on after a fail
                             Steps{kStepOk, kLeft, kLeft},  // too long
                             Steps{kStepOk, kRight}}) {  // another experiment
    absl::StatusOr<InteractionId> enacted = RebuildEnacted(memory, pair, steps);
    EXPECT_EQ(enacted.status().code(), absl::StatusCode::kInvalidArgument)
        << steps.size();
  }
  EXPECT_FALSE(RebuildEnacted(memory, 999, Steps{kStepOk}).ok());
}

// ------------------------------------------------------- Phase 6: learning

TEST(LearningTest, ExactCompositesAndWeightsAfterAScriptedSequence) {
  Memory memory(Valences{});
  History history;
  auto learn = [&](InteractionId enacted) {
    std::vector<std::string> labels;
    for (InteractionId id : Learn(memory, history, enacted, 4)) {
      labels.push_back(memory.Label(id));
    }
    return labels;
  };
  using Labels = std::vector<std::string>;
  EXPECT_EQ(learn(kStepOk), Labels{});
  EXPECT_EQ(learn(kStepOk), Labels{"<step_ok step_ok>"});
  EXPECT_EQ(learn(kLeft),
            (Labels{"<step_ok turn_left>", "<step_ok <step_ok turn_left>>",
                    "<<step_ok step_ok> turn_left>"}));
  EXPECT_EQ(learn(kStepOk),
            (Labels{"<turn_left step_ok>", "<step_ok <turn_left step_ok>>",
                    "<<step_ok turn_left> step_ok>"}));
  EXPECT_EQ(learn(kStepOk),
            (Labels{"<step_ok step_ok>", "<turn_left <step_ok step_ok>>",
                    "<<turn_left step_ok> step_ok>"}));
  // Enacted composites are learned from too, up to depth 4.
  const InteractionId two_steps = *memory.Find(kStepOk, kStepOk);
  EXPECT_EQ(learn(two_steps),
            (Labels{"<step_ok <step_ok step_ok>>",
                    "<step_ok <step_ok <step_ok step_ok>>>",
                    "<<step_ok step_ok> <step_ok step_ok>>"}));
  const InteractionId step_left = *memory.Find(kStepOk, kLeft);
  // ⟨e_{t-2}, ·⟩ and ⟨⟨e_{t-2}, e_{t-1}⟩, ·⟩ would be 5 steps long.
  EXPECT_EQ(learn(step_left),
            Labels{"<<step_ok step_ok> <step_ok turn_left>>"});
  const InteractionId three = *memory.Find(kLeft, two_steps);
  EXPECT_EQ(learn(three), Labels{});  // ⟨step_left, three⟩ is 5 steps
  EXPECT_EQ(history.super, kNoInteraction);

  const std::map<std::string, uint32_t> expected = {
      {"<step_ok step_ok>", 2},
      {"<step_ok turn_left>", 1},
      {"<step_ok <step_ok turn_left>>", 1},
      {"<<step_ok step_ok> turn_left>", 1},
      {"<turn_left step_ok>", 1},
      {"<step_ok <turn_left step_ok>>", 1},
      {"<<step_ok turn_left> step_ok>", 1},
      {"<turn_left <step_ok step_ok>>", 1},
      {"<<turn_left step_ok> step_ok>", 1},
      {"<step_ok <step_ok step_ok>>", 1},
      {"<step_ok <step_ok <step_ok step_ok>>>", 1},
      {"<<step_ok step_ok> <step_ok step_ok>>", 1},
      {"<<step_ok step_ok> <step_ok turn_left>>", 1},
  };
  EXPECT_EQ(Learned(memory), expected);
  EXPECT_EQ(memory.learned_count(), expected.size());
}

TEST(LearningTest, DepthTwoLearnsOnlyPairsOfPrimitives) {
  Memory memory(Valences{});
  History history;
  for (InteractionId e : {kStepOk, kStepOk, kLeft, kStepOk, kStepOk}) {
    Learn(memory, history, e, 2);
  }
  const std::map<std::string, uint32_t> expected = {{"<step_ok step_ok>", 2},
                                                    {"<step_ok turn_left>", 1},
                                                    {"<turn_left step_ok>", 1}};
  EXPECT_EQ(Learned(memory), expected);
}

// ------------------------------------------------------------------- Agent

TEST(AgentTest, CreateRejectsBadOptions) {
  for (const Options& options :
       {Options{.depth = 0}, Options{.depth = -3},
        Options{.depth = 1, .depth_counts = DepthCounts::kLearnedSteps},
        Options{.depth = 1025}, Options{.alpha = -0.1}, Options{.alpha = 1.5},
        Options{.alpha = std::nan("")},
        Options{.valences = {.step_ok = INFINITY}},
        Options{.valences = {.turn_right = std::nan("")}}}) {
    absl::StatusOr<Agent> agent = Agent::Create(options);
    EXPECT_EQ(agent.status().code(), absl::StatusCode::kInvalidArgument);
  }
  absl::StatusOr<Agent> agent =
      Agent::Create({.depth = 1, .depth_counts = DepthCounts::kLearnedSteps});
  EXPECT_EQ(Message(agent.status()),
            "depth must be at least 2 when it counts learned steps (with 1 "
            "nothing can be learned), got 1");
  EXPECT_EQ(Message(Agent::Create({.depth = 0}).status()),
            "depth must be at least 1 (intended steps), got 0");
  EXPECT_TRUE(Agent::Create({.depth = 1}).ok());
  EXPECT_TRUE(Agent::Create({.depth = 2, .alpha = 1.0}).ok());
}

TEST(AgentTest, ResultWithoutPendingExperimentIsRefused) {
  Agent agent = MakeAgent({});
  absl::StatusOr<StepRecord> early = agent.OnResult(true);
  EXPECT_EQ(early.status().code(), absl::StatusCode::kFailedPrecondition);
  agent.NextExperiment();
  EXPECT_TRUE(agent.OnResult(true).ok());
  EXPECT_EQ(agent.OnResult(true).status().code(),
            absl::StatusCode::kFailedPrecondition);
}

TEST(AgentTest, AskingTwiceGivesTheSameExperimentAndDrawsNothing) {
  Agent agent = MakeAgent({.seed = 4});
  const Experiment first = agent.NextExperiment();
  const world::Rng rng = agent.rng();
  for (int i = 0; i < 5; ++i) EXPECT_EQ(agent.NextExperiment(), first);
  EXPECT_TRUE(agent.rng() == rng);
  EXPECT_EQ(agent.stats().decisions, 1u);
}

TEST(AgentTest, ContextAfterEachCycleIsWhatWasEnacted) {
  Agent agent = MakeAgent({.depth = 4, .seed = 11});
  Corridor corridor(5);
  InteractionId previous = kNoInteraction;
  int composites_enacted = 0;
  for (int i = 0; i < 1500; ++i) {
    const StepRecord r = Tick(agent, corridor.Enact(agent.NextExperiment()));
    if (!r.cycle_ended) continue;
    const Memory& m = agent.memory();
    std::vector<InteractionId> expected = {r.enacted};
    if (!m.at(r.enacted).primitive()) {
      ++composites_enacted;
      expected.push_back(m.at(r.enacted).post);
    }
    if (previous != kNoInteraction &&
        m.at(previous).length + m.at(r.enacted).length <= 4) {
      expected.push_back(*m.Find(previous, r.enacted));
    }
    ASSERT_EQ(agent.Context(), expected) << "step " << r.step;
    previous = r.enacted;
  }
  EXPECT_GT(composites_enacted, 20);
}

TEST(AgentTest, DecisionUsesTheProposalsItExposes) {
  Agent agent = MakeAgent({.seed = 21});
  Corridor corridor(6);
  RunIn(agent, corridor, 300);
  while (agent.in_cycle()) Tick(agent, corridor.Enact(agent.NextExperiment()));
  const std::vector<InteractionId> activated = agent.Activated();
  const std::vector<Proposal> proposals = agent.Proposals();
  EXPECT_EQ(
      proposals.size(),
      Propose(agent.memory(), activated, agent.options().proclivity).size());
  world::Rng rng = agent.rng();
  rng.Next();  // the α draw
  const InteractionId expected = SelectIntention(proposals, rng);
  agent.NextExperiment();
  EXPECT_EQ(agent.intention(), expected);
  ASSERT_TRUE(agent.OnResult(true).ok());
  EXPECT_EQ(agent.last_step()->activated, activated.size());
  EXPECT_EQ(agent.last_step()->proposals, proposals.size());
}

TEST(AgentTest, CompositeIntentionIsAbortedAtTheFirstUnexpectedStep) {
  // The agent lives in a corridor until it intends a sequence of three or
  // more steps whose second is a step; that step then fails, whatever the
  // corridor says, and the rest of the sequence must not be tried.
  Agent agent = MakeAgent({.depth = 4, .seed = 2});
  Corridor corridor(8);
  bool aborted = false;
  for (int i = 0; i < 3000 && !aborted; ++i) {
    const Experiment experiment = agent.NextExperiment();
    const bool starts_cycle =
        agent.last_step() == std::nullopt || agent.last_step()->cycle_ended;
    const InteractionId intention = agent.intention();
    std::vector<InteractionId> plan;
    agent.memory().AppendSteps(intention, &plan);
    const StepRecord first = Tick(agent, corridor.Enact(experiment));
    if (!starts_cycle || first.cycle_ended || plan.size() < 3 ||
        plan[1] != kStepOk) {
      continue;
    }
    ASSERT_TRUE(first.decided);
    ASSERT_EQ(first.position, 0u);
    ASSERT_EQ(first.intention, intention);
    ASSERT_EQ(first.intention_length, plan.size());
    const size_t learned_before = agent.memory().learned_count();

    ASSERT_EQ(agent.NextExperiment(), Experiment::kStep);
    const StepRecord second = Tick(agent, false);
    EXPECT_EQ(second.position, 1u);
    EXPECT_TRUE(second.bump);
    EXPECT_TRUE(second.cycle_ended);  // aborted, even if steps remained
    EXPECT_FALSE(second.intention_succeeded);
    const Memory& m = agent.memory();
    EXPECT_EQ(m.Label(second.enacted), "<" + m.Label(plan[0]) + " step_fail>");
    EXPECT_EQ(m.at(second.enacted).length, 2u);
    const std::vector<InteractionId>& alternates = m.at(intention).alternates;
    EXPECT_NE(std::find(alternates.begin(), alternates.end(), second.enacted),
              alternates.end());
    // Learning took the rebuilt interaction as e_t.
    EXPECT_EQ(agent.history().previous, second.enacted);
    EXPECT_GT(m.learned_count(), learned_before);
    EXPECT_FALSE(agent.in_cycle());
    // The next tick starts a new cycle.
    agent.NextExperiment();
    EXPECT_TRUE(Tick(agent, true).decided);
    aborted = true;
  }
  EXPECT_TRUE(aborted);
}

TEST(AgentTest, DepthBoundsIntentionsAndWhatIsLearned) {
  // Learned steps: composites of up to d, intentions of up to d − 1.
  // Intended steps (the default): intentions of up to d, composites of up
  // to d + 1.
  for (DepthCounts counts :
       {DepthCounts::kLearnedSteps, DepthCounts::kIntendedSteps}) {
    const int shift = counts == DepthCounts::kIntendedSteps ? 1 : 0;
    for (int depth : {2, 3, 4, 5}) {
      SCOPED_TRACE(absl::StrCat(DepthCountsName(counts), " d = ", depth));
      uint32_t longest_learned = 0;
      uint32_t longest_intended = 0;
      for (uint64_t seed = 0; seed < 8; ++seed) {
        Agent agent = MakeAgent({.depth = depth,
                                 .depth_counts = counts,
                                 .proclivity = Proclivity::kWeightTimesValence,
                                 .seed = seed});
        Corridor corridor(6);
        for (const StepRecord& r : RunIn(agent, corridor, 3000)) {
          ASSERT_LE(r.intention_length,
                    static_cast<uint32_t>(depth - 1 + shift));
          longest_intended = std::max(longest_intended, r.intention_length);
        }
        const Memory& m = agent.memory();
        for (InteractionId id = Memory::kPrimitiveCount; id < m.size(); ++id) {
          if (m.at(id).weight == 0) continue;
          ASSERT_LE(m.at(id).length, static_cast<uint32_t>(depth + shift));
          longest_learned = std::max(longest_learned, m.at(id).length);
        }
      }
      // The bounds are reached, so they are the ones that bind.
      EXPECT_EQ(longest_learned, static_cast<uint32_t>(depth + shift));
      EXPECT_EQ(longest_intended, static_cast<uint32_t>(depth - 1 + shift));
    }
  }
}

TEST(AgentTest, DepthOneCountingIntendedStepsLearnsPairsAndIntendsPrimitives) {
  Agent agent = MakeAgent({.depth = 1, .seed = 3});
  Corridor corridor(6);
  for (const StepRecord& r : RunIn(agent, corridor, 500)) {
    ASSERT_EQ(r.intention_length, 1u);
  }
  EXPECT_GT(agent.memory().learned_count(), 0u);
  for (InteractionId id = Memory::kPrimitiveCount; id < agent.memory().size();
       ++id) {
    EXPECT_LE(agent.memory().at(id).length, 2u);
  }
}

TEST(AgentTest, AlphaOnePicksUniformlyRandomPrimitives) {
  Agent agent = MakeAgent({.alpha = 1.0, .seed = 8});
  Corridor corridor(6);
  constexpr int kSteps = 30000;
  std::array<int, 3> counts{};
  for (const StepRecord& r : RunIn(agent, corridor, kSteps)) {
    ASSERT_TRUE(r.decided && r.random && r.cycle_ended);
    ASSERT_EQ(r.intention_length, 1u);
    ++counts[static_cast<int>(r.experiment)];
  }
  // 1/3 ± 5 standard deviations (σ = √(2/9 / 30000) ≈ 0.0027).
  for (int count : counts) {
    EXPECT_NEAR(count / static_cast<double>(kSteps), 1.0 / 3.0, 0.0136);
  }
  EXPECT_EQ(agent.stats().random_decisions, static_cast<uint64_t>(kSteps));
  EXPECT_GT(agent.memory().learned_count(), 0u);  // it still learns
}

TEST(AgentTest, SameSeedAndResultsGiveTheSameExperiments) {
  auto experiments = [](uint64_t seed) {
    Agent agent = MakeAgent({.depth = 5, .alpha = 0.0, .seed = seed});
    Corridor corridor(7);
    std::vector<Experiment> out;
    for (const StepRecord& r : RunIn(agent, corridor, 2000)) {
      out.push_back(r.experiment);
    }
    return out;
  };
  EXPECT_EQ(experiments(42), experiments(42));
  EXPECT_NE(experiments(42), experiments(43));
}

TEST(AgentTest, CopyForksTheAgent) {
  Agent agent = MakeAgent({.alpha = 0.2, .seed = 5});
  Corridor corridor(6);
  RunIn(agent, corridor, 500);
  Agent fork = agent;
  Corridor fork_corridor = corridor;
  for (int i = 0; i < 500; ++i) {
    const Experiment e = agent.NextExperiment();
    ASSERT_EQ(fork.NextExperiment(), e);
    const bool success = corridor.Enact(e);
    ASSERT_EQ(fork_corridor.Enact(e), success);
    Tick(agent, success);
    Tick(fork, success);
  }
  EXPECT_EQ(Learned(agent.memory()), Learned(fork.memory()));
}

TEST(AgentTest, StatsAddUpTheRecords) {
  Agent agent = MakeAgent({.depth = 4, .alpha = 0.1, .seed = 13});
  Corridor corridor(6);
  const std::vector<StepRecord> records = RunIn(agent, corridor, 3000);
  Stats sum;
  for (const StepRecord& r : records) {
    ++sum.steps;
    sum.negatives += r.negative;
    sum.bumps += r.bump;
    sum.valence += r.valence;
    sum.decisions += r.decided;
    sum.random_decisions += r.random;
    sum.cycles += r.cycle_ended;
    sum.intentions_succeeded += r.intention_succeeded;
    EXPECT_EQ(r.negative, r.valence < 0);
    EXPECT_EQ(r.bump, r.experiment == Experiment::kStep && !r.success);
  }
  const Stats& stats = agent.stats();
  EXPECT_EQ(stats.steps, sum.steps);
  EXPECT_EQ(stats.negatives, sum.negatives);
  EXPECT_EQ(stats.bumps, sum.bumps);
  EXPECT_DOUBLE_EQ(stats.valence, sum.valence);
  EXPECT_EQ(stats.decisions, sum.decisions);
  EXPECT_EQ(stats.random_decisions, sum.random_decisions);
  EXPECT_EQ(stats.cycles, sum.cycles);
  EXPECT_EQ(stats.intentions_succeeded, sum.intentions_succeeded);
  EXPECT_GT(stats.random_decisions, 0u);
  EXPECT_GT(stats.success_rate(), 0.0);
  EXPECT_LT(stats.success_rate(), 1.0);
  EXPECT_DOUBLE_EQ(stats.success_rate(),
                   static_cast<double>(sum.intentions_succeeded) / sum.cycles);
  EXPECT_EQ(records.back().memory_size, agent.memory().learned_count());
  EXPECT_EQ(*agent.last_step(), records.back());
}

// The paper's §5.A measure: negative-valence enactions per window of 100
// ticks over 1000 ticks, averaged over runs, for Georgeon's agent (weight ×
// valence, d counting learned steps), whose figures these are. The EL agent
// must end below where it started, and well below the same agent with α = 1
// (random primitives: it learns, but never acts on what it learned), which
// stays where it starts. Measured while writing this test over 40 sets of 30
// seeds: last/first 0.60-0.72 for d = 2 and 0.70-0.94 for d = 4; random
// ≈ 73 per window.
TEST(BehaviourTest, NegativeValenceCountFallsInACorridor) {
  constexpr int kSeeds = 30;
  constexpr int kWindow = 100;
  constexpr int kSteps = 1000;
  auto windows = [&](int depth, double alpha) {
    std::array<double, kSteps / kWindow> mean{};
    for (uint64_t seed = 0; seed < kSeeds; ++seed) {
      Agent agent = MakeAgent({.depth = depth,
                               .depth_counts = DepthCounts::kLearnedSteps,
                               .proclivity = Proclivity::kWeightTimesValence,
                               .alpha = alpha,
                               .seed = 1000 + seed});
      Corridor corridor(8);
      const std::vector<StepRecord> records = RunIn(agent, corridor, kSteps);
      for (int i = 0; i < kSteps; ++i) {
        mean[i / kWindow] += records[i].negative / static_cast<double>(kSeeds);
      }
    }
    return mean;
  };
  const auto random = windows(4, 1.0);
  for (int depth : {2, 4}) {
    const auto learning = windows(depth, 0.0);
    std::string table;
    for (size_t w = 0; w < learning.size(); ++w) {
      table += " " + std::to_string(static_cast<int>(learning[w] + 0.5));
    }
    SCOPED_TRACE("d = " + std::to_string(depth) +
                 ", negatives per window:" + table);
    EXPECT_LT(learning.back(), learning.front());
    EXPECT_LT(learning.back(), 0.7 * random.back());
    if (depth == 2) {
      EXPECT_LT(learning.back(), 0.8 * learning.front());
    }
  }
}

}  // namespace
}  // namespace umwelt::el
