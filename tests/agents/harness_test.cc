// The harness's pieces on their own: config files, the metrics CSV, the
// compatibility check, drawing a maze, console lines, and Play's windows
// and policies through the in-process driver.
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <variant>

#include "absl/strings/str_split.h"
#include "agents/harness/console.h"
#include "agents/harness/metrics.h"
#include "agents/harness/play.h"
#include "gtest/gtest.h"
#include "server/service/timers.h"
#include "tests/agents/in_process.h"
#include "tests/agents/test_support.h"
#include "wire/config.h"

namespace umwelt::harness::testing {
namespace {

std::string TempPath(const std::string& name) {
  const char* dir = std::getenv("TEST_TMPDIR");
  return absl::StrCat(dir != nullptr ? dir : "/tmp", "/umwelt_agents_",
                      ::testing::UnitTest::GetInstance()->random_seed(), "_",
                      name);
}

TickRecord ElRecord() {
  TickRecord r;
  r.tick = 4;
  r.seq = 5;
  r.experiment = world::Experiment::kStep;
  r.success = false;
  r.bump = true;
  r.valence = -1;
  r.negative = true;
  r.memory = 12;
  r.intention_length = 2;
  return r;
}

TickRecord RlRecord() {
  TickRecord r;
  r.tick = 9;
  r.seq = 10;
  r.experiment = world::Experiment::kTurnLeft;
  r.success = true;
  r.reward = 0.04;
  r.ate_food = false;
  r.memory = 240;
  return r;
}

TEST(MetricsCsvTest, RowsFollowTheDocumentedColumns) {
  EXPECT_EQ(MetricsCsv::Header(),
            "kind,tick,seq,experiment,success,valence,reward,negative,bump,"
            "step,food,memory,intention_length,idle\n");
  EXPECT_EQ(MetricsCsv::TickRow(ElRecord()),
            "tick,4,5,step,0,-1,,1,1,0,,12,2,0\n");
  EXPECT_EQ(MetricsCsv::TickRow(RlRecord()),
            "tick,9,10,turn_left,1,,0.04,0,0,0,0,240,,0\n");

  Report report;
  report.value_kind = ValueKind::kValence;
  report.totals.Add(ElRecord());
  TickRecord ok = ElRecord();
  ok.tick = 5;
  ok.success = true;
  ok.bump = false;
  ok.step = true;
  ok.valence = 10;
  ok.negative = false;
  report.totals.Add(ok);
  report.last_seq = 6;
  report.score.set_food(3);
  report.score.set_idles(1);
  report.policy.memory = 14;
  report.policy.longest_intention = 3;
  EXPECT_EQ(MetricsCsv::SummaryRow(report),
            "summary,2,6,,1,9,,1,1,1,3,14,3,1\n");
}

TEST(MetricsCsvTest, WritesAFileAndReportsUnwritablePaths) {
  const std::string path = TempPath("metrics.csv");
  auto csv = MetricsCsv::Open(path);
  ASSERT_TRUE(csv.ok()) << csv.status();
  (*csv)->WriteTick(ElRecord());
  Report report;
  ASSERT_TRUE((*csv)->WriteSummary(report).ok());
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(), MetricsCsv::Header() + MetricsCsv::TickRow(ElRecord()) +
                            MetricsCsv::SummaryRow(report));
  std::remove(path.c_str());

  auto bad = MetricsCsv::Open("/nonexistent-dir/metrics.csv");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("/nonexistent-dir/metrics.csv"),
            std::string::npos);
}

TEST(ConsoleTest, DrawsWallsFoodAndBodiesByHeading) {
  v1::Keyframe kf;
  kf.set_maze_text("S..#\n.#..\n");
  kf.set_width(4);
  kf.set_height(2);
  kf.add_food()->set_x(2);
  auto* body = kf.add_bodies();
  body->set_agent_id("agent-1");
  body->set_active(true);
  body->set_heading(v1::HEADING_SOUTH);
  body->mutable_position()->set_x(0);
  body->mutable_position()->set_y(1);
  EXPECT_EQ(DrawMaze(kf),
            "..*#\n"
            "v#..\n"
            "# wall  . free  * food (1 unit)  ^ > v < the agent, by heading\n");
  auto* second = kf.add_bodies();
  second->set_agent_id("agent-2");
  second->set_active(true);
  second->set_heading(v1::HEADING_WEST);
  second->mutable_position()->set_x(3);
  second->mutable_position()->set_y(1);
  const std::string two = DrawMaze(kf);
  EXPECT_NE(two.find("v#.<\n"), std::string::npos) << two;
  EXPECT_NE(two.find("agent-2 at (3,1) facing west"), std::string::npos);
}

