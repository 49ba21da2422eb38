// The world core: bodies in a maze, food, and the rules of a tick.
//
// Pure: no sockets, files, clocks or threads. A World is owned by one
// session (or a test, the replay verifier, an in-process driver) and is not
// thread-safe; callers serialise access. Clone() gives an independent copy.
//
// Ticks (see proto/umwelt/v1/world.proto): S_0 is the state after Create()
// (initial food placed) and the AddAgent() calls; Step() resolves the open
// tick t and moves the world to S_{t+1}.
#ifndef UMWELT_WORLD_WORLD_H_
#define UMWELT_WORLD_WORLD_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/container/inlined_vector.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "world/maze.h"
#include "world/rng.h"

namespace umwelt::world {

enum class Experiment : uint8_t { kStep = 0, kTurnLeft = 1, kTurnRight = 2 };
inline constexpr int kExperimentCount = 3;
// "step", "turn_left", "turn_right".
const char* ExperimentName(Experiment e);

struct FoodSchedule {
  uint32_t initial = 18;  // placed in S_0, besides the maze's 'f' cells
  uint32_t batch = 20;    // added at the end of tick t when (t+1) % period == 0
  uint32_t period = 200;  // ≥ 1
};

// The scoped body's rewards (the paper's RLfunc).
struct RewardTable {
  double food = 5.0;       // a step into a food cell
  double free = 0.04;      // a step into an empty cell
  double obstacle = -9.0;  // a failed step
  double turn = 0.04;      // a turn (the body stays on its empty cell)
};

struct WorldConfig {
  std::shared_ptr<const Maze> maze;  // required
  uint64_t seed = 0;
  FoodSchedule food;
  uint64_t tick_limit = 1000;  // ≥ 1
  RewardTable rewards;
};

struct Outcome;

struct Score {
  uint64_t food = 0;
  uint64_t bumps = 0;
  uint64_t steps = 0;
  uint64_t idles = 0;
  double reward = 0.0;
  // Counts one tick's outcome of an active body. This is how the world
  // keeps score, so a score after any tick is the one before plus Add.
  void Add(const Outcome& outcome);
  friend bool operator==(const Score&, const Score&) = default;
};

struct Body {
  Cell cell;
  Heading heading = Heading::kEast;
  bool active = true;  // false once removed
  Score score;
  friend bool operator==(const Body&, const Body&) = default;
};

// What happened to one agent at one tick.
struct Outcome {
  bool idle = true;  // no intent: nothing was tried
  Experiment experiment = Experiment::kStep;
  bool success = false;
  bool ate_food = false;
  double reward = 0.0;  // from the reward table (0 when idle)
  Cell cell;            // after the tick
  Heading heading = Heading::kEast;
  uint32_t order = 0;  // place in this tick's resolution order
};

// The resolution of tick `tick`: S_tick -> S_{tick+1}.
struct TickReport {
  uint64_t tick = 0;
  // By agent index. Inactive agents: idle, order 0, their last cell and
  // heading, and not counted in score.idles.
  absl::InlinedVector<Outcome, 2> outcomes;
  std::vector<Cell> food_eaten;  // in resolution order
  std::vector<Cell> food_added;  // in placement order
  uint64_t state_hash = 0;       // of S_{tick+1} (0 when not asked for)
  bool ended = false;            // tick + 1 == tick_limit
};

// The cells a scoped body perceives.
enum class CellKind : uint8_t { kFree = 0, kWall = 1, kFood = 2, kBody = 3 };
struct PerceivedCell {
  Cell cell;
  CellKind kind = CellKind::kFree;
};
struct Percept {
  double scope = 0;
  Cell cell;
  Heading heading = Heading::kEast;
  std::vector<PerceivedCell> cells;  // row-major, in-grid cells only
};

// A complete state, enough to restore a world exactly (fork, replay).
struct Snapshot {
  uint64_t tick = 0;
  std::vector<Body> bodies;
  std::vector<Cell> food;  // row-major
  Rng::State rng{};
};

class World {
 public:
  // Validates the config (INVALID_ARGUMENT naming the field: no maze,
  // tick_limit 0, period 0, non-finite rewards) and places the maze's 'f'
  // food and `food.initial` random food on free cells other than the start
  // cells (where the bodies will stand): S_0 without bodies.
  static absl::StatusOr<std::unique_ptr<World>> Create(WorldConfig config);
  // A world in the state `snapshot` (tick, bodies, food, RNG); the config's
  // maze must match. INVALID_ARGUMENT when the config is invalid (as for
  // Create) or the snapshot does not fit the maze (an active body or food
  // on a wall or outside, two active bodies on a cell, food listed twice,
  // a heading that is not one, an all-zero RNG state, tick ≥ tick_limit).
  // Inactive bodies keep whatever cell they last held.
  static absl::StatusOr<std::unique_ptr<World>> Restore(
      WorldConfig config, const Snapshot& snapshot);

  std::unique_ptr<World> Clone() const;

  // Places a new body and returns its index (0, 1, …; indices are never
  // reused). It takes the first start cell not held by a body, else the
  // first free cell (reading order) without a body or food. A start cell's
  // food (only an 'f' there, or food left after an earlier body moved on)
  // stays. RESOURCE_EXHAUSTED when no cell is left;
  // FAILED_PRECONDITION after the end.
  absl::StatusOr<int> AddAgent();
  // Removes a body from the maze; its index stays, inactive.
  // INVALID_ARGUMENT for an unknown or already removed index.
  absl::Status RemoveAgent(int agent);

