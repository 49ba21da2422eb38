// The enactive learning (EL) agent: Georgeon's enactive architecture as used
// in Hadfi, "Investigating Enactive Learning for Autonomous Intelligent
// Agents" (§3.B; docs/paper.md), with no gRPC and no I/O. The server gives one
// result per experiment per tick; the agent turns results into interactions,
// learns sequences of them, and intends whole sequences that it then enacts one
// primitive step per tick.
//
// The paper's seven phases, and where each is implemented
// --------------------------------------------------------
//   1 Preparation   BuildContext(memory, history): the context C_t. A fresh
//                   History gives C_0 = ∅; memory starts with the primitives
//                   only (J_0 = I).
//   2 Activation    Activate(memory, context): A_t, the learned composites
//                   whose pre is in C_t (read from the index by pre).
//   3 Proposition   Propose(memory, activated, proclivity): P_t, each post
//                   proposed with weight × valence, summed per interaction;
//                   a 0 proposal for every primitive experiment; expected
//                   failures (alternates) counted against their intention;
//                   the proclivity r × P (or Georgeon's weighted sum).
//   4 Selection     SelectIntention(proposals, rng): the best proposal, ties
//                   broken by the agent's Rng; Agent::NextExperiment makes
//                   the α choice of a random primitive before it.
//   5 Enaction      Agent::NextExperiment / Agent::OnResult: one primitive
//                   step per tick, aborted at the first unexpected result;
//                   RebuildEnacted gives e_t from what happened, and the
//                   intention gets e_t as an alternate.
//   6 Learning      Learn(memory, history, e_t, limit): L_t, reinforcing or
//                   creating ⟨e_{t-1}, e_t⟩, ⟨e_{t-2}, ⟨e_{t-1}, e_t⟩⟩ and
//                   ⟨⟨e_{t-2}, e_{t-1}⟩, e_t⟩ (at most d + 1 steps long, or d:
//                   see DepthCounts).
//   7 Construction  Learn then moves History on (e_t, e_{t-1} and the new
//                   super-interaction ⟨e_{t-1}, e_t⟩), from which the next
//                   BuildContext makes C_{t+1} = {e_t, post(e_t), ⟨e_{t-1},
//                   e_t⟩}.
//
// Each phase is a free function over a Memory so that it can be tested on a
// memory built by hand; Agent strings them together. A decision cycle t
// (phases 1-7) spans as many ticks as its intention has primitive steps.
//
// Example: driving an agent (the harness does this against a server)
//
//   absl::StatusOr<el::Agent> agent = el::Agent::Create({.seed = 7});
//   if (!agent.ok()) return agent.status();
//   for (int tick = 0; tick < 1000; ++tick) {
//     world::Experiment e = agent->NextExperiment();
//     bool success = …;  // the server's result for e at this tick
//     absl::StatusOr<el::StepRecord> step = agent->OnResult(success);
//     if (!step.ok()) return step.status();
//     …  // step->negative, step->bump, step->memory_size, …
//   }
//
// Determinism: the agent's only randomness is its world::Rng, seeded with
// Options::seed; the same options and the same results give the same
// experiments, on every platform.
#ifndef UMWELT_AGENTS_EL_AGENT_H_
#define UMWELT_AGENTS_EL_AGENT_H_

#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "agents/el/memory.h"
#include "agents/el/valences.h"
#include "world/rng.h"
#include "world/world.h"

