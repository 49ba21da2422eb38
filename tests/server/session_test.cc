// Sessions driven directly, without gRPC: the lockstep and realtime clocks,
// exactly-once experiments, watchers.
#include "server/service/session.h"

#include <cmath>
#include <future>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "google/protobuf/text_format.h"
#include "gtest/gtest.h"
#include "tests/server/test_support.h"

namespace umwelt::service {
namespace {

using v1::EXPERIMENT_TYPE_STEP;
using v1::EXPERIMENT_TYPE_TURN_LEFT;

class SessionTest : public ::testing::Test {
 protected:
  std::shared_ptr<Session> Make(const std::string& text_config,
                                SessionOptions options = {}) {
    v1::SessionConfig c;
    EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(text_config, &c));
    auto r = wire::Resolve(c, wire::Limits(), 7);
    EXPECT_TRUE(r.ok()) << r.status();
    auto s = Session::Create("s-test", *std::move(r), options, &timers_);
    EXPECT_TRUE(s.ok()) << s.status();
    return *s;
  }

  static v1::JoinResponse Join(Session& s, bool scoped = false) {
    v1::JoinRequest req;
    if (scoped) req.mutable_body()->mutable_scoped()->set_scope(2);
    auto r = s.Join(req);
    EXPECT_TRUE(r.ok()) << r.status();
    return *r;
  }

  // Submits and returns a future of the result.
  static std::future<absl::StatusOr<v1::Result>> Send(Session& s,
                                                      const v1::Experiment& e) {
    auto p = std::make_shared<std::promise<absl::StatusOr<v1::Result>>>();
    auto f = p->get_future();
    s.Submit(e, [p](absl::StatusOr<const v1::Result*> r) {
      if (r.ok()) {
        p->set_value(**r);
      } else {
        p->set_value(r.status());
      }
    });
    return f;
  }

  static bool Ready(const std::future<absl::StatusOr<v1::Result>>& f) {
    return f.wait_for(std::chrono::milliseconds(0)) ==
           std::future_status::ready;
  }