  // Resolves the open tick. `intents[i]` is agent i's experiment, or
  // nullopt to idle; the span holds one entry per agent ever added
  // (INVALID_ARGUMENT otherwise; intents of inactive agents are ignored).
  // The active agents are ordered by Rng::Shuffle of their indices (in
  // increasing order), and each intent is applied in that order to the
  // state the previous ones left: a step fails into a wall, outside the
  // grid, or a cell a body holds at that moment. Then, if (t+1) % period
  // == 0 and t+1 < tick_limit, a batch of food is placed. FAILED_PRECONDITION
  // after the end (checked first); INVALID_ARGUMENT, with nothing changed,
  // for an active agent's intent that is not an Experiment value.
  // A successful step moves the body (steps + 1) and eats the food of the
  // cell it enters (food + 1, reward food; otherwise reward free); a failed
  // one bumps (bumps + 1, reward obstacle); a turn always succeeds (reward
  // turn); an idle active agent counts an idle and gets reward 0. Each
  // outcome's reward is added to the body's score.reward.
  //
  // `hash`: compute report.state_hash (StateHash of S_{tick+1}); false
  // leaves it 0, for callers that will not publish this tick.
  absl::StatusOr<TickReport> Step(
      absl::Span<const std::optional<Experiment>> intents, bool hash = true);

  // What agent `agent` perceives within Euclidean distance `scope`: every
  // in-grid cell with dx² + dy² ≤ scope² (its own cell included), row-major;
  // a body on a food cell shows as BODY, and the perceiving body's own cell
  // as FREE. A negative or NaN scope, an unknown index or a removed body
  // perceives no cells (`cell` and `heading` are then the body's last ones,
  // or the defaults for an unknown index).
  Percept Perceive(int agent, double scope) const;

  // The canonical 64-bit hash of the current state: FNV-1a 64 over, in
  // little-endian order, the maze fingerprint (u64), tick (u64), number of
  // bodies (u64), then per body: active (u8), x (i32), y (i32), heading
  // (u8), food, bumps, steps, idles (u64 each), reward (the IEEE-754 bits
  // as u64); then the number of food cells (u64) and each food index (i64,
  // row-major, ascending); then the four RNG words (u64).
  uint64_t StateHash() const;

  Snapshot TakeSnapshot() const;

  const WorldConfig& config() const { return config_; }
  const Maze& maze() const { return *config_.maze; }
  uint64_t tick() const { return tick_; }
  // Food units placed so far: the maze's 'f' cells, the initial units and
  // every batch, since Create; for a restored world, since the snapshot,
  // whose food counts as placed. A batch places fewer units than the
  // schedule asks when fewer cells are free of food and bodies. Not part
  // of the state (nor of its hash).
  uint64_t food_placed() const { return food_placed_; }
  bool ended() const { return tick_ >= config_.tick_limit; }
  const std::vector<Body>& bodies() const { return bodies_; }
  bool HasFood(Cell c) const;
  // Food cells, row-major.
  std::vector<Cell> Food() const;
  // The body on `c`, or -1.
  int BodyAt(Cell c) const;
  const Rng& rng() const { return rng_; }

 private:
  explicit World(WorldConfig config);

  // The phases of Step, in the order of the rules.

  // Checks the active agents' intents and shuffles the active agents into
  // order_, the order the tick resolves them in; INVALID_ARGUMENT for an
  // intent that is not an Experiment value (nothing else changed).
  absl::Status OrderActiveAgents(
      absl::Span<const std::optional<Experiment>> intents);
  // Applies each active agent's intent in order_, each to the state the
  // previous ones left; an idle agent counts an idle.
  void ApplyIntentsInOrder(absl::Span<const std::optional<Experiment>> intents,
                           TickReport* report);
  // One agent's step or turn, its outcome and reward.
  void ApplyExperiment(int32_t agent, Experiment experiment, Outcome* outcome,
                       TickReport* report);
  // A step: into the cell ahead if it is free of walls and bodies (then
  // EatOnArrival), otherwise a bump.
  void StepAhead(int32_t agent, Outcome* outcome, TickReport* report);
  // A body that has just stepped into its cell eats the food there (reward
  // food), or finds it empty (reward free).
  void EatOnArrival(Body* body, Outcome* outcome, TickReport* report);
  // Every body's cell and heading after the tick, into its outcome.
  void RecordPlaces(TickReport* report) const;
  // The food schedule: a batch at the end of tick `next` - 1 when `next` %
  // period == 0 and `next` < tick_limit.
  void PlaceScheduledFood(uint64_t next, TickReport* report);
  // Places up to `n` food units on cells chosen uniformly among free cells
  // without food or body: the candidates in reading order, then a partial
  // Fisher–Yates (for k = 0 … n-1: swap candidate k with candidate
  // k + Uniform(count - k)) and the first n are placed, in that order.
  std::vector<Cell> PlaceFood(uint32_t n);
  bool FoodAt(int64_t index) const {
    return (food_[static_cast<size_t>(index) >> 6] >> (index & 63)) & 1;
  }
  void AddFood(int64_t index);
  void RemoveFood(int64_t index);

  WorldConfig config_;
  uint64_t tick_ = 0;
  std::vector<Body> bodies_;
  // Row-major bitset: cell i has food when bit i % 64 of word i / 64 is
  // set. The state hash walks the set bits, so it costs what the food is.
  // The invariants after a tick (UMWELT_DCHECK): food_count_ counts
  // food_, and each active body stands on a free cell that names it.
  bool BodiesStandApart() const;

  std::vector<uint64_t> food_;
  int64_t food_count_ = 0;         // set bits in food_
  uint64_t food_placed_ = 0;       // AddFood calls that added a unit
  std::vector<int32_t> occupant_;  // row-major, body index or -1
  std::vector<int32_t> order_;     // Step's scratch: the resolution order
  Rng rng_;
};

}  // namespace umwelt::world

#endif  // UMWELT_WORLD_WORLD_H_
