// The packed tick history: what it gives back is what was pushed, its
// scores carried by the world's rule or held when the rule does not give
// them, and its state hashes worked out to the world's own, in bounded
// memory.
#include "server/service/tick_history.h"

#include <map>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "gtest/gtest.h"
#include "world/state_hash.h"

namespace umwelt::service {
namespace {

// A record's annotations by agent index, those it has.
std::map<size_t, std::string> NotesOf(const ResolvedTick& r) {
  std::map<size_t, std::string> out;
  for (size_t i = 0; i < r.annotations.size(); ++i) {
    if (!r.annotations[i].empty()) out[i] = r.annotations[i];
  }
  return out;
}

// Every field of two records, with the failing one named.
void ExpectSame(const ResolvedTick& want, const ResolvedTick& got) {
  const auto& w = want.report;
  const auto& g = got.report;
  EXPECT_EQ(g.tick, w.tick);
  EXPECT_EQ(g.state_hash, w.state_hash) << "tick " << w.tick;
  EXPECT_EQ(g.ended, w.ended) << "tick " << w.tick;
  EXPECT_EQ(got.status, want.status) << "tick " << w.tick;
  EXPECT_EQ(g.food_eaten, w.food_eaten) << "tick " << w.tick;
  EXPECT_EQ(g.food_added, w.food_added) << "tick " << w.tick;
  EXPECT_EQ(got.active, want.active) << "tick " << w.tick;
  EXPECT_EQ(got.scores, want.scores) << "tick " << w.tick;
  EXPECT_EQ(NotesOf(got), NotesOf(want)) << "tick " << w.tick;
  ASSERT_EQ(g.outcomes.size(), w.outcomes.size()) << "tick " << w.tick;
  for (size_t i = 0; i < w.outcomes.size(); ++i) {
    const world::Outcome& a = w.outcomes[i];
    const world::Outcome& b = g.outcomes[i];
    EXPECT_TRUE(a.idle == b.idle && a.experiment == b.experiment &&
                a.success == b.success && a.ate_food == b.ate_food &&
                a.reward == b.reward && a.cell == b.cell &&
                a.heading == b.heading && a.order == b.order)
        << "tick " << w.tick << ", agent " << i;
  }
}

// Ticks as a session makes them: agents that join (with a score of their
// own, as a restored body has), leave, idle, bump, step and eat, and now
// and then a score the rule does not give; food eaten and placed, and an
// RNG state that changes now and then. Each record's state_hash is that of
// the state after it, hashed from this model (a set of food cells) rather
// than from the history's.
class Ticks {
 public:
  static constexpr int32_t kSide = 256;
  static constexpr uint64_t kFingerprint = 0x5eedf00d;

  explicit Ticks(uint32_t seed) : rng_(seed) {
    for (int k = 0; k < 40; ++k) food_.insert(Index(Cell()));
  }

  // Pushes `r`, made by the last Next(), with the model's state after it.
  void Push(TickHistory& history, const ResolvedTick& r) const {
    history.Push(r, {.maze_fingerprint = kFingerprint,
                     .width = kSide,
                     .height = kSide,
                     .rng = state_,
                     .food = [this] {
                       std::vector<world::Cell> cells;
                       for (int64_t i : food_) {
                         cells.push_back({static_cast<int32_t>(i % kSide),
                                          static_cast<int32_t>(i / kSide)});
                       }
                       return cells;
                     }});
  }

  ResolvedTick Next() {
    ResolvedTick r;
    r.report.tick = tick_++;
    if (scores_.empty() || Chance(0.02)) {
      scores_.push_back({Below(9), Below(9), Below(9), Below(9), 0.25});
      active_.push_back(true);
    }
    if (Chance(0.01)) active_[Below(active_.size())] = false;
    for (size_t i = 0; i < scores_.size(); ++i) {
      world::Outcome o;
      if (active_[i] && !Chance(0.1)) {
        o.idle = false;
        o.experiment = static_cast<world::Experiment>(Below(3));
        o.success = Chance(0.7);
        o.ate_food = o.success && o.experiment == world::Experiment::kStep &&
                     Chance(0.2);
        o.reward = o.ate_food ? 5.0 : o.success ? 0.04 : -9.0;
      }
      o.cell = Cell();
      o.heading = static_cast<world::Heading>(Below(4));
      o.order = static_cast<uint32_t>(i);
      if (o.ate_food) r.report.food_eaten.push_back(o.cell);
      if (active_[i]) scores_[i].Add(o);
      r.report.outcomes.push_back(o);
    }
    Annotate(r);
    if (Chance(0.03)) scores_[Below(scores_.size())].reward += 1e-9;
    for (uint64_t k = Below(3); k > 0; --k) {
      r.report.food_added.push_back({static_cast<int32_t>(Below(50)), 7});
    }
    for (const world::Cell& c : r.report.food_eaten) food_.erase(Index(c));
    for (const world::Cell& c : r.report.food_added) food_.insert(Index(c));
    if (Chance(0.3)) state_[Below(4)] = rng_();
    r.report.ended = Chance(0.01);
    r.status = r.report.ended ? v1::EPISODE_STATUS_TRUNCATED
                              : v1::EPISODE_STATUS_RUNNING;
    r.scores.assign(scores_.begin(), scores_.end());
    r.active.assign(active_.begin(), active_.end());
    r.report.state_hash = Hash(r);
    return r;
  }