  Timers timers_;
};

TEST_F(SessionTest, StartsWhenTheConfiguredAgentsHaveJoined) {
  auto s = Make("agents: 2");
  EXPECT_EQ(s->Info().status(), v1::EPISODE_STATUS_WAITING);
  auto a = Join(*s);
  EXPECT_EQ(a.status(), v1::EPISODE_STATUS_WAITING);
  EXPECT_EQ(a.next_tick(), 0u);
  EXPECT_EQ(a.tick_limit(), 1000u);
  EXPECT_EQ(a.agent_token().size(), 32u);  // 128 bits, hex
  auto b = Join(*s);
  EXPECT_EQ(b.status(), v1::EPISODE_STATUS_RUNNING);
  EXPECT_NE(a.agent_token(), b.agent_token());
  EXPECT_EQ(a.agent_id(), "agent-1");
  EXPECT_EQ(b.agent_id(), "agent-2");
}

TEST_F(SessionTest, LockstepTickWaitsForEveryActiveAgent) {
  auto s = Make("agents: 2");
  auto a = Join(*s), b = Join(*s);
  auto fa = Send(*s, Exp(a, 0, 1));
  EXPECT_FALSE(Ready(fa));
  EXPECT_EQ(s->Info().tick(), 0u);
  auto fb = Send(*s, Exp(b, 0, 1, EXPERIMENT_TYPE_TURN_LEFT));
  ASSERT_TRUE(Ready(fa));
  ASSERT_TRUE(Ready(fb));
  auto ra = fa.get(), rb = fb.get();
  ASSERT_TRUE(ra.ok()) << ra.status();
  ASSERT_TRUE(rb.ok()) << rb.status();
  EXPECT_EQ(ra->tick(), 0u);
  EXPECT_EQ(rb->experiment(), EXPERIMENT_TYPE_TURN_LEFT);
  EXPECT_TRUE(rb->success());
  EXPECT_EQ(s->Info().tick(), 1u);
  // The enactive body perceives nothing and gets no reward, not even in
  // its score.
  EXPECT_FALSE(ra->has_percept());
  EXPECT_FALSE(ra->has_reward());
  EXPECT_DOUBLE_EQ(s->Info().agents(0).score().reward(), 0.0);
}

TEST_F(SessionTest, SubmitAllActsAsSubmitsInOrder) {
  auto s = Make("agents: 3");
  auto a = Join(*s), b = Join(*s), c = Join(*s);
  v1::Experiment bad = Exp(b, 0, 1);
  bad.set_agent_token("not-the-token");
  // a's, a wrong token, b's, then c's: the tick resolves with the last
  // one, within the call; the error is the bad one's alone.
  const std::vector<v1::Experiment> batch = {
      Exp(a, 0, 1), bad, Exp(b, 0, 1, EXPERIMENT_TYPE_TURN_LEFT), Exp(c, 0, 1)};
  std::vector<const v1::Experiment*> pointers;
  for (const auto& e : batch) pointers.push_back(&e);
  std::vector<absl::StatusOr<v1::Result>> got(batch.size(),
                                              absl::UnknownError("none"));
  s->SubmitAll(pointers, [&](size_t k) -> Session::ResultCallback {
    return [&got, k](absl::StatusOr<const v1::Result*> r) {
      got[k] = r.ok() ? absl::StatusOr<v1::Result>(**r)
                      : absl::StatusOr<v1::Result>(r.status());
    };
  });
  EXPECT_EQ(s->Info().tick(), 1u);
  ASSERT_TRUE(got[0].ok()) << got[0].status();
  EXPECT_EQ(got[0]->agent_id(), "agent-1");
  EXPECT_EQ(got[1].status().code(), absl::StatusCode::kUnauthenticated);
  ASSERT_TRUE(got[2].ok()) << got[2].status();
  EXPECT_EQ(got[2]->experiment(), EXPERIMENT_TYPE_TURN_LEFT);
  ASSERT_TRUE(got[3].ok()) << got[3].status();
  EXPECT_EQ(got[3]->tick(), 0u);
  // A repeat and the next tick's experiments in one call: the repeat is
  // answered from the last result, the others wait for the tick.
  const std::vector<v1::Experiment> next = {Exp(a, 0, 1), Exp(a, 1, 2),
                                            Exp(b, 1, 2)};
  pointers.clear();
  for (const auto& e : next) pointers.push_back(&e);
  std::vector<int> answered(next.size(), 0);
  s->SubmitAll(pointers, [&](size_t k) -> Session::ResultCallback {
    return [&answered, k](absl::StatusOr<const v1::Result*> r) {
      answered[k] = r.ok() ? 1 : -1;
    };
  });
  EXPECT_EQ(answered, (std::vector<int>{1, 0, 0}));
  EXPECT_EQ(s->PendingExperiments(), 2u);
  EXPECT_EQ(s->Info().tick(), 1u);
}

TEST_F(SessionTest, ScopedBodyGetsPerceptAndReward) {
  auto s = Make("");
  auto a = Join(*s, /*scoped=*/true);
  EXPECT_TRUE(a.body().has_percept());
  EXPECT_TRUE(a.has_percept());
  EXPECT_GT(a.percept().cells_size(), 0);
  auto r = Send(*s, Exp(a, 0, 1, EXPERIMENT_TYPE_TURN_LEFT)).get();
  ASSERT_TRUE(r.ok());
  ASSERT_TRUE(r->has_reward());
  EXPECT_DOUBLE_EQ(r->reward(), 0.04);
  EXPECT_DOUBLE_EQ(s->Info().agents(0).score().reward(), 0.04);
  EXPECT_DOUBLE_EQ(r->percept().scope(), 2.0);
  for (const auto& c : r->percept().cells()) {
    const int dx = c.position().x() - r->percept().position().x();
    const int dy = c.position().y() - r->percept().position().y();
    EXPECT_LE(dx * dx + dy * dy, 4);
  }
}

TEST_F(SessionTest, RepeatedExperimentIsAppliedOnce) {
  auto s = Make("");
  auto a = Join(*s);
  auto first = Send(*s, Exp(a, 0, 5)).get();
  ASSERT_TRUE(first.ok());
  EXPECT_EQ(s->Info().tick(), 1u);
  auto again = Send(*s, Exp(a, 0, 5)).get();
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->SerializeAsString(), first->SerializeAsString());
  EXPECT_EQ(s->Info().tick(), 1u);
  EXPECT_EQ(
      s->Info().agents(0).score().steps() + s->Info().agents(0).score().bumps(),
      1u);
}

TEST_F(SessionTest, RepeatWhilePendingWaitsForTheSameTick) {
  auto s = Make("agents: 2");
  auto a = Join(*s), b = Join(*s);
  auto f1 = Send(*s, Exp(a, 0, 1));
  auto f2 = Send(*s, Exp(a, 0, 1));  // a reconnect resends
  EXPECT_FALSE(Ready(f1));
  EXPECT_FALSE(Ready(f2));
  ASSERT_TRUE(Send(*s, Exp(b, 0, 1)).get().ok());
  auto r1 = f1.get(), r2 = f2.get();
  ASSERT_TRUE(r1.ok() && r2.ok());
  EXPECT_EQ(r1->SerializeAsString(), r2->SerializeAsString());
}