namespace umwelt::el {

// How selection values a proposed interaction (phase 4). The paper defines
// proclivity(i) = r(i) × P(i), "based on its probability of occurrence";
// Georgeon's implementations compare weighted sums instead.
enum class Proclivity : uint8_t {
  // The paper's r × P, read per intention: the valence the agent expects
  // from intending i, Σ_o r(o) P(o | i) over i itself and each interaction
  // i was enacted as instead (its alternates), with P(o | i) the activated
  // weight that predicts o over the activated weight that predicts i or any
  // of its alternates. An intention nothing predicts is worth 0.
  kExpectedValence = 0,
  // Georgeon's weight × valence: Σ weight(a) × r(post(a)) over the
  // activated a proposing i, plus the same sum for its alternates.
  kWeightTimesValence = 1,
};

// How the expected valence (Proclivity::kExpectedValence) estimates P(o | i)
// from the activated weights; Georgeon's weighted sum has no P.
enum class Probability : uint8_t {
  // The share of the activated weight predicting o among that predicting i
  // or any of its alternates: the relative frequency of what the agent has
  // lived in this context. After three bumps and no successful step, a step
  // is worth the bump's valence for good. An intention nothing predicts is
  // worth 0.
  kShare = 0,
  // Laplace's rule of succession: the same counts with one imagined
  // enaction of i as intended and one of i's first step with the other
  // result, P(i) = (w_i + 1) / (W + 2); a few experiences move the estimate
  // without fixing it at 0 or 1.
  kLaplace = 1,
};

// What the paper's d bounds ("the length of the allowable sequences of
// interactions").
enum class DepthCounts : uint8_t {
  // d bounds the intentions: the agent intends sequences of up to d
  // primitive steps, so it learns composites of up to d + 1 (a one-step
  // context followed by a d-step intention). The paper's own example of a
  // three-step intention moves the body 3 cells: d = 3 there.
  kIntendedSteps = 0,
  // d bounds the learned composites: up to d steps, so intentions (posts
  // of learned composites) are up to d − 1 steps and d = 2 intends single
  // primitives only.
  kLearnedSteps = 1,
};

// "expected-valence", "weight-times-valence"; "share", "laplace";
// "intended-steps", "learned-steps": the names of the options in flags and
// files.
const char* ProclivityName(Proclivity proclivity);
const char* ProbabilityName(Probability probability);
const char* DepthCountsName(DepthCounts counts);
// INVALID_ARGUMENT naming the accepted values.
absl::StatusOr<Proclivity> ParseProclivity(std::string_view name);
absl::StatusOr<Probability> ParseProbability(std::string_view name);
absl::StatusOr<DepthCounts> ParseDepthCounts(std::string_view name);

struct Options {
  // The paper's d: how long the agent's sequences may be, as `depth_counts`
  // says. Minimum 1 when it counts intended steps, 2 when it counts learned
  // steps (with 1 nothing could be learned). Default 4: the paper's sweep
  // runs d = 2 … 20, and its example intends three steps.
  int depth = 4;
  DepthCounts depth_counts = DepthCounts::kIntendedSteps;
  Proclivity proclivity = Proclivity::kExpectedValence;
  Probability probability = Probability::kShare;
  // The probability, at each decision, of intending a uniformly random
  // primitive experiment instead of the best proposal; in [0, 1].
  double alpha = 0.0;
  // Seeds the agent's world::Rng (tie breaks and α draws).
  uint64_t seed = 0;
  Valences valences;