 private:
  bool Chance(double p) { return std::bernoulli_distribution(p)(rng_); }
  uint64_t Below(uint64_t n) { return rng_() % n; }
  world::Cell Cell() {
    return {static_cast<int32_t>(Below(kSide)),
            static_cast<int32_t>(Below(kSide))};
  }
  // Now and then some agents' annotations, of any bytes and length.
  void Annotate(ResolvedTick& r) {
    if (!Chance(0.3)) return;
    r.annotations.resize(r.report.outcomes.size());
    for (std::string& a : r.annotations) {
      if (Chance(0.5)) continue;
      for (uint64_t k = 1 + Below(40); k > 0; --k) {
        a.push_back(static_cast<char>(Below(256)));
      }
    }
  }
  static int64_t Index(const world::Cell& c) {
    return int64_t{c.y} * kSide + c.x;
  }

 public:
  // The hash of the model's state after `r`'s tick.
  uint64_t Hash(const ResolvedTick& r) const {
    world::StateHasher h(kFingerprint, r.report.tick + 1, scores_.size());
    for (size_t i = 0; i < scores_.size(); ++i) {
      world::Body body;
      body.cell = r.report.outcomes[i].cell;
      body.heading = r.report.outcomes[i].heading;
      body.active = active_[i];
      body.score = scores_[i];
      h.AddBody(body);
    }
    h.AddFoodCount(food_.size());
    for (int64_t i : food_) h.AddFood(i);
    return h.Finish(state_);
  }

