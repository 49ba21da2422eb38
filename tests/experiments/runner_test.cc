// Sweeps run for real: trials on an embedded server and on a given one,
// reproducibility, resumption after an interruption, shards merged into
// the unsharded run, external agent programs (the umwelt-el binary must
// measure exactly as the built-in EL agent; the Python agent end to end),
// failing and hanging agents.
#include "experiments/runner.h"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "client/config_file.h"
#include "experiments/report.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/record/recording.h"
#include "server/record/resimulator.h"
#include "server/service/server.h"
#include "tests/agents/test_support.h"
#include "tests/paths.h"

namespace umwelt::experiments {
namespace {

using ::testing::HasSubstr;

constexpr char kSpec[] = R"(
  name: "runner test"
  repetitions: 2
  ticks: 120
  window: 40
  concurrency: 3
  arms { agent: AGENT_KIND_EL alpha { values: [0, 0.5] } depth { values: [2, 4] } }
  arms { agent: AGENT_KIND_RL scope { powers_of_two { from_exponent: 1 to_exponent: 2 } } }
)";

Sweep MakeSweep(const std::string& text = kSpec,
                const std::string& agent_cmd = "") {
  auto spec = ParseSweepSpec(text, "test.txtpb");
  EXPECT_TRUE(spec.ok()) << spec.status();
  auto sweep = ResolveSweep(*spec, agent_cmd);
  EXPECT_TRUE(sweep.ok()) << sweep.status();
  return *sweep;
}

std::string TempDir(const std::string& name) {
  return absl::StrCat(::testing::TempDir(), "/runner_test_", name, "_",
                      ::testing::UnitTest::GetInstance()->random_seed(), "_",
                      absl::ToUnixMicros(absl::Now()));
}

SweepOptions Options(const std::string& dir) {
  SweepOptions options;
  options.out_dir = dir;
  options.progress = nullptr;
  return options;
}

// The rows of `file` in `dir` sorted, without the columns named in `drop`.
std::vector<std::string> Rows(const std::string& dir, const std::string& file,
                              const std::vector<std::string>& drop = {
                                  "wall_s"}) {
  auto table = ReadTable(absl::StrCat(dir, "/", file), "");
  EXPECT_TRUE(table.ok()) << table.status();
  if (!table.ok()) return {};
  std::vector<std::string> out;
  for (const auto& row : table->rows) {
    std::vector<std::string> kept;
    for (size_t i = 0; i < row.size(); ++i) {
      if (std::find(drop.begin(), drop.end(), table->columns[i]) ==
          drop.end()) {
        kept.push_back(row[i]);
      }
    }
    out.push_back(absl::StrJoin(kept, ","));
  }
  // By trial number, then window, as numbers.
  std::sort(out.begin(), out.end(),
            [](const std::string& a, const std::string& b) {
              std::vector<std::string> fa = absl::StrSplit(a, ','),
                                       fb = absl::StrSplit(b, ',');
              const auto key = [](const std::vector<std::string>& f) {
                return std::pair{
                    std::stoull(f[0]),
                    f.size() > 1 && !f[1].empty() &&
                            std::isdigit(static_cast<unsigned char>(f[1][0]))
                        ? std::stoull(f[1])
                        : 0ull};
              };
              return key(fa) < key(fb);
            });
  return out;
}

RunSummary RunOk(const Sweep& sweep, const SweepOptions& options) {
  auto summary = RunSweep(sweep, options);
  EXPECT_TRUE(summary.ok()) << summary.status();
  if (!summary.ok()) return {};
  for (const Failure& f : summary->failures) {
    ADD_FAILURE() << "trial " << f.trial << ": " << f.why;
  }
  return *summary;
}

TEST(RunnerTest, RunsEveryTrialAndMeasuresItOnTheServer) {
  const Sweep sweep = MakeSweep();
  const std::string dir = TempDir("all");
  const RunSummary summary = RunOk(sweep, Options(dir));
  EXPECT_EQ(summary.total, 12u);
  EXPECT_EQ(summary.done, 12u);
  EXPECT_FALSE(summary.interrupted);
  EXPECT_THAT(summary.server, HasSubstr("127.0.0.1:"));

  auto trials = ReadTable(dir + "/trials.csv", kTrialsHeader);
  auto windows = ReadTable(dir + "/windows.csv", kWindowsHeader);
  ASSERT_TRUE(trials.ok() && windows.ok());
  ASSERT_EQ(trials->rows.size(), 12u);
  EXPECT_EQ(windows->rows.size(), 12u * 3);
  const int ticks = trials->Column("ticks"), food = trials->Column("food"),
            memory = trials->Column("memory"), agent = trials->Column("agent"),
            steps = trials->Column("steps"), bumps = trials->Column("bumps"),
            turns = trials->Column("turns");
  uint64_t rl_food = 0;
  for (const auto& row : trials->rows) {
    EXPECT_EQ(row[ticks], "120");
    EXPECT_FALSE(row[memory].empty());
    EXPECT_EQ(std::stoull(row[steps]) + std::stoull(row[bumps]) +
                  std::stoull(row[turns]),
              120u);
    if (row[agent] == "rl") rl_food += std::stoull(row[food]);
  }
  // The RL agent sees its food: over four trials it eats some.
  EXPECT_GT(rl_food, 0u);
  // Windows add up to their trial.
  for (const auto& row : trials->rows) {
    uint64_t sum = 0;
    for (const auto& w : windows->rows) {
      if (w[0] == row[0]) sum += std::stoull(w[windows->Column("food")]);
    }
    EXPECT_EQ(sum, std::stoull(row[food])) << "trial " << row[0];
  }

  // The same spec gives the same rows, but for the wall time.
  const std::string again = TempDir("again");
  RunOk(sweep, Options(again));
  EXPECT_EQ(Rows(dir, "trials.csv"), Rows(again, "trials.csv"));
  EXPECT_EQ(Rows(dir, "windows.csv"), Rows(again, "windows.csv"));
}

TEST(RunnerTest, ResumeAfterAnInterruptionGivesTheUninterruptedRows) {
  const Sweep sweep = MakeSweep();
  const std::string whole = TempDir("whole"), parts = TempDir("parts");
  RunOk(sweep, Options(whole));

  // Interrupt from the runner's own progress report, the moment it says
  // three trials are done (a progress stream that counts, fopencookie):
  // no race with a thread that polls the results.
  std::atomic<bool> interrupted{false};
  SweepOptions options = Options(parts);
  options.interrupted = &interrupted;
  cookie_io_functions_t io = {};
  io.write = [](void* cookie, const char* buf, size_t size) -> ssize_t {
    unsigned done = 0;
    const std::string line(buf, size);
    if (std::sscanf(line.c_str(), "sweep: %u/", &done) == 1 && done >= 3) {
      static_cast<std::atomic<bool>*>(cookie)->store(true);
    }
    return static_cast<ssize_t>(size);
  };
  FILE* progress = fopencookie(&interrupted, "w", io);
  ASSERT_NE(progress, nullptr);
  setvbuf(progress, nullptr, _IOLBF, 0);
  options.progress = progress;
  auto first = RunSweep(sweep, options);
  fclose(progress);
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_TRUE(first->interrupted);
  EXPECT_TRUE(first->failures.empty());
  EXPECT_LT(first->done, 12u);

  SweepOptions resume = Options(parts);
  resume.mode = ResultsDir::Mode::kResume;
  const RunSummary second = RunOk(sweep, resume);
  EXPECT_EQ(second.done_before, first->done);
  EXPECT_EQ(second.done + second.done_before, 12u);
  EXPECT_EQ(Rows(parts, "trials.csv"), Rows(whole, "trials.csv"));
  EXPECT_EQ(Rows(parts, "windows.csv"), Rows(whole, "windows.csv"));
}

TEST(RunnerTest, ShardsMergedEqualTheUnshardedRun) {
  const Sweep sweep = MakeSweep();
  const std::string whole = TempDir("unsharded");
  RunOk(sweep, Options(whole));
  std::vector<std::string> shards;
  for (uint32_t i = 0; i < 3; ++i) {
    shards.push_back(TempDir(absl::StrCat("shard", i)));
    SweepOptions options = Options(shards.back());
    options.shard = {i, 3};
    const RunSummary summary = RunOk(sweep, options);
    EXPECT_EQ(summary.total, 4u);
  }
  const std::string merged = TempDir("merged");
  std::vector<uint64_t> missing;
  ASSERT_TRUE(Merge(shards, merged, &missing).ok());
  EXPECT_TRUE(missing.empty());
  // Byte-identical after sorting by trial (wall_s aside).
  EXPECT_EQ(Rows(merged, "trials.csv"), Rows(whole, "trials.csv"));
  EXPECT_EQ(Rows(merged, "windows.csv"), Rows(whole, "windows.csv"));
  auto a = client::ReadTextFile(merged + "/spec.txtpb");
  auto b = client::ReadTextFile(whole + "/spec.txtpb");
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(*a, *b);

  // Two of the three shards: the third's trials are missing.
  ASSERT_TRUE(Merge({shards[0], shards[1]}, merged, &missing).ok());
  EXPECT_EQ(missing.size(), 4u);
}

// The three transports of the built-in agents write the same rows, wall_s
// aside: batched streams (measured from the Results and the server's food
// counts; with requests pipelined or one at a time), a round trip per tick
// with a watcher per trial (measured from the tick stream), and no server
// at all. The paper's experiments cover
// every kind of trial of the paper (EL at d = 2 … 20, RL at δ = 2 … 2048,
// α = 0 and 0.5).
void ExpectTheSameRowsOnEveryTransport(const Sweep& sweep,
                                       const std::string& name) {
  std::vector<std::string> dirs;
  // Batched on the embedded server's in-process channel and over its
  // loopback port.
  const std::vector<std::tuple<TrialTransport, uint32_t, bool>> runs = {
      {TrialTransport::kBatched, 2, false},
      {TrialTransport::kBatched, 1, false},
      {TrialTransport::kBatched, 1, true},
      {TrialTransport::kPerTrial, 1, false},
      {TrialTransport::kInProcess, 1, false}};
  for (const auto& [t, depth, over_tcp] : runs) {
    dirs.push_back(TempDir(absl::StrCat(name, static_cast<int>(t), "_", depth,
                                        over_tcp ? "_tcp" : "")));
    SweepOptions options = Options(dirs.back());
    options.transport = t;
    options.depth = depth;
    options.over_tcp = over_tcp;
    const RunSummary summary = RunOk(sweep, options);
    EXPECT_EQ(summary.done, sweep.trials.size());
  }
  // Every transport reports the food the world placed.
  auto table = ReadTable(dirs[0] + "/trials.csv", kTrialsHeader);
  ASSERT_TRUE(table.ok()) << table.status();
  const int placed = table->Column("food_placed");
  for (const auto& row : table->rows) {
    uint64_t n = 0;
    EXPECT_TRUE(absl::SimpleAtoi(row[placed], &n) && n >= 18) << row[placed];
  }
  for (size_t i = 1; i < dirs.size(); ++i) {
    EXPECT_EQ(Rows(dirs[i], "trials.csv"), Rows(dirs[0], "trials.csv"))
        << "transport " << i;
    EXPECT_EQ(Rows(dirs[i], "windows.csv"), Rows(dirs[0], "windows.csv"))
        << "transport " << i;
  }
}

TEST(RunnerTest, EveryTransportWritesTheSameRowsForThePapersExperiments) {
  // Every arm and value of the paper's experiments, one repetition of 300
  // ticks: the per-trial transport makes a round trip per tick.
  auto spec = PaperSpec(/*reps=*/1, /*base_seed=*/1);
  spec.set_ticks(300);
  auto sweep = ResolveSweep(spec);
  ASSERT_TRUE(sweep.ok()) << sweep.status();
  ExpectTheSameRowsOnEveryTransport(*sweep, "paper");
}

TEST(RunnerTest, EveryTransportWritesTheSameRowsWithExploration) {
  ExpectTheSameRowsOnEveryTransport(MakeSweep(R"(
    repetitions: 3
    ticks: 300
    window: 50
    arms { agent: AGENT_KIND_EL alpha { values: 0.5 } depth { values: [3, 7] } }
    arms { agent: AGENT_KIND_RL alpha { values: 0.5 } scope { values: [3, 40] } }
    arms { agent: AGENT_KIND_RL label: "q" rl_algorithm: RL_ALGORITHM_Q
           alpha { values: 0.5 } scope { values: 3 } }
    arms { agent: AGENT_KIND_EL label: "el-georgeon" alpha { values: 0.5 }
           depth { values: 3 } proclivity: EL_PROCLIVITY_WEIGHT_TIMES_VALENCE
           depth_counts: EL_DEPTH_COUNTS_LEARNED_STEPS }
    arms { agent: AGENT_KIND_RL label: "rl-choices" alpha { values: 0.5 }
           scope { values: 3 } ties: RL_TIE_ORDER_RANDOM
           scope_mode: RL_SCOPE_MODE_FIXED_DISC }
  )"),
                                    "alpha");
}

// The lowest tick of the server's sessions; 0 until `sessions` exist.
uint64_t LowestTick(service::Server& server, size_t sessions) {
  const auto list = server.registry().List();
  if (list.size() < sessions) return 0;
  uint64_t lowest = UINT64_MAX;
  for (const auto& s : list) lowest = std::min(lowest, s->Info().tick());
  return lowest;
}

// Cut connections while a batched sweep runs: each stream reconnects and
// resends its requests in flight (the server applies each experiment
// once), and the rows are those of an uncut run. The RL trials' Results
// say when they eat, so no other call is made between a trial's start and
// its end, and all of them start at once: the cuts hit the streams alone.
TEST(RunnerTest, BatchedStreamsResumeAfterTheirConnectionsAreCut) {
  const Sweep sweep = MakeSweep(R"(
    repetitions: 4
    ticks: 3000
    window: 1000
    concurrency: 8
    arms { agent: AGENT_KIND_RL scope { values: [2, 3] } }
  )");
  ASSERT_EQ(sweep.trials.size(), 8u);
  const std::string uncut = TempDir("uncut"), cut = TempDir("cut");
  SweepOptions in_process = Options(uncut);
  in_process.transport = TrialTransport::kInProcess;
  RunOk(sweep, in_process);

  service::ServerConfig config;
  config.listen = "127.0.0.1:0";
  auto server = service::Server::Start(config);
  ASSERT_TRUE(server.ok()) << server.status();
  auto proxy = harness::testing::TcpProxy::Start((*server)->address());
  SweepOptions options = Options(cut);
  options.server = proxy->address();
  options.streams = 2;
  options.depth = 2;
  std::atomic<bool> ended{false};
  RunSummary summary;
  std::thread run([&] {
    summary = RunOk(sweep, options);
    ended = true;
  });
  auto lowest_tick = [&] { return LowestTick(**server, 8); };
  int cuts = 0;
  for (uint64_t at : {200, 600, 1000}) {
    const absl::Time give_up = absl::Now() + absl::Seconds(60);
    while (!ended && lowest_tick() < at && absl::Now() < give_up) {
      absl::SleepFor(absl::Milliseconds(2));
    }
    if (ended || lowest_tick() > 2000) break;
    proxy->CutAll();
    ++cuts;
  }
  run.join();
  EXPECT_EQ(cuts, 3) << "the sweep ended before every cut";
  EXPECT_GE(proxy->cuts(), 3);
  EXPECT_EQ(summary.done, 8u);
  EXPECT_EQ(Rows(cut, "trials.csv"), Rows(uncut, "trials.csv"));
  EXPECT_EQ(Rows(cut, "windows.csv"), Rows(uncut, "windows.csv"));
  (*server)->Shutdown(absl::Seconds(1));
}

// A server that stays out of reach: each stream tries a bounded number of
// times, with backoff, then its trials fail, saying so, and the run ends.
TEST(RunnerTest, BatchedStreamsGiveUpOnAServerOutOfReach) {
  const Sweep sweep = MakeSweep(R"(
    repetitions: 2
    ticks: 100000
    concurrency: 2
    arms { agent: AGENT_KIND_RL scope { values: 2 } }
  )");
  service::ServerConfig config;
  config.listen = "127.0.0.1:0";
  auto server = service::Server::Start(config);
  ASSERT_TRUE(server.ok()) << server.status();
  auto proxy = harness::testing::TcpProxy::Start((*server)->address());
  SweepOptions options = Options(TempDir("unreachable"));
  options.server = proxy->address();
  absl::StatusOr<RunSummary> summary;
  std::thread run([&] { summary = RunSweep(sweep, options); });
  const absl::Time give_up = absl::Now() + absl::Seconds(60);
  while (LowestTick(**server, 2) <= 100 && absl::Now() < give_up) {
    absl::SleepFor(absl::Milliseconds(5));
  }
  const absl::Time cut = absl::Now();
  proxy.reset();  // every connection cut, and no new one accepted
  run.join();
  // Eight attempts, the backoff doubling from 100 ms up to 5 s between.
  EXPECT_LT(absl::Now() - cut, absl::Seconds(40));
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->done, 0u);
  ASSERT_EQ(summary->failures.size(), 2u);
  for (const Failure& f : summary->failures) {
    EXPECT_THAT(f.why, HasSubstr("could not resume after 8 attempt(s)"));
  }
  (*server)->Shutdown(absl::Seconds(1));
}