// Play through the in-process driver: windows by tick number, with a
// short last one; console lines for them; the policies' records.
TEST(InProcessPlayTest, WindowsAndConsoleLines) {
  service::Timers timers;
  auto resolved =
      wire::Resolve(Config("seed: 3 tick_limit: 250"), wire::Limits(), 0);
  ASSERT_TRUE(resolved.ok()) << resolved.status();
  auto session = service::Session::Create("s-windows", *resolved,
                                          service::SessionOptions(), &timers);
  ASSERT_TRUE(session.ok());
  InProcessLink link(*session);
  auto el = MakeEl(3);
  std::ostringstream out;
  Console console(out, ValueKind::kValence, el->memory_name(), 100);
  auto report = Play(*el, link, PlayOptions{.window = 100}, &console);
  ASSERT_TRUE(report.ok()) << report.status();
  console.PrintSummary(*report);
  ASSERT_EQ(report->windows.size(), 3u);
  EXPECT_EQ(report->windows[2].first_tick, 200u);
  EXPECT_EQ(report->windows[2].last_tick, 249u);
  EXPECT_EQ(report->windows[2].totals.ticks, 50u);
  EXPECT_EQ(report->windows[2].food_so_far, report->score.food());
  const std::string text = out.str();
  EXPECT_NE(text.find("session s-windows"), std::string::npos) << text;
  EXPECT_NE(text.find("agent agent-1 \"el d=4 (intended-steps) "
                      "expected-valence alpha=0 seed=3\""),
            std::string::npos)
      << text;
  for (const char* window : {"       0-99 ", "    100-199 ", "    200-249 "}) {
    EXPECT_NE(text.find(window), std::string::npos) << window << "\n" << text;
  }
  EXPECT_NE(text.find("played 250 ticks (0-249)"), std::string::npos) << text;
  EXPECT_NE(text.find("TRUNCATED"), std::string::npos);
  EXPECT_NE(text.find(absl::StrCat("food eaten                   ",
                                   report->score.food())),
            std::string::npos)
      << text;
}

TEST(InProcessPlayTest, RlPolicyReadsRewardsAndFoodFromResults) {
  service::Timers timers;
  auto resolved = wire::Resolve(
      Config("seed: 3 tick_limit: 300 rewards { food: 7 }"), wire::Limits(), 0);
  ASSERT_TRUE(resolved.ok()) << resolved.status();
  auto session = service::Session::Create("s-rl", *resolved,
                                          service::SessionOptions(), &timers);
  ASSERT_TRUE(session.ok());
  InProcessLink link(*session);
  auto rl = MakeRl(3, 12);
  Recorder recorder;
  auto report = Play(*rl, link, PlayOptions(), &recorder);
  ASSERT_TRUE(report.ok()) << report.status();
  uint64_t eaten = 0;
  double reward = 0;
  for (const auto& r : recorder.records) {
    ASSERT_TRUE(r.reward.has_value());
    ASSERT_TRUE(r.ate_food.has_value());
    EXPECT_FALSE(r.valence.has_value());
    EXPECT_EQ(*r.ate_food, *r.reward == 7.0) << "the session's food reward";
    eaten += *r.ate_food ? 1 : 0;
    reward += *r.reward;
  }
  EXPECT_GT(eaten, 0u);
  EXPECT_EQ(eaten, report->score.food());
  EXPECT_DOUBLE_EQ(reward, report->score.reward());
  EXPECT_EQ(rl->agent()->statistics().food_eaten, eaten);
}

// The annotations Play attaches when asked (PlayOptions::annotate) and what
// each agent's hold: the tick stream of the session shows them; the agent
// plays exactly as it does without them.
struct Annotated {
  Report report;
  std::vector<v1::Annotation> notes;  // by tick
};

