// What depends on the kind of a body (BodySpec.kind) and on nothing else,
// in one place: whether a spec can be made, what the body perceives,
// whether it receives the reward table's rewards, what its Join and its
// Results tell the agent, and how it is named for people. The server, the
// replay verifier, the in-process trials and the clients all ask here.
//
// A new kind of body, or a new sensor of one, is a case in this file, its
// message in proto/umwelt/v1/world.proto and, for a new percept, the world
// (World::Perceive). Pure functions; safe from any thread.
#ifndef UMWELT_WIRE_BODY_KIND_H_
#define UMWELT_WIRE_BODY_KIND_H_

#include <string>

#include "absl/status/status.h"
#include "umwelt/v1/umwelt.pb.h"
#include "world/world.h"

namespace umwelt::wire {

// INVALID_ARGUMENT naming the field for a spec no body can be made of (a
// scope that is not finite or outside (0, 1e6]). An empty spec means an
// enactive body.
absl::Status ValidateBody(const v1::BodySpec& body);
// Whether two specs make the same body, the percept's form aside (an
// agent that takes over a forked session's body must ask for the same).
bool SameBody(const v1::BodySpec& a, const v1::BodySpec& b);

// Whether the body receives the reward table's rewards: its Results, its
// Tick events and its scores carry them (a scoped body). The world sums
// them for every body (BodyState.reward_sum, which the state hash covers);
// an enactive body's score.reward is 0.
bool ReceivesReward(const v1::BodySpec& body);
// Whether the body perceives more than the result of its experiment
// (Result.percept and JoinResponse.percept).
bool HasPercept(const v1::BodySpec& body);
// What body `index` of `world` perceives now, in the form its spec asks
// for. Only for a body that HasPercept.
void Perceive(const world::World& world, int index, const v1::BodySpec& body,
              v1::Percept* out);

// The Result of the body's experiment as `outcome` says it went:
// experiment, success and, as its kind gets them, the percept after the
// tick and the reward. Ids, tick, seq and status are the caller's.
void FillResult(const world::World& world, int index, const v1::BodySpec& body,
                const world::Outcome& outcome, v1::Result* result);
// JoinResponse.body (the spec, the experiments it offers, whether it
// perceives and is rewarded) and JoinResponse.percept, for body `index` of
// `world` as it stands now.
void DescribeBody(const world::World& world, int index,
                  const v1::BodySpec& body, v1::JoinResponse* join);
// Sets `score.reward` as the body receives it (0 when it does not).
void ApplyRewardRule(const v1::BodySpec& body, v1::AgentScore* score);

// The body for people.
enum class BodyText {
  kShort,      // "enactive", "scoped 4"
  kName,       // "enactive body", "scoped body, scope 4"
  kExplained,  // kName and what it perceives and gets
};
std::string BodyName(const v1::BodySpec& body, BodyText form = BodyText::kName);

}  // namespace umwelt::wire

#endif  // UMWELT_WIRE_BODY_KIND_H_