TEST(RunnerTest, ParsesTransports) {
  EXPECT_EQ(*ParseTransport("batched"), TrialTransport::kBatched);
  EXPECT_EQ(*ParseTransport("per-trial"), TrialTransport::kPerTrial);
  EXPECT_EQ(*ParseTransport("in-process"), TrialTransport::kInProcess);
  EXPECT_THAT(std::string(ParseTransport("fast").status().message()),
              HasSubstr("unknown transport 'fast'"));
  SweepOptions options = Options(TempDir("refused"));
  options.transport = TrialTransport::kInProcess;
  options.server = "127.0.0.1:1";
  EXPECT_TRUE(absl::IsInvalidArgument(RunSweep(MakeSweep(), options).status()));
}

TEST(RunnerTest, RunsOnAGivenServer) {
  service::ServerConfig config;
  config.listen = "127.0.0.1:0";
  auto server = service::Server::Start(config);
  ASSERT_TRUE(server.ok()) << server.status();
  const Sweep sweep = MakeSweep(
      "ticks: 30 arms { agent: AGENT_KIND_RL alpha { values: [0, 0.5] } }");
  SweepOptions options = Options(TempDir("remote"));
  options.server = (*server)->address();
  const RunSummary summary = RunOk(sweep, options);
  EXPECT_EQ(summary.done, 2u);
  EXPECT_EQ(summary.server, (*server)->address());
  EXPECT_EQ((*server)->registry().List().size(), 2u);
  (*server)->Shutdown(absl::Seconds(1));
}