  // The longest composite Learn may create: depth + 1 for intended steps,
  // depth for learned steps.
  int LearnedLimit() const {
    return depth_counts == DepthCounts::kIntendedSteps ? depth + 1 : depth;
  }
};

// The recent past the context is built from (phase 7 writes it, phase 1
// reads it). kNoInteraction where there is none yet.
struct History {
  InteractionId previous = kNoInteraction;     // e_{t-1}
  InteractionId penultimate = kNoInteraction;  // e_{t-2}
  // ⟨e_{t-2}, e_{t-1}⟩ as learned at the end of cycle t-1; none when it was
  // longer than d (and so not learned) or there was no e_{t-2}.
  InteractionId super = kNoInteraction;
};

// Phase 1/7. The context C_t, in this order and without repeats:
//   e_{t-1}                     the last enacted interaction;
//   post(e_{t-1})               when e_{t-1} is composite;
//   ⟨e_{t-2}, e_{t-1}⟩          the last super-interaction, when it exists.
// This is how Georgeon's implementations read the paper's
// C_{t+1} ← Lη_t ∪ {e_t} ∪ {post(e_t)}: of L_t, the super-interaction
// ⟨e_{t-1}, e_t⟩ enters the next context, the other two learned composites
// do not; and it enters as soon as it is learned (no weight threshold η).
std::vector<InteractionId> BuildContext(const Memory& memory,
                                        const History& history);

// Phase 2. A_t: the learned composites whose pre is in `context`, context
// element by element, each in the order it was first learned. Costs
// O(|context| + |A_t|).
std::vector<InteractionId> Activate(const Memory& memory,
                                    absl::Span<const InteractionId> context);

// One entry of P_t: an interaction proposed for enaction.
struct Proposal {
  InteractionId intention = kNoInteraction;
  // Σ weight(a) × valence(intention) over the activated a with post(a) =
  // intention; 0 for a primitive that only the default proposal proposes.
  double proposed = 0.0;
  // Σ weight(a) over the same a: how strongly the context predicts the
  // intention itself.
  double weight = 0.0;
  // The expected failures: Σ weight(a) × valence(alt) over every alternate
  // alt of the intention and every activated a with post(a) = alt. When the
  // context also predicts what the intention turned into before, that
  // prediction counts against (or, for a pleasant alternate, for) it.
  double expected_failure = 0.0;
  // Σ weight(a) over the activated a predicting an alternate.
  double alternate_weight = 0.0;
  // What selection compares. kWeightTimesValence: proposed +
  // expected_failure. kExpectedValence: that sum over weight +
  // alternate_weight, the expected valence (with kShare 0 when both are 0;
  // with kLaplace the imagined success and failure added to both sides).
  double proclivity = 0.0;
};

// Phase 3. P_t from A_t: first a 0 proposal for each primitive experiment,
// intending its success (step_ok, turn_left, turn_right, in that order),
// so that untried experiments can be chosen; then every post of an
// activated composite, in activation order, with the proposals for one
// interaction summed into one entry; then the expected failures, and each
// proclivity as `proclivity` (and, for the expected valence,
// `probability`) says. Costs O(|A_t| + Σ |alternates| over P_t).
std::vector<Proposal> Propose(const Memory& memory,
                              absl::Span<const InteractionId> activated,
                              Proclivity proclivity,
                              Probability probability = Probability::kShare);

// Phase 4 (without α). The intention of the proposal with the greatest
// proclivity; among equal ones, the k-th in `proposals` order with k =
// rng.Uniform(count) (no draw when there is one). `proposals` must not be
// empty (Propose never returns an empty list).
InteractionId SelectIntention(absl::Span<const Proposal> proposals,
                              world::Rng& rng);

// Phase 5. The interaction really enacted when `intended` was intended and
// its primitive steps were enacted as `steps`: every step but the last as
// intended, and the last either unexpected (the intention was aborted there)
// or the intention's last step (it was completed). Rebuilt along the
// intention's structure, as Georgeon does: a primitive is its step; for
// ⟨pre, post⟩, if pre was not enacted as intended, what pre became; else
// ⟨pre, what post became⟩ (recorded in `memory` with weight 0 if new). So an
// abort gives the enacted prefix composed with the unexpected primitive, and
// a completed intention gives itself. INVALID_ARGUMENT when `steps` is not
// such a sequence.
absl::StatusOr<InteractionId> RebuildEnacted(
    Memory& memory, InteractionId intended,
    absl::Span<const InteractionId> steps);

// Phases 6 and 7. With e_t = `enacted` and e_{t-1}, e_{t-2}, ⟨e_{t-2},
// e_{t-1}⟩ from `history`, reinforces (or creates with weight 1), in this
// order and each only when its parts exist and it is at most `limit` steps
// long (Options::LearnedLimit()):
//   ⟨e_{t-1}, e_t⟩,  ⟨e_{t-2}, ⟨e_{t-1}, e_t⟩⟩,  ⟨⟨e_{t-2}, e_{t-1}⟩, e_t⟩.
// Then moves `history` on: penultimate = e_{t-1}, previous = e_t, super =
// ⟨e_{t-1}, e_t⟩ if it was learned, else none. Returns L_t in that order.
std::vector<InteractionId> Learn(Memory& memory, History& history,
                                 InteractionId enacted, int limit);

// What happened at one primitive step (one tick).
struct StepRecord {
  uint64_t step = 0;  // 0-based count of results received
  world::Experiment experiment = world::Experiment::kStep;
  bool success = false;
  InteractionId enacted_primitive = kNoInteraction;
  double valence = 0.0;
  bool negative = false;  // valence < 0
  bool bump = false;      // a failed step
  // The intention this step belongs to, its length and this step's place in
  // it (0-based).
  InteractionId intention = kNoInteraction;
  uint32_t intention_length = 0;
  uint32_t position = 0;
  // This step began a decision cycle: the intention was chosen now, at
  // random (α) or from `proposals` entries built from `activated`
  // composites (both 0 for a random choice and on later steps).
  bool decided = false;
  bool random = false;
  uint32_t activated = 0;
  uint32_t proposals = 0;
  // This step ended the cycle (the intention completed or was aborted):
  // `enacted` is e_t, and the intention succeeded iff enacted == intention.
  bool cycle_ended = false;
  InteractionId enacted = kNoInteraction;
  bool intention_succeeded = false;
  // Learned composites after this step.
  uint64_t memory_size = 0;