Annotated PlayAnnotated(Policy& policy, bool annotate,
                        service::SessionOptions options = {}) {
  service::Timers timers;
  auto resolved =
      wire::Resolve(Config("seed: 5 tick_limit: 200"), wire::Limits(), 0);
  EXPECT_TRUE(resolved.ok()) << resolved.status();
  auto session =
      service::Session::Create("s-notes", *resolved, options, &timers);
  EXPECT_TRUE(session.ok());
  auto watcher = (*session)->Watch(std::nullopt, [] {});
  EXPECT_TRUE(watcher.ok());
  InProcessLink link(*session);
  Annotated out;
  auto report = Play(policy, link, PlayOptions{.annotate = annotate});
  EXPECT_TRUE(report.ok()) << report.status();
  out.report = *report;
  service::TickEvent ev;
  while ((*watcher)->Pop(&ev)) {
    if (auto* t = std::get_if<std::shared_ptr<const v1::Tick>>(&ev)) {
      out.notes.push_back((*t)->events(0).annotation());
    }
  }
  return out;
}

std::map<std::string, double> ValuesOf(const v1::Annotation& a) {
  std::map<std::string, double> out;
  for (const auto& v : a.values()) out[v.name()] = v.value();
  return out;
}

// A server whose annotation limit is below what the agent sends: the agent
// plays the whole session on, without annotations, as it would without
// --annotate.
TEST(InProcessPlayTest, AnAnnotationTheServerRefusesIsDroppedAndPlayGoesOn) {
  auto el = MakeEl(3, 0.2), el_plain = MakeEl(3, 0.2);
  service::SessionOptions tight;
  tight.max_annotation_bytes = 4;
  const Annotated refused = PlayAnnotated(*el, true, tight);
  const Annotated plain = PlayAnnotated(*el_plain, false);
  EXPECT_EQ(refused.report.score.SerializeAsString(),
            plain.report.score.SerializeAsString());
  ASSERT_EQ(refused.notes.size(), 200u);
  for (const auto& note : refused.notes) EXPECT_EQ(note.ByteSizeLong(), 0u);
}

TEST(InProcessPlayTest, AnnotationsSayWhatTheAgentsMeantAndChangeNothing) {
  auto el = MakeEl(3, 0.2), el_plain = MakeEl(3, 0.2);
  const Annotated noted = PlayAnnotated(*el, true);
  const Annotated plain = PlayAnnotated(*el_plain, false);
  EXPECT_EQ(noted.report.totals.value, plain.report.totals.value);
  EXPECT_EQ(noted.report.score.SerializeAsString(),
            plain.report.score.SerializeAsString());
  ASSERT_EQ(noted.notes.size(), 200u);
  int random = 0, composite = 0;
  for (size_t t = 0; t < noted.notes.size(); ++t) {
    auto v = ValuesOf(noted.notes[t]);
    EXPECT_FALSE(noted.notes[t].text().empty()) << t;
    ASSERT_TRUE(v.count("step") && v.count("length") && v.count("random"));
    EXPECT_LT(v["step"], v["length"]);
    EXPECT_EQ(v.count("proclivity"), v["random"] == 1 ? 0u : 1u) << t;
    random += v["random"] == 1;
    composite += v["length"] > 1;
    EXPECT_TRUE(plain.notes[t].values().empty());
  }
  EXPECT_GT(random, 0);
  EXPECT_GT(composite, 0);

  const auto explorer = [] {
    auto policy = RlPolicy::Create({.scope = 4, .alpha = 0.3, .seed = 3});
    EXPECT_TRUE(policy.ok()) << policy.status();
    return *std::move(policy);
  };
  auto rl = explorer(), rl_plain = explorer();
  const Annotated chose = PlayAnnotated(*rl, true);
  EXPECT_EQ(chose.report.score.SerializeAsString(),
            PlayAnnotated(*rl_plain, false).report.score.SerializeAsString());
  int exploring = 0;
  for (const v1::Annotation& a : chose.notes) {
    auto v = ValuesOf(a);
    ASSERT_TRUE(v.count("exploring"));
    EXPECT_EQ(v.count("value"), v["exploring"] == 1 ? 0u : 1u);
    exploring += v["exploring"] == 1;
  }
  EXPECT_EQ(static_cast<uint64_t>(exploring), rl->Summarize().random_decisions);
}

}  // namespace
}  // namespace umwelt::harness::testing