// An external program is measured exactly like the built-in agent: the
// umwelt-el binary, given the trial's seeds, writes the same rows.
TEST(RunnerTest, ExternalAgentMeasuresLikeTheBuiltInOne) {
  const std::string spec =
      "ticks: 100 window: 50 repetitions: 2 arms { agent: AGENT_KIND_EL alpha "
      "{ values: [0, 0.5] } depth { values: [3] } }";
  const std::string built_in = TempDir("builtin"), external = TempDir("ext");
  RunOk(MakeSweep(spec), Options(built_in));
  const std::string cmd = absl::StrCat(
      UMWELT_EL_PATH,
      " --server {server} --session {session} --seed {agent_seed} --alpha "
      "{alpha} --depth {depth} --log-level error");
  SweepOptions options = Options(external);
  options.agent_cmd = cmd;
  const RunSummary summary = RunOk(MakeSweep(spec, cmd), options);
  EXPECT_EQ(summary.done, 4u);
  EXPECT_EQ(Rows(external, "trials.csv", {"wall_s", "memory"}),
            Rows(built_in, "trials.csv", {"wall_s", "memory"}));
  EXPECT_EQ(Rows(external, "windows.csv"), Rows(built_in, "windows.csv"));
  // An external agent's memory is not known.
  auto table = ReadTable(external + "/trials.csv", kTrialsHeader);
  ASSERT_TRUE(table.ok());
  EXPECT_EQ(table->rows[0][table->Column("memory")], "");
}