 private:
  std::mt19937_64 rng_;
  uint64_t tick_ = 100;
  std::vector<world::Score> scores_;
  std::vector<bool> active_;
  std::set<int64_t> food_;  // cell indices
  world::Rng::State state_{1, 2, 3, 4};
};

std::vector<ResolvedTick> Held(const TickHistory& h) {
  std::vector<ResolvedTick> out;
  h.ForEach([&](const ResolvedTick& r) { out.push_back(r); });
  return out;
}

TEST(TickHistoryTest, GivesBackTheLastTicksAsTheyWerePushed) {
  for (size_t capacity : {1, 2, 7, 300}) {
    SCOPED_TRACE(testing::Message() << "capacity " << capacity);
    TickHistory history(capacity);
    Ticks ticks(static_cast<uint32_t>(capacity));
    std::vector<ResolvedTick> pushed;
    for (int t = 0; t < 1500; ++t) {
      pushed.push_back(ticks.Next());
      ticks.Push(history, pushed.back());
      if (t % 97 != 0 && t != 1499) continue;  // a late watcher now and then
      const size_t n = std::min(pushed.size(), capacity);
      ASSERT_EQ(history.size(), n);
      EXPECT_EQ(history.oldest_tick(), pushed[pushed.size() - n].report.tick);
      auto held = Held(history);
      ASSERT_EQ(held.size(), n);
      for (size_t i = 0; i < n; ++i) {
        ExpectSame(pushed[pushed.size() - n + i], held[i]);
      }
    }
  }
}

TEST(TickHistoryTest,
     OneAgentTicksTakeAQuarterOfARecordAndTheRingReusesItsBlocks) {
  TickHistory single(4096);
  ResolvedTick r;
  r.report.outcomes.resize(1);
  r.scores.resize(1);
  r.active = {true};
  const auto no_food = [] { return std::vector<world::Cell>{}; };
  const AfterTick after{.maze_fingerprint = 1,
                        .width = 8,
                        .height = 10,
                        .rng = {5, 6, 7, 8},
                        .food = no_food};
  for (uint64_t t = 0; t < 3 * 4096; ++t) {
    r.report.tick = t;
    r.report.outcomes[0].idle = false;
    r.report.outcomes[0].success = true;
    r.scores[0].Add(r.report.outcomes[0]);
    single.Push(r, after);
    if (t == 4095) {
      EXPECT_LE(single.bytes_allocated(), 4096 * sizeof(ResolvedTick) / 4);
    }
  }
  EXPECT_LE(single.bytes_allocated(), 4096 * sizeof(ResolvedTick) / 4);
  auto held = Held(single);
  ASSERT_EQ(held.size(), 4096u);
  EXPECT_EQ(held.back().scores[0].steps, 3 * 4096u);
  EXPECT_EQ(held.front().scores[0].steps, 2 * 4096u + 1);
}

// One agent's tick takes 40 bytes, annotations or not elsewhere in the
// code: a tick without an annotation holds no byte for it, and one with an
// annotation holds its bytes (padded to 8) and two words.
TEST(TickHistoryTest, AnAnnotationCostsOnlyTheTicksThatCarryIt) {
  auto ticks_in_first_block = [](const std::string& note) {
    TickHistory history(100000);
    ResolvedTick r;
    r.report.outcomes.resize(1);
    r.scores.resize(1);
    r.active = {true};
    if (!note.empty()) r.annotations = {note};
    const auto no_food = [] { return std::vector<world::Cell>{}; };
    const AfterTick after{.maze_fingerprint = 1,
                          .width = 8,
                          .height = 10,
                          .rng = {5, 6, 7, 8},
                          .food = no_food};
    size_t first_block = 0;
    for (uint64_t t = 0; t < 2000; ++t) {
      r.report.tick = t;
      r.scores[0].Add(r.report.outcomes[0]);  // the world's rule: not held
      history.Push(r, after);
      if (first_block == 0) first_block = history.bytes_allocated();
      if (history.bytes_allocated() > first_block) return size_t{t};
    }
    return size_t{0};
  };
  const size_t block = 16 << 10;
  EXPECT_EQ(ticks_in_first_block(""), block / 40);
  EXPECT_EQ(ticks_in_first_block(std::string(30, 'a')),
            block / (40 + 8 + 8 + 32));
}

TEST(TickHistoryTest, NoCapacityHoldsNothing) {
  TickHistory history(0);
  Ticks ticks(3);
  for (int t = 0; t < 10; ++t) ticks.Push(history, ticks.Next());
  EXPECT_TRUE(history.empty());
  EXPECT_TRUE(Held(history).empty());
  EXPECT_EQ(history.bytes_allocated(), 0u);
}

TEST(TickHistoryTest, ATickThatIsNotTheNextStartsItOver) {
  TickHistory history(10);
  Ticks ticks(4);
  for (int t = 0; t < 5; ++t) ticks.Push(history, ticks.Next());
  ResolvedTick later = ticks.Next();
  // The same state after a later tick: its hash covers the tick.
  later.report.tick += 50;
  later.report.state_hash = ticks.Hash(later);
  ticks.Push(history, later);
  auto held = Held(history);
  ASSERT_EQ(held.size(), 1u);
  ExpectSame(later, held[0]);
}

// A real world's ticks, with agents shuffled, food placed every few ticks
// and eaten, an agent joining and one leaving: every held tick's hash is
// the one World::StateHash gave after that tick.
TEST(TickHistoryTest, WorksOutTheHashesTheWorldGave) {
  world::WorldConfig config;
  config.maze = *world::Maze::Builtin("paper-8x10");
  config.seed = 7;
  config.food = {.initial = 6, .batch = 3, .period = 5};
  config.tick_limit = 10000;
  auto w = *world::World::Create(config);
  std::mt19937_64 rng(11);
  TickHistory history(150);
  std::vector<uint64_t> hashes;  // by tick
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(w->AddAgent().ok());
  for (uint64_t t = 0; t < 400; ++t) {
    if (t == 120) {
      ASSERT_TRUE(w->AddAgent().ok());
    }
    if (t == 200) {
      ASSERT_TRUE(w->RemoveAgent(1).ok());
    }
    std::vector<std::optional<world::Experiment>> intents(w->bodies().size());
    for (auto& intent : intents) {
      if (rng() % 10 != 0) intent = static_cast<world::Experiment>(rng() % 3);
    }
    ResolvedTick r;
    r.report = *w->Step(intents);
    for (const world::Body& b : w->bodies()) {
      r.scores.push_back(b.score);
      r.active.push_back(b.active);
    }
    hashes.push_back(r.report.state_hash);
    ASSERT_EQ(r.report.state_hash, w->StateHash());
    const world::Maze& maze = w->maze();
    history.Push(r, {.maze_fingerprint = maze.Fingerprint(),
                     .width = maze.width(),
                     .height = maze.height(),
                     .rng = w->rng().state(),
                     .food = [&] { return w->Food(); }});
    if (t % 37 != 0 && t != 399) continue;
    uint64_t n = 0;
    history.ForEach([&](const ResolvedTick& held) {
      ++n;
      EXPECT_EQ(held.report.state_hash, hashes[held.report.tick])
          << "tick " << held.report.tick << ", held at tick " << t;
    });
    EXPECT_EQ(n, std::min<uint64_t>(t + 1, 150));
  }
}

}  // namespace
}  // namespace umwelt::service
