// The last ticks of a session, held for watchers who join late.
//
// A session holds up to tick_history ticks (4096 by default) for each of
// possibly a thousand sessions, and most are written and never read: every
// byte of a record is memory the process must first fault in. So a tick is
// held as a packed entry, about 40 bytes for one agent against 264 for a
// ResolvedTick, and made back into a ResolvedTick only when a late watcher
// asks:
//
//  - per agent only its outcome and whether it was active. Its score after
//    the tick is the one before plus Score::Add of the outcome (the world's
//    own rule) for an active agent, and is not held; a tick for which that
//    does not give the scores the session reported (an agent joined, say)
//    holds them all;
//  - no state hash: the history keeps the food and the RNG's state after its
//    oldest tick, and each entry the RNG's state when the tick changed it,
//    so that the hash of each tick (World::StateHash of the state after
//    it) is worked out when a late watcher asks, and a session that keeps
//    a history need not hash every tick;
//  - an agent's annotation (Experiment.annotation) is held serialized, in
//    the entry's tail, only for the agents that sent one: a tick without
//    annotations holds no byte for them;
//  - ticks are consecutive, so an entry's tick is its place after the oldest;
//  - entries live in blocks that are reused once the ring is full, so a
//    session that has held tick_history ticks allocates nothing more.
//
// Not thread-safe: its session calls it under the session's lock.
#ifndef UMWELT_SERVER_SERVICE_TICK_HISTORY_H_
#define UMWELT_SERVER_SERVICE_TICK_HISTORY_H_

#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "absl/container/inlined_vector.h"
#include "absl/functional/function_ref.h"
#include "umwelt/v1/umwelt.pb.h"
#include "world/rng.h"
#include "world/world.h"

namespace umwelt::service {

// One resolved tick, as the session fills it and messages are made of it.
struct ResolvedTick {
  world::TickReport report;
  absl::InlinedVector<world::Score, 2> scores;  // by agent index, after
  absl::InlinedVector<bool, 8> active;          // by agent index, at
  v1::EpisodeStatus status = v1::EPISODE_STATUS_RUNNING;
  // Each agent's Experiment.annotation, serialized, by agent index (empty:
  // none); an empty vector when no agent of the tick sent one.
  std::vector<std::string> annotations;
};

// What the history needs of the world after a tick besides its record, to
// work out state hashes.
struct AfterTick {
  uint64_t maze_fingerprint = 0;
  int32_t width = 0, height = 0;  // the maze's
  world::Rng::State rng{};
  // The food cells, row-major; called only when the history starts (over).
  absl::FunctionRef<std::vector<world::Cell>()> food;
};

class TickHistory {
 public:
  // Holds at most `capacity` ticks (0: none).
  explicit TickHistory(size_t capacity) : capacity_(capacity) {}

  // Holds `record`, the tick after the newest one held (any other tick
  // starts the history over), forgetting the oldest once `capacity` are
  // held. Its scores and active flags are by agent index, as many as its
  // outcomes, and its outcomes' cells are in the maze of `after`; its
  // report's state_hash is not used (ForEach works it out).
  void Push(const ResolvedTick& record, const AfterTick& after);

  size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  // Not empty.
  uint64_t oldest_tick() const { return first_tick_; }
  // Calls `f` on each held tick, oldest first, as it was pushed, with the
  // state hash of the state after it. The record is reused between calls.
  void ForEach(absl::FunctionRef<void(const ResolvedTick&)> f) const;

  // Bytes of the blocks allocated (for tests).
  size_t bytes_allocated() const;

 private:
  using Scores = absl::InlinedVector<world::Score, 2>;
  struct Block {
    std::unique_ptr<std::byte[]> data;
    size_t size = 0;   // bytes in data
    size_t begin = 0;  // the oldest entry's offset
    size_t end = 0;    // past the newest entry
  };
  // Room for a new entry of `bytes` bytes, at the end.
  std::byte* Append(size_t bytes);
  // Forgets the oldest entry; base_ and base_rest_ become the state after
  // the next one.
  void PopOldest();
  // What the hash covers besides the bodies: the food cells (a bit per
  // cell of the maze) and the RNG's state.
  struct Rest {
    std::vector<uint64_t> food;
    uint64_t food_count = 0;
    world::Rng::State rng{};
  };
  // The history's first entry, of `tick`: base_ (already its scores) and
  // base_rest_ from `after`.
  void Start(uint64_t tick, const AfterTick& after);
  // Sets (or clears) the food bit of `c`, counting; a cell outside the
  // maze is ignored.
  void SetFood(const world::Cell& c, bool food, Rest& rest) const;
  // World::StateHash of the state after `record`'s tick, whose other parts
  // are `rest`.
  uint64_t StateHash(const ResolvedTick& record, const Rest& rest) const;
  // Moves `scores` and `rest`, the state after the tick before `entry`'s,
  // on to the state after it.
  void Carry(const std::byte* entry, Scores& scores, Rest& rest) const;
  // Reads `entry` into `out` with the state after the tick before it
  // (which becomes the state after it; the oldest entry's is base_ as it
  // is). Returns the entry's size.
  size_t Read(const std::byte* entry, bool oldest, Scores& scores, Rest& rest,
              ResolvedTick* out) const;

  const size_t capacity_;
  std::deque<Block> blocks_;  // oldest first
  Block spare_;               // an emptied block, kept for reuse
  size_t size_ = 0;
  uint64_t first_tick_ = 0;  // of the oldest entry
  Scores base_;              // after the oldest entry's tick
  Rest base_rest_;           // after it too
  Scores newest_;            // after the newest entry's tick
  world::Rng::State newest_rng_{};
  // The maze's, from the AfterTick that started the history.
  uint64_t maze_fingerprint_ = 0;
  int32_t width_ = 0;
  int64_t cells_ = 0;  // width_ * height
};

}  // namespace umwelt::service

#endif  // UMWELT_SERVER_SERVICE_TICK_HISTORY_H_