TEST(RunnerTest, PythonAgentIsSweptEndToEnd) {
  const std::string cmd = absl::StrCat(
      "/usr/bin/python3 ", UMWELT_SOURCE_DIR,
      "/agents/python/umwelt_agent.py --stubs ", UMWELT_PY_STUBS,
      " --server {server} --session {session} --seed {agent_seed} --alpha "
      "{alpha}");
  const Sweep sweep = MakeSweep(
      "ticks: 60 window: 30 arms { agent: AGENT_KIND_COMMAND label: "
      "\"python\" alpha { values: [0, 0.5] } }",
      cmd);
  const std::string dir = TempDir("python");
  SweepOptions options = Options(dir);
  options.agent_cmd = cmd;
  const RunSummary summary = RunOk(sweep, options);
  EXPECT_EQ(summary.done, 2u);
  auto table = ReadTable(dir + "/trials.csv", kTrialsHeader);
  ASSERT_TRUE(table.ok());
  ASSERT_EQ(table->rows.size(), 2u);
  for (const auto& row : table->rows) {
    EXPECT_EQ(row[table->Column("agent")], "python");
    EXPECT_EQ(row[table->Column("ticks")], "60");
  }
}

TEST(RunnerTest, AFailingAgentFailsItsTrialOnlyAndLeavesItResumable) {
  const std::string spec =
      "ticks: 20 arms { agent: AGENT_KIND_COMMAND alpha { values: [0, 1] } }";
  const std::string cmd =
      "sh -c 'if [ {alpha} = 1 ]; then echo no luck >&2; exit 3; fi; exec " +
      std::string(UMWELT_EL_PATH) +
      " --server {server} --session {session} --log-level error'";
  const std::string dir = TempDir("failing");
  SweepOptions options = Options(dir);
  options.agent_cmd = cmd;
  auto summary = RunSweep(MakeSweep(spec, cmd), options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->done, 1u);
  ASSERT_EQ(summary->failures.size(), 1u);
  EXPECT_EQ(summary->failures[0].trial, 1u);
  EXPECT_THAT(summary->failures[0].why, HasSubstr("exited with 3"));
  EXPECT_THAT(summary->failures[0].why, HasSubstr("no luck"));
  EXPECT_THAT(summary->failures[0].why, HasSubstr("logs/trial-1.log"));
  EXPECT_EQ(Rows(dir, "trials.csv").size(), 1u);
}