TEST_F(SessionTest, ExperimentErrorsNameTheProblem) {
  auto s = Make("agents: 2");
  auto a = Join(*s), b = Join(*s);
  auto expect = [&](v1::Experiment e, absl::StatusCode code,
                    const std::string& part) {
    auto r = Send(*s, e).get();
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), code) << r.status();
    EXPECT_NE(std::string(r.status().message()).find(part), std::string::npos)
        << r.status();
  };
  auto wrong = Exp(a, 0, 1);
  wrong.set_agent_token("00");
  expect(wrong, absl::StatusCode::kUnauthenticated, "wrong agent token");
  auto other = Exp(a, 0, 1);
  other.set_agent_token(b.agent_token());  // another agent's token
  expect(other, absl::StatusCode::kUnauthenticated, "wrong agent token");
  auto none = Exp(a, 0, 1);
  none.set_agent_token("");
  expect(none, absl::StatusCode::kUnauthenticated, "no agent token");
  auto unknown = Exp(a, 0, 1);
  unknown.set_agent_id("agent-9");
  expect(unknown, absl::StatusCode::kNotFound, "agent-9");
  expect(Exp(a, 3, 1), absl::StatusCode::kFailedPrecondition,
         "the open tick of session s-test is 0");
  expect(Exp(a, 0, 1, v1::EXPERIMENT_TYPE_UNSPECIFIED),
         absl::StatusCode::kInvalidArgument, "UNSPECIFIED");
  expect(Exp(a, 0, 1, static_cast<v1::ExperimentType>(99)),
         absl::StatusCode::kInvalidArgument, "99");
  auto pending = Send(*s, Exp(a, 0, 2));
  expect(Exp(a, 0, 3), absl::StatusCode::kFailedPrecondition,
         "already sent experiment seq=2");
  ASSERT_TRUE(Send(*s, Exp(b, 0, 1)).get().ok());
  ASSERT_TRUE(pending.get().ok());
  expect(Exp(a, 1, 2), absl::StatusCode::kFailedPrecondition,
         "not greater than its last seq 2");
  expect(Exp(a, 0, 9), absl::StatusCode::kFailedPrecondition,
         "already resolved");
  // Nothing above changed the world.
  EXPECT_EQ(s->Info().tick(), 1u);
}

TEST_F(SessionTest, AbsentAgentIdlesAtTheDeadlineAndIsLagging) {
  auto s = Make("agents: 2 clock { deadline_ms: 300 }");
  auto a = Join(*s);
  // The tick opens, and its deadline is set, when b joins: no sooner than
  // `start`, so the tick resolves no sooner than start + 300 ms, however
  // slow the machine.
  const absl::Time start = absl::Now();
  auto b = Join(*s);
  auto fa = Send(*s, Exp(a, 0, 1));  // b never answers
  if (absl::Now() - start < absl::Milliseconds(300)) {
    EXPECT_FALSE(Ready(fa));  // a alone does not resolve the tick
  }
  auto r = fa.get();
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_GE(absl::Now() - start, absl::Milliseconds(300));
  auto info = s->Info();
  EXPECT_EQ(info.tick(), 1u);
  EXPECT_FALSE(info.agents(0).lagging());
  EXPECT_TRUE(info.agents(1).lagging());
  EXPECT_EQ(info.agents(1).score().idles(), 1u);
}

TEST_F(SessionTest, AgentThatLeftNeverBlocksTheOthers) {
  auto s = Make("agents: 2 clock { deadline_ms: 60000 }");
  auto a = Join(*s), b = Join(*s);
  auto fa = Send(*s, Exp(a, 0, 1));
  EXPECT_FALSE(Ready(fa));
  ASSERT_TRUE(s->Leave(b.agent_id(), b.agent_token()).ok());
  ASSERT_TRUE(Ready(fa));  // resolved as soon as b left
  EXPECT_TRUE(fa.get().ok());
  ASSERT_TRUE(Send(*s, Exp(a, 1, 2)).get().ok());
  EXPECT_EQ(s->Info().tick(), 2u);
  EXPECT_FALSE(s->Leave(b.agent_id(), b.agent_token()).ok());
  EXPECT_EQ(s->Leave(a.agent_id(), "bad").status().code(),
            absl::StatusCode::kUnauthenticated);
}