  friend bool operator==(const StepRecord&, const StepRecord&) = default;
};

// Cumulative counts since Create.
struct Stats {
  uint64_t steps = 0;
  uint64_t negatives = 0;  // steps whose primitive valence was < 0
  uint64_t bumps = 0;
  double valence = 0.0;  // sum over steps
  uint64_t decisions = 0;
  uint64_t random_decisions = 0;
  uint64_t cycles = 0;  // ended decision cycles
  uint64_t intentions_succeeded = 0;
  uint32_t longest_intention = 0;
  // intentions_succeeded / cycles (0 before the first cycle ends).
  double success_rate() const {
    return cycles == 0 ? 0.0
                       : static_cast<double>(intentions_succeeded) /
                             static_cast<double>(cycles);
  }
};

// Agent
// -----
// One EL agent: its memory, recent past, current intention and Rng. Calls
// alternate: NextExperiment() gives the experiment to try at this tick,
// OnResult() takes its result. A value type: copying an agent forks it.
// Not thread-safe: one owner calls it.
class Agent {
 public:
  // INVALID_ARGUMENT for a depth below its minimum (see Options), alpha
  // outside [0, 1] (or NaN), an unknown option value, or a non-finite
  // valence.
  static absl::StatusOr<Agent> Create(const Options& options);

  // The experiment to try now. At the start of a cycle this decides
  // (phases 1-4): with probability alpha a uniformly random primitive
  // experiment, intending its success; otherwise SelectIntention over
  // Propose(Activate(BuildContext())). Then it returns the intention's next
  // primitive step. Calling it again before OnResult returns the same
  // experiment and draws nothing.
  world::Experiment NextExperiment();

  // The result of the experiment NextExperiment() gave (phase 5, and at the
  // end of a cycle phases 6-7). FAILED_PRECONDITION when no experiment is
  // pending.
  absl::StatusOr<StepRecord> OnResult(bool success);

  // The decision the next cycle would make from the present state (phases
  // 1-3), for inspection; they do not draw from the Rng. Meaningful between
  // cycles (!in_cycle()).
  std::vector<InteractionId> Context() const;
  std::vector<InteractionId> Activated() const;
  std::vector<Proposal> Proposals() const;

  // What the agent is enacting, for people and tools (an annotation, a
  // trace); reading it changes nothing.
  struct Enacting {
    InteractionId intention = kNoInteraction;
    uint32_t length = 0;  // the intention's primitive steps
    uint32_t step = 0;    // the pending experiment's place in it, 0-based
    bool random = false;  // the intention was a random pick (α)
    // The proclivity it was selected with; none for a random pick.
    std::optional<double> proclivity;
  };
  // Between NextExperiment and OnResult: the intention the pending
  // experiment belongs to. Otherwise nullopt.
  std::optional<Enacting> enacting() const;

  // True from the decision to the end of its cycle.
  bool in_cycle() const { return intention_ != kNoInteraction; }
  // The current intention, or kNoInteraction between cycles.
  InteractionId intention() const { return intention_; }

  const Options& options() const { return options_; }
  const Memory& memory() const { return memory_; }
  const History& history() const { return history_; }
  const Stats& stats() const { return stats_; }
  // The record of the last OnResult, if any.
  const std::optional<StepRecord>& last_step() const { return last_step_; }
  const world::Rng& rng() const { return rng_; }

 private:
  explicit Agent(const Options& options);
  void Decide();

  Options options_;
  Memory memory_;
  History history_;
  world::Rng rng_;
  Stats stats_;
  std::optional<StepRecord> last_step_;

  // The current cycle.
  InteractionId intention_ = kNoInteraction;
  std::vector<InteractionId> plan_;     // the intention's primitive steps
  std::vector<InteractionId> enacted_;  // the steps enacted so far
  bool pending_ = false;                // NextExperiment awaits OnResult
  bool decided_now_ = false;            // the pending step began the cycle
  bool random_now_ = false;
  // How the current intention was chosen (for enacting()).
  bool random_cycle_ = false;
  std::optional<double> chosen_proclivity_;
  uint32_t activated_now_ = 0;
  uint32_t proposals_now_ = 0;
};

}  // namespace umwelt::el

#endif  // UMWELT_AGENTS_EL_AGENT_H_