TEST(RunnerTest, AHangingAgentIsStoppedAtTheTrialTimeout) {
  const std::string spec =
      "ticks: 20 trial_timeout_s: 1 arms { agent: AGENT_KIND_COMMAND "
      "command: \"sleep 30\" }";
  SweepOptions options = Options(TempDir("hanging"));
  const absl::Time start = absl::Now();
  auto summary = RunSweep(MakeSweep(spec), options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_LT(absl::Now() - start, absl::Seconds(20));
  ASSERT_EQ(summary->failures.size(), 1u);
  EXPECT_THAT(summary->failures[0].why,
              HasSubstr("took longer than trial_timeout_s"));
}

void ExpectRecordedTrials(const Sweep& sweep, const std::string& dir);

// --record: one recording per trial, named by trial, that verifies, its
// experiments annotated with the agent's intentions, whichever transport
// drives the trials.
TEST(RunnerTest, RecordsEveryTrial) {
  const Sweep sweep = MakeSweep(
      "ticks: 40 arms { agent: AGENT_KIND_EL alpha { values: [0, 0.5] } }");
  for (TrialTransport transport :
       {TrialTransport::kBatched, TrialTransport::kPerTrial}) {
    const std::string dir = TempDir("record");
    SweepOptions options = Options(dir);
    options.record = true;
    options.transport = transport;
    RunOk(sweep, options);
    ExpectRecordedTrials(sweep, dir);
  }
  SweepOptions options = Options(TempDir("record"));
  options.record = true;
  options.server = "127.0.0.1:1";
  auto refused = RunSweep(sweep, options);
  ASSERT_FALSE(refused.ok());
  EXPECT_THAT(refused.status().message(), HasSubstr("--record-dir"));
}

void ExpectRecordedTrials(const Sweep& sweep, const std::string& dir) {
  for (int trial = 0; trial < 2; ++trial) {
    const std::string file =
        absl::StrCat(dir, "/recordings/trial-", trial, ".umwrec");
    auto reader = record::RecordingReader::OpenFile(file);
    ASSERT_TRUE(reader.ok()) << file << ": " << reader.status();
    EXPECT_EQ((*reader)->header().config().seed(), sweep.trials[trial].seed);
    auto sim = record::Resimulator::Create((*reader)->header());
    ASSERT_TRUE(sim.ok()) << sim.status();
    v1::RecordingEntry entry;
    bool ended = false;
    int annotated = 0, random = 0;
    while ((*reader)->Next(&entry)) {
      ASSERT_TRUE((*sim)->Apply(entry).ok());
      ended = ended || entry.has_end();
      if (!entry.has_tick()) continue;
      for (const v1::AgentEvent& e : entry.tick().events()) {
        if (!e.has_annotation()) continue;
        ++annotated;
        for (const v1::AnnotationValue& v : e.annotation().values()) {
          random += v.name() == "random" && v.value() == 1 ? 1 : 0;
        }
      }
    }
    EXPECT_TRUE((*reader)->status().ok()) << (*reader)->status();
    EXPECT_FALSE((*reader)->warning().has_value());
    EXPECT_TRUE(ended) << file;
    EXPECT_FALSE((*sim)->divergence().has_value());
    EXPECT_EQ((*sim)->ticks_checked(), 40u);
    EXPECT_EQ(annotated, 40) << file;
    // α = 0.5 picks about half its intentions at random, α = 0 none.
    EXPECT_EQ(random > 0, trial == 1) << file << ": " << random;
  }
}

TEST(RunnerTest, AnUnreachableServerIsAnError) {
  SweepOptions options = Options(TempDir("unreachable"));
  options.server = "127.0.0.1:1";
  auto summary = RunSweep(MakeSweep(), options);
  ASSERT_FALSE(summary.ok());
  EXPECT_THAT(summary.status().message(), HasSubstr("127.0.0.1:1"));
}

}  // namespace
}  // namespace umwelt::experiments