TEST_F(SessionTest, EndsAtTheTickLimit) {
  auto s = Make("tick_limit: 3");
  auto a = Join(*s);
  for (uint64_t t = 0; t < 3; ++t) {
    auto r = Send(*s, Exp(a, t, t + 1, EXPERIMENT_TYPE_TURN_LEFT)).get();
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(r->status(), t == 2 ? v1::EPISODE_STATUS_TRUNCATED
                                  : v1::EPISODE_STATUS_RUNNING);
  }
  EXPECT_TRUE(s->ended());
  auto late = Send(*s, Exp(a, 3, 4)).get();
  EXPECT_EQ(late.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(std::string(late.status().message()).find("has ended"),
            std::string::npos);
  EXPECT_EQ(s->Join(v1::JoinRequest()).status().code(),
            absl::StatusCode::kFailedPrecondition);
}

TEST_F(SessionTest, CloseFailsPendingExperiments) {
  auto s = Make("agents: 2");
  auto a = Join(*s);
  Join(*s);
  auto f = Send(*s, Exp(a, 0, 1));
  s->Close("test");
  auto r = f.get();
  EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(s->Info().status(), v1::EPISODE_STATUS_CLOSED);
}

TEST_F(SessionTest, RealtimeClockTicksWithoutExperiments) {
  auto s =
      Make("clock { mode: CLOCK_MODE_REALTIME period_ms: 10 } tick_limit: 5");
  auto a = Join(*s);
  const absl::Time deadline = absl::Now() + absl::Seconds(5);
  while (!s->ended() && absl::Now() < deadline)
    absl::SleepFor(absl::Milliseconds(5));
  ASSERT_TRUE(s->ended());
  EXPECT_EQ(s->Info().tick(), 5u);
  EXPECT_EQ(s->Info().agents(0).score().idles(), 5u);
  EXPECT_EQ(s->Info().status(), v1::EPISODE_STATUS_TRUNCATED);
}

// Realtime ticks come every period_ms, no sooner, from when the session
// starts.
TEST_F(SessionTest, RealtimeTicksComeEveryPeriod) {
  auto s =
      Make("clock { mode: CLOCK_MODE_REALTIME period_ms: 150 } tick_limit: 4");
  const absl::Time start = absl::Now();  // before the first tick opens
  Join(*s);
  const absl::Time deadline = absl::Now() + absl::Seconds(30);
  while (!s->ended() && absl::Now() < deadline) {
    absl::SleepFor(absl::Milliseconds(5));
  }
  ASSERT_TRUE(s->ended());
  EXPECT_EQ(s->Info().tick(), 4u);
  EXPECT_GE(absl::Now() - start, absl::Milliseconds(4 * 150));
}

// In realtime, every agent having sent its experiment does not resolve the
// tick early (lockstep would): the clock does, at the period.
TEST_F(SessionTest, RealtimeTickWaitsForItsPeriodWhenAllHaveSent) {
  auto s = Make(
      "agents: 2 clock { mode: CLOCK_MODE_REALTIME period_ms: 60000 } "
      "tick_limit: 5");
  auto a = Join(*s), b = Join(*s);
  auto fa = Send(*s, Exp(a, 0, 1));
  auto fb = Send(*s, Exp(b, 0, 1));
  // A minute's period cannot have passed: both are held, nothing resolved.
  EXPECT_FALSE(Ready(fa));
  EXPECT_FALSE(Ready(fb));
  EXPECT_EQ(s->PendingExperiments(), 2u);
  EXPECT_EQ(s->Info().tick(), 0u);
  s->Close("test");
  EXPECT_EQ(fa.get().status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(fb.get().status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(s->Info().tick(), 0u);

  // With a short period the held experiments are applied at the tick.
  auto t = Make(
      "agents: 2 clock { mode: CLOCK_MODE_REALTIME period_ms: 200 } "
      "tick_limit: 5");
  auto c = Join(*t);
  const absl::Time opened = absl::Now();
  auto d = Join(*t);
  auto fc = Send(*t, Exp(c, 0, 1));
  auto fd = Send(*t, Exp(d, 0, 1, EXPERIMENT_TYPE_TURN_LEFT));
  if (absl::Now() - opened < absl::Milliseconds(200)) {
    EXPECT_FALSE(Ready(fc));
  }
  auto rc = fc.get(), rd = fd.get();
  ASSERT_TRUE(rc.ok()) << rc.status();
  ASSERT_TRUE(rd.ok()) << rd.status();
  EXPECT_GE(absl::Now() - opened, absl::Milliseconds(200));
  EXPECT_EQ(rc->tick(), 0u);
  EXPECT_EQ(rd->tick(), 0u);
  EXPECT_EQ(rd->experiment(), EXPERIMENT_TYPE_TURN_LEFT);
}

// A session the server closed on its way down tells those who come after
// that the server is stopping (UNAVAILABLE: reconnect), not that it ended.
TEST_F(SessionTest, AfterAShutdownCloseCallsAreUnavailable) {
  auto s = Make("agents: 2");
  auto a = Join(*s);
  Join(*s);
  auto pending = Send(*s, Exp(a, 0, 1));
  s->Close("the server is shutting down", /*server_stopping=*/true);
  EXPECT_EQ(pending.get().status().code(), absl::StatusCode::kUnavailable);
  auto after = Send(*s, Exp(a, 0, 2)).get();
  EXPECT_EQ(after.status().code(), absl::StatusCode::kUnavailable)
      << after.status();
  EXPECT_NE(after.status().message().find("shutting down"), std::string::npos);
  EXPECT_EQ(s->Join(v1::JoinRequest()).status().code(),
            absl::StatusCode::kUnavailable);
  EXPECT_EQ(s->Leave(a.agent_id(), a.agent_token()).status().code(),
            absl::StatusCode::kUnavailable);
}

TEST_F(SessionTest, MaxAgentsIsEnforced) {
  auto s = Make("limits { max_agents: 1 }");
  Join(*s);
  EXPECT_EQ(s->Join(v1::JoinRequest()).status().code(),
            absl::StatusCode::kResourceExhausted);
}

std::vector<TickEvent> Drain(Watcher& w) {
  std::vector<TickEvent> out;
  TickEvent ev;
  while (w.Pop(&ev)) out.push_back(ev);
  return out;
}

// The Tick messages a watcher has queued, in order: (tick, its bytes).
std::vector<std::pair<uint64_t, std::string>> TickMessages(Watcher& w) {
  std::vector<std::pair<uint64_t, std::string>> out;
  for (auto& ev : Drain(w)) {
    if (auto* t = std::get_if<std::shared_ptr<const v1::Tick>>(&ev)) {
      out.emplace_back((*t)->tick(), (*t)->SerializeAsString());
    }
  }
  return out;
}

TEST_F(SessionTest, LateWatcherGetsKeyframeThenEveryTick) {
  auto s = Make("keyframe_interval: 4");
  auto a = Join(*s);
  for (uint64_t t = 0; t < 10; ++t) {
    ASSERT_TRUE(Send(*s, Exp(a, t, t + 1)).get().ok());
  }
  auto w = s->Watch(uint64_t{6}, [] {});
  ASSERT_TRUE(w.ok()) << w.status();
  auto events = Drain(**w);
  ASSERT_FALSE(events.empty());
  auto* kf = std::get_if<std::shared_ptr<const v1::Keyframe>>(&events[0]);
  ASSERT_NE(kf, nullptr);
  EXPECT_EQ((*kf)->tick(), 4u);  // the newest keyframe at or before 6
  std::vector<uint64_t> ticks;
  for (auto& ev : events) {
    if (auto* t = std::get_if<std::shared_ptr<const v1::Tick>>(&ev)) {
      ticks.push_back((*t)->tick());
    }
  }
  EXPECT_EQ(ticks, (std::vector<uint64_t>{4, 5, 6, 7, 8, 9}));
  // The keyframe of S_8 follows tick 7 and carries the same state hash.
  bool found = false;
  for (size_t i = 0; i + 1 < events.size(); ++i) {
    auto* t = std::get_if<std::shared_ptr<const v1::Tick>>(&events[i]);
    if (t == nullptr || (*t)->tick() != 7) continue;
    auto* next =
        std::get_if<std::shared_ptr<const v1::Keyframe>>(&events[i + 1]);
    ASSERT_NE(next, nullptr);
    EXPECT_EQ((*next)->tick(), 8u);
    EXPECT_EQ((*next)->state_hash(), (*t)->state_hash());
    found = true;
  }
  EXPECT_TRUE(found);
  // Live from now on.
  ASSERT_TRUE(Send(*s, Exp(a, 10, 11)).get().ok());
  auto more = Drain(**w);
  ASSERT_EQ(more.size(), 1u);
  EXPECT_EQ(std::get<std::shared_ptr<const v1::Tick>>(more[0])->tick(), 10u);
}

TEST_F(SessionTest, LateWatcherAfterTheHistoryWrappedSeesWhatALiveOneSaw) {
  SessionOptions opts;
  opts.tick_history = 12;  // 23 ticks wrap it: ticks 11..22 are held
  auto s = Make("keyframe_interval: 5", opts);
  auto a = Join(*s);
  auto live = s->Watch(std::nullopt, [] {});
  ASSERT_TRUE(live.ok());
  for (uint64_t t = 0; t < 23; ++t) {
    ASSERT_TRUE(Send(*s, Exp(a, t, t + 1)).get().ok());
  }
  const auto live_ticks = TickMessages(**live);
  // tick -> its message, live
  std::map<uint64_t, std::string> seen(live_ticks.begin(), live_ticks.end());
  ASSERT_EQ(seen.size(), 23u);
  auto late = s->Watch(uint64_t{16}, [] {});
  ASSERT_TRUE(late.ok()) << late.status();
  std::vector<uint64_t> ticks;
  for (const auto& [tick, bytes] : TickMessages(**late)) {
    ticks.push_back(tick);
    EXPECT_EQ(bytes, seen[tick]) << "tick " << tick;
  }
  // From the keyframe of S_15, oldest first.
  EXPECT_EQ(ticks, (std::vector<uint64_t>{15, 16, 17, 18, 19, 20, 21, 22}));
  EXPECT_EQ(s->Watch(uint64_t{10}, [] {}).status().code(),
            absl::StatusCode::kFailedPrecondition);
}

// The history holds scores only where the world's rule does not carry them
// on: agents that join late, leave, idle, bump, eat and are rewarded must
// still come back to a late watcher exactly as a live one saw them.
TEST_F(SessionTest, LateWatcherOfManyAgentsThatComeAndGoSeesWhatALiveOneSaw) {
  SessionOptions opts;
  opts.tick_history = 40;  // 100 ticks: 60..99 are held
  auto s = Make(
      "agents: 2 keyframe_interval: 10 food { period: 3 batch: 2 } "
      "clock { deadline_ms: 50 }",
      opts);
  std::vector<v1::JoinResponse> agents{Join(*s), Join(*s, /*scoped=*/true)};
  std::vector<bool> gone(2, false);
  auto live = s->Watch(std::nullopt, [] {});
  ASSERT_TRUE(live.ok());
  const v1::ExperimentType kinds[] = {
      EXPERIMENT_TYPE_STEP, EXPERIMENT_TYPE_STEP, EXPERIMENT_TYPE_TURN_LEFT,
      v1::EXPERIMENT_TYPE_TURN_RIGHT};
  uint64_t seq = 0;
  for (uint64_t t = s->Info().tick(); t < 100; t = s->Info().tick()) {
    // Joins at 45 (forgotten by the end) and 65 (held); a leave at 80.
    if ((t == 45 || t == 65) && agents.size() < (t == 45 ? 3u : 4u)) {
      agents.push_back(Join(*s, /*scoped=*/t == 65));
      gone.push_back(false);
    }
    if (t == 80 && !gone[0]) {
      ASSERT_TRUE(s->Leave(agents[0].agent_id(), agents[0].agent_token()).ok());
      gone[0] = true;
    }
    std::vector<std::future<absl::StatusOr<v1::Result>>> results;
    for (size_t i = 0; i < agents.size(); ++i) {
      // The scoped agent idles now and then: the tick resolves at its
      // deadline, and its score counts the idle tick.
      if (gone[i] || (i == 1 && t % 10 == 3)) continue;
      results.push_back(Send(*s, Exp(agents[i], t, ++seq, kinds[(t + i) % 4])));
    }
    // A result may be refused if a slow machine let the deadline pass
    // first; the next round sends for the tick the session is at.
    for (auto& r : results) r.wait();
  }
  const auto live_ticks = TickMessages(**live);
  // tick -> its message, live
  std::map<uint64_t, std::string> seen(live_ticks.begin(), live_ticks.end());
  ASSERT_GE(seen.size(), 100u);
  auto late = s->Watch(uint64_t{60}, [] {});
  ASSERT_TRUE(late.ok()) << late.status();
  uint64_t next = 60;
  for (const auto& [tick, bytes] : TickMessages(**late)) {
    EXPECT_EQ(tick, next++);
    EXPECT_EQ(bytes, seen[tick]) << "tick " << tick;
  }
  EXPECT_EQ(next, s->Info().tick());
  const v1::SessionInfo info = s->Info();
  ASSERT_EQ(info.agents_size(), 4);
  EXPECT_GT(info.agents(1).score().idles(), 0u);
  EXPECT_GT(info.agents(1).score().bumps() + info.agents(0).score().bumps(),
            0u);
}

TEST_F(SessionTest, WatcherFromTheFutureOrForgottenPastIsRefused) {
  SessionOptions opts;
  opts.tick_history = 5;
  auto s = Make("keyframe_interval: 100", opts);
  auto a = Join(*s);
  for (uint64_t t = 0; t < 20; ++t)
    ASSERT_TRUE(Send(*s, Exp(a, t, t + 1)).get().ok());
  EXPECT_EQ(s->Watch(uint64_t{50}, [] {}).status().code(),
            absl::StatusCode::kFailedPrecondition);
  auto old = s->Watch(uint64_t{3}, [] {});
  EXPECT_EQ(old.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(std::string(old.status().message()).find("no longer held"),
            std::string::npos);
}

TEST_F(SessionTest, SlowWatcherIsDroppedAndTheWorldGoesOn) {
  SessionOptions opts;
  opts.watcher_buffer = 8;
  auto s = Make("", opts);
  auto a = Join(*s);
  auto w = s->Watch(std::nullopt, [] {});
  ASSERT_TRUE(w.ok());
  for (uint64_t t = 0; t < 50; ++t)
    ASSERT_TRUE(Send(*s, Exp(a, t, t + 1)).get().ok());
  EXPECT_EQ(s->Info().tick(), 50u);
  auto events = Drain(**w);
  ASSERT_EQ(events.size(), 1u);
  auto* end = std::get_if<std::shared_ptr<const v1::StreamEnd>>(&events[0]);
  ASSERT_NE(end, nullptr);
  EXPECT_EQ((*end)->reason(), v1::StreamEnd::REASON_TOO_SLOW);
  EXPECT_EQ(s->Info().watchers(), 0u);
}

TEST_F(SessionTest, MaxWatchersIsEnforced) {
  auto s = Make("limits { max_watchers: 1 }");
  auto w = s->Watch(std::nullopt, [] {});
  ASSERT_TRUE(w.ok());
  EXPECT_EQ(s->Watch(std::nullopt, [] {}).status().code(),
            absl::StatusCode::kResourceExhausted);
  (*w)->Cancel();
  EXPECT_TRUE(s->Watch(std::nullopt, [] {}).ok());
}

TEST_F(SessionTest, TickHashesAreReproducible) {
  auto run = [&] {
    auto s = Make("agents: 2 seed: 99");
    auto a = Join(*s), b = Join(*s);
    auto w = s->Watch(std::nullopt, [] {});
    std::vector<uint64_t> hashes;
    for (uint64_t t = 0; t < 300; ++t) {
      auto fa = Send(
          *s, Exp(a, t, t + 1,
                  t % 3 ? EXPERIMENT_TYPE_STEP : EXPERIMENT_TYPE_TURN_LEFT));
      EXPECT_TRUE(Send(*s, Exp(b, t, t + 1,
                               t % 5 ? EXPERIMENT_TYPE_STEP
                                     : v1::EXPERIMENT_TYPE_TURN_RIGHT))
                      .get()
                      .ok());
      EXPECT_TRUE(fa.get().ok());
      for (auto& ev : Drain(**w)) {
        if (auto* t = std::get_if<std::shared_ptr<const v1::Tick>>(&ev)) {
          hashes.push_back((*t)->state_hash());
        }
      }
    }
    return hashes;
  };
  auto h1 = run(), h2 = run();
  EXPECT_EQ(h1.size(), 300u);
  EXPECT_EQ(h1, h2);
}

// An annotation as an agent would send it: a label and a few numbers.
v1::Annotation Note(const std::string& text, double step) {
  v1::Annotation a;
  a.set_text(text);
  auto* v = a.add_values();
  v->set_name("step");
  v->set_value(step);
  v = a.add_values();
  v->set_name("length");
  v->set_value(3);
  return a;
}

v1::Experiment Annotated(v1::Experiment e, const v1::Annotation& a) {
  *e.mutable_annotation() = a;
  return e;
}

// The annotation of `agent` in each Tick a watcher has queued, by tick
// ("" for none), serialized.
std::map<uint64_t, std::string> NotesOf(Watcher& w, const std::string& agent) {
  std::map<uint64_t, std::string> out;
  for (auto& ev : Drain(w)) {
    auto* t = std::get_if<std::shared_ptr<const v1::Tick>>(&ev);
    if (t == nullptr) continue;
    for (const auto& e : (*t)->events()) {
      if (e.agent_id() != agent) continue;
      out[(*t)->tick()] =
          e.has_annotation() ? e.annotation().SerializeAsString() : "";
    }
  }
  return out;
}

// Agent a annotates every experiment but every fifth, b never: live and
// late watchers see each annotation with its tick, and only there.
TEST_F(SessionTest, AnnotationsGoToLiveAndLateWatchersWithTheirTick) {
  auto s = Make("agents: 2 keyframe_interval: 8");
  auto a = Join(*s), b = Join(*s);
  auto live = s->Watch(std::nullopt, [] {});
  ASSERT_TRUE(live.ok());
  for (uint64_t t = 0; t < 30; ++t) {
    v1::Experiment e = Exp(a, t, t + 1);
    if (t % 5 != 4)
      e = Annotated(e, Note(absl::StrCat("<step_ok ", t, ">"), t % 3));
    auto fa = Send(*s, e);
    ASSERT_TRUE(
        Send(*s, Exp(b, t, t + 1, EXPERIMENT_TYPE_TURN_LEFT)).get().ok());
    ASSERT_TRUE(fa.get().ok());
  }
  const auto seen = NotesOf(**live, a.agent_id());
  ASSERT_EQ(seen.size(), 30u);
  for (const auto& [tick, note] : seen) {
    if (tick % 5 == 4) {
      EXPECT_EQ(note, "") << tick;
    } else {
      EXPECT_EQ(note, Note(absl::StrCat("<step_ok ", tick, ">"), tick % 3)
                          .SerializeAsString())
          << tick;
    }
  }
  auto quiet = s->Watch(uint64_t{0}, [] {});
  ASSERT_TRUE(quiet.ok());
  for (const auto& [tick, note] : NotesOf(**quiet, b.agent_id())) {
    EXPECT_EQ(note, "") << tick;
  }
  // From the packed history, as the live watcher saw them.
  auto late = s->Watch(uint64_t{3}, [] {});
  ASSERT_TRUE(late.ok()) << late.status();
  const auto held = NotesOf(**late, a.agent_id());
  EXPECT_EQ(held.size(), 30u);
  for (const auto& [tick, note] : held) EXPECT_EQ(note, seen.at(tick)) << tick;
}

// Annotations change nothing in the world: the same experiments give the
// same hashes, with or without them.
TEST_F(SessionTest, AnnotationsLeaveEveryStateHashAsItWas) {
  auto run = [&](bool annotate) {
    auto s = Make("agents: 1 seed: 5 tick_limit: 200");
    auto a = Join(*s);
    auto w = s->Watch(std::nullopt, [] {});
    std::vector<uint64_t> hashes;
    for (uint64_t t = 0; t < 200; ++t) {
      v1::Experiment e =
          Exp(a, t, t + 1,
              t % 4 ? EXPERIMENT_TYPE_STEP : EXPERIMENT_TYPE_TURN_LEFT);
      if (annotate) e = Annotated(e, Note("x", static_cast<double>(t)));
      EXPECT_TRUE(Send(*s, e).get().ok());
    }
    for (auto& ev : Drain(**w)) {
      if (auto* t = std::get_if<std::shared_ptr<const v1::Tick>>(&ev)) {
        hashes.push_back((*t)->state_hash());
      }
    }
    return hashes;
  };
  const auto plain = run(false);
  EXPECT_EQ(plain.size(), 200u);
  EXPECT_EQ(run(true), plain);
}

// A refused annotation refuses its experiment, naming the limit or the
// field; the agent's seq is not used up, the other agent's experiment
// waits on undisturbed, and the tick resolves once the agent sends again.
TEST_F(SessionTest,
       AnOversizeOrMalformedAnnotationIsRefusedAndTheSessionGoesOn) {
  SessionOptions opts;
  opts.max_annotation_bytes = 64;
  auto s = Make("agents: 2", opts);
  auto a = Join(*s), b = Join(*s);
  auto fb = Send(*s, Exp(b, 0, 1));
  auto big = Send(*s, Annotated(Exp(a, 0, 1), Note(std::string(100, 'x'), 0)));
  ASSERT_TRUE(Ready(big));
  auto r = big.get();
  EXPECT_EQ(r.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(r.status().message().find("max_annotation_bytes=64"),
            std::string::npos)
      << r.status();
  v1::Annotation nan = Note("ok", 0);
  nan.mutable_values(1)->set_value(std::nan(""));
  r = Send(*s, Annotated(Exp(a, 0, 1), nan)).get();
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("experiment.annotation.values[1].value"),
            std::string::npos)
      << r.status();
  v1::Annotation badname = Note("ok", 0);
  badname.mutable_values(0)->set_name("two words");
  r = Send(*s, Annotated(Exp(a, 0, 1), badname)).get();
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("values[0].name"), std::string::npos)
      << r.status();
  EXPECT_FALSE(Ready(fb));
  EXPECT_EQ(s->Info().tick(), 0u);
  // The same seq, with an annotation within the limit.
  auto fa = Send(*s, Annotated(Exp(a, 0, 1), Note("ok", 0)));
  ASSERT_TRUE(Ready(fa) && Ready(fb));
  EXPECT_TRUE(fa.get().ok());
  EXPECT_TRUE(fb.get().ok());
  EXPECT_EQ(s->Info().tick(), 1u);
  EXPECT_EQ(s->Info().status(), v1::EPISODE_STATUS_RUNNING);
}

}  // namespace
}  // namespace umwelt::service
