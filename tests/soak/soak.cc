// umwelt-soak: a bounded soak and load test of umwelt-server.
//
// Starts an umwelt-server on 127.0.0.1 (recording every session), creates
// --sessions sessions of --agents agents, half lockstep and half realtime,
// and plays them for --seconds from a few batched ExperimentStreams, while
//   - agents leave and new ones join (churn),
//   - streams are broken mid-batch and the batch is re-sent on a new one
//     (reconnection: the server answers repeats, never applies them twice),
//   - watchers attach to random sessions and detach.
// Then closes every session, verifies every recording (re-simulated, every
// state hash compared) and stops the server. Prints agent-ticks per
// second, p50/p99 latency, errors by kind, the server's RSS and open file
// descriptors sampled through the run, and the recordings verified.
// Exit 0 when there was no unexpected error, every recording verifies and
// neither RSS nor file descriptors kept growing (the bounds below); 1
// otherwise.
//
//   umwelt-soak --server-bin build/bin/umwelt-server [--seconds 60]
//               [--sessions 256] [--agents 4] [--dir DIR]
//
// Short form (CI, deploy/run-tests.sh): --seconds 60. Long form (on
// demand, deploy/soak.sh): --seconds 1800.
#include <dirent.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "grpcpp/grpcpp.h"
#include "server/record/recording.h"
#include "server/record/resimulator.h"
#include "tests/child_process.h"
#include "umwelt/v1/umwelt.grpc.pb.h"

namespace {

namespace v1 = umwelt::v1;
using Clock = std::chrono::steady_clock;

// Ticks the server keeps for late watchers (--tick-history).
constexpr int kTickHistory = 256;

double Seconds(Clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

std::chrono::system_clock::time_point Deadline(double seconds) {
  return std::chrono::system_clock::now() +
         std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000));
}

// A call that may take `seconds`, and waits for the channel to connect
// within them: a client connection that drops and comes back (seen once
// in a warm-up, on a loaded machine) is the client's weather, not the
// server's error; a server that does not answer in time still is one.
void Bound(grpc::ClientContext* ctx, double seconds) {
  ctx->set_deadline(Deadline(seconds));
  ctx->set_wait_for_ready(true);
}

// ---------------------------------------------------------------------------
// The server process.

struct ServerProcess {
  pid_t pid = -1;
  std::string address;

  bool Start(const std::string& bin, const std::string& dir, int max_sessions) {
    const std::string out = dir + "/server.out";
    const std::string log = dir + "/server.log";
    const pid_t soak = getpid();
    pid = fork();
    if (pid < 0) return false;
    if (pid == 0) {
      umwelt::test_child::EndWithTest(soak);
      if (!freopen(out.c_str(), "w", stdout)) _exit(127);
      if (!freopen(log.c_str(), "w", stderr)) _exit(127);
      const std::string rec = dir + "/recordings";
      const std::string sessions = std::to_string(max_sessions);
      const std::string history = std::to_string(kTickHistory);
      execl(bin.c_str(), bin.c_str(), "--listen", "127.0.0.1:0", "--record-dir",
            rec.c_str(), "--max-sessions", sessions.c_str(),
            "--max-experiments-per-second", "0", "--tick-history",
            history.c_str(), "--log-level", "warn",
            static_cast<char*>(nullptr));
      _exit(127);
    }
    // "listening on ADDRESS" on stdout (a sanitizer build on a busy
    // machine takes a while).
    const auto limit = Clock::now() + std::chrono::seconds(120);
    while (Clock::now() < limit) {
      std::ifstream in(out);
      std::string line;
      if (std::getline(in, line) && line.rfind("listening on ", 0) == 0) {
        address = line.substr(13);
        return true;
      }
      int status = 0;
      if (waitpid(pid, &status, WNOHANG) == pid) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    kill(pid, SIGKILL);
    waitpid(pid, nullptr, 0);
    pid = -1;
    return false;
  }

  // RSS in kB and open file descriptors, from /proc.
  std::pair<long, int> Usage() const {
    long rss = -1;
    std::ifstream status(absl::StrCat("/proc/", pid, "/status"));
    std::string line;
    while (std::getline(status, line)) {
      if (line.rfind("VmRSS:", 0) == 0) rss = std::atol(line.c_str() + 6);
    }
    int fds = 0;
    if (DIR* d = opendir(absl::StrCat("/proc/", pid, "/fd").c_str())) {
      while (dirent* e = readdir(d)) {
        if (e->d_name[0] != '.') ++fds;
      }
      closedir(d);
    }
    return {rss, fds};
  }

  int Stop() {
    if (pid <= 0) return -1;
    kill(pid, SIGTERM);
    int status = 0;
    const auto limit = Clock::now() + std::chrono::seconds(30);
    while (waitpid(pid, &status, WNOHANG) != pid) {
      if (Clock::now() > limit) {
        kill(pid, SIGKILL);
        waitpid(pid, &status, 0);
        return -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    pid = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
};

// ---------------------------------------------------------------------------
// Counters shared by the threads.

struct Stats {
  std::atomic<uint64_t> agent_ticks{0};  // results received
  std::atomic<uint64_t> batches{0};
  std::atomic<uint64_t> joins{0}, leaves{0}, reconnects{0}, repeats{0};
  std::atomic<uint64_t> watches{0}, watch_messages{0};
  std::atomic<uint64_t> late{0};  // realtime: the tick had resolved
  std::mutex mu;
  std::map<std::string, uint64_t> errors;  // unexpected, by what
  std::vector<double> lockstep_ms, realtime_ms;

  void Error(const std::string& what) {
    std::lock_guard<std::mutex> lock(mu);
    if (++errors[what] <= 3)
      std::fprintf(stderr, "umwelt-soak: %s\n", what.c_str());
  }
};

struct Agent {
  std::string id, token;
  uint64_t next_tick = 0, seq = 0;
};

struct SoakSession {
  std::string id;
  bool realtime = false;
  uint32_t joined = 0;  // agents ever joined (max_agents counts them)
  std::vector<Agent> agents;
};

constexpr uint32_t kMaxAgents = 16;

// ---------------------------------------------------------------------------
// A worker plays its sessions over one ExperimentStream at a time.

class Worker {
 public:
  Worker(std::shared_ptr<grpc::Channel> channel, std::vector<SoakSession*> own,
         Stats* stats, uint32_t seed)
      : channel_(std::move(channel)),
        agents_(v1::AgentService::NewStub(channel_)),
        sessions_(v1::SessionService::NewStub(channel_)),
        own_(std::move(own)),
        stats_(stats),
        rng_(seed) {}

  void Run(const std::atomic<bool>* stop) {
    auto next_churn = Clock::now() + Jitter(1.0);
    auto next_reconnect = Clock::now() + Jitter(3.0);
    Open();
    while (!stop->load()) {
      if (Clock::now() >= next_churn) {
        Churn();
        next_churn = Clock::now() + Jitter(1.0);
      }
      const bool reconnect = Clock::now() >= next_reconnect;
      if (reconnect) next_reconnect = Clock::now() + Jitter(3.0);
      if (!Batch(reconnect)) {
        // A broken stream: open another and go on.
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        Open();
      }
    }
    Close();
  }

 private:
  std::chrono::milliseconds Jitter(double mean_s) {
    std::uniform_real_distribution<double> d(0.5 * mean_s, 1.5 * mean_s);
    return std::chrono::milliseconds(static_cast<int64_t>(d(rng_) * 1000));
  }

  void Open() {
    ctx_ = std::make_unique<grpc::ClientContext>();
    stream_ = agents_->ExperimentStream(ctx_.get());
  }
  void Close() {
    if (!stream_) return;
    stream_->WritesDone();
    const grpc::Status s = stream_->Finish();
    if (!s.ok()) stats_->Error(absl::StrCat("stream end: ", s.error_message()));
    stream_.reset();
  }

  // One experiment for every agent, sent; the answers read. With
  // `reconnect`, the stream is broken once the batch is sent and the same
  // batch re-sent on a new one (every experiment then is a repeat or still
  // pending, and is answered once).
  bool Batch(bool reconnect) {
    v1::ExperimentStreamRequest req;
    std::vector<std::pair<SoakSession*, Agent*>> who;
    for (SoakSession* s : own_) {
      for (Agent& a : s->agents) {
        auto* e = req.add_experiments();
        e->set_session_id(s->id);
        e->set_agent_id(a.id);
        e->set_agent_token(a.token);
        e->set_tick(a.next_tick);
        e->set_seq(a.seq + 1);
        e->set_experiment(
            static_cast<v1::ExperimentType>(1 + (a.next_tick + a.seq) % 3));
        who.emplace_back(s, &a);
      }
    }
    if (who.empty()) return true;
    const auto start = Clock::now();
    if (!stream_->Write(req)) return false;
    if (reconnect) {
      ctx_->TryCancel();
      stream_->Finish();
      ++stats_->reconnects;
      Open();
      if (!stream_->Write(req)) return false;
    }
    v1::ExperimentStreamResponse resp;
    if (!stream_->Read(&resp)) return false;
    const double ms = Seconds(Clock::now() - start) * 1000;
    ++stats_->batches;
    if (resp.outcomes_size() != static_cast<int>(who.size())) {
      stats_->Error("a response with the wrong number of outcomes");
      return true;
    }
    bool realtime = false;
    for (size_t i = 0; i < who.size(); ++i) {
      auto& [s, a] = who[i];
      realtime = s->realtime;
      const auto& o = resp.outcomes(static_cast<int>(i));
      if (o.has_result()) {
        if (o.result().tick() != a->next_tick ||
            o.result().seq() != a->seq + 1) {
          stats_->Error("a result for another experiment");
        }
        ++stats_->agent_ticks;
        a->next_tick = o.result().tick() + 1;
        a->seq = o.result().seq();
        continue;
      }
      const auto& err = o.error();
      if (s->realtime &&
          err.code() ==
              static_cast<int>(grpc::StatusCode::FAILED_PRECONDITION) &&
          err.message().find("already resolved") != std::string::npos) {
        ++stats_->late;  // the realtime clock went on without it
        Resync(*s, *a);
        continue;
      }
      stats_->Error(absl::StrCat("experiment: code ", err.code(), " ",
                                 err.message().substr(0, 120)));
      Resync(*s, *a);
    }
    std::lock_guard<std::mutex> lock(stats_->mu);
    (realtime ? stats_->realtime_ms : stats_->lockstep_ms).push_back(ms);
    return true;
  }

  void Resync(SoakSession& s, Agent& a) {
    grpc::ClientContext ctx;
    Bound(&ctx, 10);
    v1::GetSessionRequest req;
    req.set_session_id(s.id);
    v1::GetSessionResponse resp;
    if (auto st = sessions_->GetSession(&ctx, req, &resp); !st.ok()) {
      stats_->Error(absl::StrCat("GetSession: ", st.error_message()));
      return;
    }
    a.next_tick = resp.session().tick();
    ++a.seq;  // the next seq must be greater than any sent
  }

  // An agent of a random session leaves and a new one joins in its place.
  void Churn() {
    std::vector<SoakSession*> open;
    for (auto* s : own_) {
      if (s->joined < kMaxAgents && !s->agents.empty()) open.push_back(s);
    }
    if (open.empty()) return;
    SoakSession& s = *open[rng_() % open.size()];
    const size_t k = rng_() % s.agents.size();
    {
      grpc::ClientContext ctx;
      Bound(&ctx, 10);
      v1::LeaveRequest req;
      req.set_session_id(s.id);
      req.set_agent_id(s.agents[k].id);
      req.set_agent_token(s.agents[k].token);
      v1::LeaveResponse resp;
      if (auto st = agents_->Leave(&ctx, req, &resp); !st.ok()) {
        stats_->Error(absl::StrCat("Leave: ", st.error_message()));
        return;
      }
      ++stats_->leaves;
    }
    s.agents.erase(s.agents.begin() + static_cast<long>(k));
    grpc::ClientContext ctx;
    Bound(&ctx, 10);
    v1::JoinRequest req;
    req.set_session_id(s.id);
    req.set_name("soak churn");
    v1::JoinResponse resp;
    if (auto st = agents_->Join(&ctx, req, &resp); !st.ok()) {
      stats_->Error(absl::StrCat("Join: ", st.error_message()));
      return;
    }
    ++s.joined;
    ++stats_->joins;
    s.agents.push_back(
        {resp.agent_id(), resp.agent_token(), resp.next_tick(), 0});
  }

  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::AgentService::Stub> agents_;
  std::unique_ptr<v1::SessionService::Stub> sessions_;
  std::vector<SoakSession*> own_;
  Stats* stats_;
  std::mt19937 rng_;
  std::unique_ptr<grpc::ClientContext> ctx_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::ExperimentStreamRequest,
                                           v1::ExperimentStreamResponse>>
      stream_;
};

// Watchers attach to a random session, read for a while, and detach (by
// the deadline running out, or by cancelling).
void Watch(std::shared_ptr<grpc::Channel> channel,
           const std::vector<std::string>* ids, Stats* stats,
           const std::atomic<bool>* stop, uint32_t seed) {
  auto stub = v1::SessionService::NewStub(channel);
  std::mt19937 rng(seed);
  while (!stop->load()) {
    grpc::ClientContext ctx;
    const double for_s = 0.2 + (rng() % 1000) / 1000.0;
    Bound(&ctx, for_s);
    v1::StreamTicksRequest req;
    req.set_session_id((*ids)[rng() % ids->size()]);
    auto reader = stub->StreamTicks(&ctx, req);
    ++stats->watches;
    const uint64_t cancel_after = rng() % 2 == 0 ? 0 : 1 + rng() % 50;
    v1::StreamTicksResponse msg;
    uint64_t n = 0;
    while (reader->Read(&msg)) {
      ++n;
      if (n == cancel_after) ctx.TryCancel();
    }
    stats->watch_messages += n;
    const grpc::Status s = reader->Finish();
    if (!s.ok() && s.error_code() != grpc::StatusCode::DEADLINE_EXCEEDED &&
        s.error_code() != grpc::StatusCode::CANCELLED) {
      stats->Error(absl::StrCat("StreamTicks: ", s.error_message()));
    }
  }
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * v.size()))];
}

// Re-simulates a recording: "" when every state hash matches, else why not.
std::string Verify(const std::string& path, uint64_t* ticks) {
  namespace record = umwelt::record;
  auto reader = record::RecordingReader::OpenFile(path);
  if (!reader.ok()) return std::string(reader.status().message());
  auto sim = record::Resimulator::Create((*reader)->header());
  if (!sim.ok()) return std::string(sim.status().message());
  v1::RecordingEntry entry;
  while ((*reader)->Next(&entry)) {
    if (auto s = (*sim)->Apply(entry); !s.ok()) return std::string(s.message());
    if (const auto& d = (*sim)->divergence()) {
      return absl::StrCat("diverges at tick ", d->tick, ": ", d->what);
    }
  }
  if (!(*reader)->status().ok()) {
    return std::string((*reader)->status().message());
  }
  if ((*reader)->warning()) return *(*reader)->warning();
  *ticks = (*sim)->ticks_checked();
  return "";
}

}  // namespace

int main(int argc, char** argv) {
  std::string server_bin;
  std::string dir;
  double seconds = 60;
  int sessions_n = 256;
  int agents_n = 4;
  int workers_n = 4;
  int watchers_n = 2;
  uint32_t period_ms = 50;
  CLI::App app{"umwelt-soak: a bounded soak and load test of umwelt-server"};
  app.add_option("--server-bin", server_bin, "the umwelt-server to start")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--dir", dir,
                 "where the server's recordings and log go (default: a new "
                 "directory in /tmp, removed when everything passed)");
  app.add_option("--seconds", seconds, "how long the load runs")
      ->check(CLI::Range(5.0, 7200.0))
      ->capture_default_str();
  app.add_option("--sessions", sessions_n, "sessions, half of them realtime")
      ->check(CLI::Range(2, 1000))
      ->capture_default_str();
  app.add_option("--agents", agents_n, "agents per session")
      ->check(CLI::Range(1, 8))
      ->capture_default_str();
  app.add_option("--workers", workers_n,
                 "client threads per clock mode, one stream each")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  app.add_option("--watchers", watchers_n, "watcher threads")
      ->check(CLI::Range(0, 64))
      ->capture_default_str();
  app.add_option("--period-ms", period_ms, "the realtime sessions' period")
      ->check(CLI::Range(1u, 10000u))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  bool own_dir = false;
  if (dir.empty()) {
    std::string tmpl = "/tmp/umwelt-soak-XXXXXX";
    if (mkdtemp(tmpl.data()) == nullptr) return 1;
    dir = tmpl;
    own_dir = true;
  } else if (std::error_code ec;
             !std::filesystem::create_directories(dir, ec) && ec) {
    std::fprintf(stderr, "umwelt-soak: cannot create --dir %s: %s\n",
                 dir.c_str(), ec.message().c_str());
    return 2;
  }

  ServerProcess server;
  if (!server.Start(server_bin, dir, sessions_n + 16)) {
    std::fprintf(stderr, "umwelt-soak: the server did not start (see %s)\n",
                 dir.c_str());
    return 1;
  }
  // The load comes second to the server it loads: its agents would run on
  // other machines, not take the CPU from the server's own threads (its
  // recorder's writer runs at nice 5). Threads started from here on inherit
  // this; the server, forked before, keeps its priority. Best effort.
  (void)setpriority(PRIO_PROCESS, 0, 10);
  std::printf(
      "umwelt-soak: server %s (pid %d), %d sessions x %d agents, "
      "%.0f s, recordings in %s/recordings\n",
      server.address.c_str(), server.pid, sessions_n, agents_n, seconds,
      dir.c_str());
  std::fflush(stdout);
  Stats stats;
  const auto t0 = Clock::now();

  // Several client connections: one per worker and watcher.
  auto channel = [&](int i) {
    grpc::ChannelArguments args;
    args.SetInt("umwelt.soak.connection", i);
    return grpc::CreateCustomChannel(server.address,
                                     grpc::InsecureChannelCredentials(), args);
  };
  auto admin = v1::SessionService::NewStub(channel(-1));
  auto joiner = v1::AgentService::NewStub(channel(-1));
  std::vector<std::unique_ptr<SoakSession>> sessions;
  std::vector<std::string> ids;
  for (int i = 0; i < sessions_n; ++i) {
    auto s = std::make_unique<SoakSession>();
    s->realtime = i % 2 == 1;
    v1::CreateSessionRequest req;
    auto* c = req.mutable_config();
    c->set_name(absl::StrCat("soak-", i));
    c->set_seed(1000 + i);
    c->set_agents(agents_n);
    c->set_tick_limit(10'000'000);
    c->set_keyframe_interval(500);
    c->mutable_limits()->set_max_agents(kMaxAgents);
    if (s->realtime) {
      c->mutable_clock()->set_mode(v1::CLOCK_MODE_REALTIME);
      c->mutable_clock()->set_period_ms(period_ms);
    } else {
      c->mutable_clock()->set_mode(v1::CLOCK_MODE_LOCKSTEP);
      // Long enough that no tick resolves without an agent that is only
      // slow (a session's first tick opens when its agents have joined,
      // before the load starts): a late experiment here is an error.
      c->mutable_clock()->set_deadline_ms(60000);
    }
    grpc::ClientContext ctx;
    Bound(&ctx, 10);
    v1::CreateSessionResponse resp;
    if (auto st = admin->CreateSession(&ctx, req, &resp); !st.ok()) {
      std::fprintf(stderr, "umwelt-soak: CreateSession: %s\n",
                   st.error_message().c_str());
      server.Stop();
      return 1;
    }
    s->id = resp.session().session_id();
    for (int a = 0; a < agents_n; ++a) {
      grpc::ClientContext jctx;
      Bound(&jctx, 10);
      v1::JoinRequest j;
      j.set_session_id(s->id);
      if (a % 2 == 1) j.mutable_body()->mutable_scoped()->set_scope(3);
      v1::JoinResponse jr;
      if (auto st = joiner->Join(&jctx, j, &jr); !st.ok()) {
        std::fprintf(stderr, "umwelt-soak: Join: %s\n",
                     st.error_message().c_str());
        server.Stop();
        return 1;
      }
      s->agents.push_back({jr.agent_id(), jr.agent_token(), jr.next_tick(), 0});
      ++s->joined;
    }
    ids.push_back(s->id);
    sessions.push_back(std::move(s));
  }
  std::printf("created %d sessions and joined %d agents in %.1f s\n",
              sessions_n, sessions_n * agents_n, Seconds(Clock::now() - t0));

  std::atomic<bool> stop{false};
  std::vector<std::unique_ptr<Worker>> workers;
  for (int mode = 0; mode < 2; ++mode) {
    for (int w = 0; w < workers_n; ++w) {
      std::vector<SoakSession*> own;
      for (size_t i = 0; i < sessions.size(); ++i) {
        if (sessions[i]->realtime == (mode == 1) &&
            (i / 2) % workers_n == static_cast<size_t>(w)) {
          own.push_back(sessions[i].get());
        }
      }
      workers.push_back(std::make_unique<Worker>(
          channel(mode * workers_n + w), std::move(own), &stats,
          static_cast<uint32_t>(17 + mode * 100 + w)));
    }
  }
  const auto load_start = Clock::now();
  std::vector<std::thread> threads;
  for (auto& w : workers) {
    threads.emplace_back([&stop, w = w.get()] { w->Run(&stop); });
  }
  for (int i = 0; i < watchers_n; ++i) {
    threads.emplace_back(Watch, channel(1000 + i), &ids, &stats, &stop,
                         static_cast<uint32_t>(99 + i));
  }

  // Samples of the server's RSS and descriptors: the first after a warm-up
  // (every stream open, and the tick histories full: a realtime session
  // takes kTickHistory periods to fill its own, 12.8 s at 50 ms), then
  // every tenth.
  struct Sample {
    double t;
    long rss_kb;
    int fds;
    uint64_t agent_ticks;
  };
  std::vector<Sample> samples;
  const double warmup = std::min(
      seconds / 3, std::max(10.0, kTickHistory * period_ms / 1000.0 + 2));
  const double step = std::max(1.0, seconds / 10);
  double next_sample = warmup;
  while (true) {
    const double t = Seconds(Clock::now() - load_start);
    if (t >= seconds) break;
    if (t >= next_sample) {
      auto [rss, fds] = server.Usage();
      samples.push_back({t, rss, fds, stats.agent_ticks.load()});
      std::printf(
          "  t=%6.1f s  server RSS %7ld kB  fds %4d  agent-ticks %llu\n", t,
          rss, fds, static_cast<unsigned long long>(stats.agent_ticks.load()));
      std::fflush(stdout);
      next_sample += step;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  {
    auto [rss, fds] = server.Usage();
    samples.push_back({Seconds(Clock::now() - load_start), rss, fds,
                       stats.agent_ticks.load()});
  }
  stop = true;
  for (auto& t : threads) t.join();
  const double load_s = Seconds(Clock::now() - load_start);

  // Close every session; wait for the recordings to complete.
  for (const auto& id : ids) {
    grpc::ClientContext ctx;
    Bound(&ctx, 10);
    v1::CloseSessionRequest req;
    req.set_session_id(id);
    v1::CloseSessionResponse resp;
    if (auto st = admin->CloseSession(&ctx, req, &resp); !st.ok()) {
      stats.Error(absl::StrCat("CloseSession: ", st.error_message()));
    }
  }
  std::vector<std::string> files;
  const auto wait_limit = Clock::now() + std::chrono::seconds(120);
  for (const auto& id : ids) {
    while (true) {
      grpc::ClientContext ctx;
      Bound(&ctx, 10);
      v1::GetSessionRequest req;
      req.set_session_id(id);
      v1::GetSessionResponse resp;
      auto st = admin->GetSession(&ctx, req, &resp);
      if (!st.ok()) {
        stats.Error(absl::StrCat("GetSession: ", st.error_message()));
        break;
      }
      const auto& r = resp.session().recording();
      if (r.state() == v1::RecordingStatus::STATE_COMPLETE) {
        files.push_back(absl::StrCat(dir, "/recordings/", r.name()));
        break;
      }
      if (r.state() != v1::RecordingStatus::STATE_RECORDING ||
          Clock::now() > wait_limit) {
        stats.Error(
            absl::StrCat("recording of ", id, ": ", r.ShortDebugString()));
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  auto [end_rss, end_fds] = server.Usage();
  const int server_exit = server.Stop();

  uint64_t verified = 0, verified_ticks = 0;
  std::vector<std::string> bad;
  for (const auto& f : files) {
    uint64_t ticks = 0;
    const std::string why = Verify(f, &ticks);
    if (why.empty()) {
      ++verified;
      verified_ticks += ticks;
    } else {
      bad.push_back(absl::StrCat(f, ": ", why));
    }
  }

  const Sample& first = samples.front();
  const Sample& last = samples.back();
  const double rate =
      (last.agent_ticks - first.agent_ticks) / std::max(1e-9, last.t - first.t);
  std::printf(
      "\numwelt-soak: %.0f s of load, %d sessions (%d lockstep, %d "
      "realtime at %u ms) x %d agents\n",
      load_s, sessions_n, sessions_n - sessions_n / 2, sessions_n / 2,
      period_ms, agents_n);
  std::printf(
      "agent-ticks: %llu, %.0f per second (steady state, after the "
      "warm-up)\n",
      static_cast<unsigned long long>(stats.agent_ticks.load()), rate);
  std::printf(
      "batch latency, lockstep (send to results): p50 %.2f ms, p99 "
      "%.2f ms over %zu batches\n",
      Percentile(stats.lockstep_ms, 0.5), Percentile(stats.lockstep_ms, 0.99),
      stats.lockstep_ms.size());
  std::printf(
      "batch latency, realtime (includes the wait for the clock): "
      "p50 %.2f ms, p99 %.2f ms over %zu batches\n",
      Percentile(stats.realtime_ms, 0.5), Percentile(stats.realtime_ms, 0.99),
      stats.realtime_ms.size());
  std::printf(
      "provoked: %llu leaves, %llu joins, %llu broken streams "
      "re-sent, %llu watches (%llu messages); realtime experiments "
      "late for their tick: %llu\n",
      static_cast<unsigned long long>(stats.leaves.load()),
      static_cast<unsigned long long>(stats.joins.load()),
      static_cast<unsigned long long>(stats.reconnects.load()),
      static_cast<unsigned long long>(stats.watches.load()),
      static_cast<unsigned long long>(stats.watch_messages.load()),
      static_cast<unsigned long long>(stats.late.load()));
  uint64_t errors = 0;
  for (const auto& [what, n] : stats.errors) errors += n;
  std::printf("unexpected errors: %llu\n",
              static_cast<unsigned long long>(errors));
  for (const auto& [what, n] : stats.errors) {
    std::printf("  %6llu x %s\n", static_cast<unsigned long long>(n),
                what.c_str());
  }
  std::printf(
      "server RSS: %ld kB after the warm-up (t=%.0f s), %ld kB at the "
      "end of the load, %ld kB once every session closed\n",
      first.rss_kb, first.t, last.rss_kb, end_rss);
  std::printf(
      "server open fds: %d after the warm-up, %d at the end of the "
      "load, %d once every session closed\n",
      first.fds, last.fds, end_fds);
  std::printf(
      "recordings: %llu of %d verify (%llu ticks re-simulated, every "
      "state hash identical)\n",
      static_cast<unsigned long long>(verified), sessions_n,
      static_cast<unsigned long long>(verified_ticks));
  for (const auto& b : bad) std::printf("  FAILS: %s\n", b.c_str());
  std::printf("server exit status after SIGTERM: %d\n", server_exit);

  // No leak: descriptors within a few of the warm-up's (connections come
  // and go). Memory fills for minutes after the warm-up before it levels
  // off (malloc's arenas and the recorder's queues reach their peaks; in
  // a 30 min run 98 MB at 15 s, 210 MB at 15 min, 214 MB at the end), so
  // a leak is growth that goes on: the second half of the load may add at
  // most half what the first half added, plus 8 MB; and the end stays
  // within twice the warm-up's RSS plus 64 MB.
  const bool fds_flat = last.fds <= first.fds + 8;
  const double mid_t = (first.t + last.t) / 2;
  const Sample& mid = *std::min_element(
      samples.begin(), samples.end(), [&](const Sample& a, const Sample& b) {
        return std::abs(a.t - mid_t) < std::abs(b.t - mid_t);
      });
  const long first_half_kb = mid.rss_kb - first.rss_kb;
  const long second_half_kb = last.rss_kb - mid.rss_kb;
  std::printf(
      "server RSS growth: %+ld kB from t=%.0f s to t=%.0f s, %+ld kB from "
      "there to the end\n",
      first_half_kb, first.t, mid.t, second_half_kb);
  const bool rss_flat =
      second_half_kb <= std::max(0L, first_half_kb) / 2 + 8 * 1024 &&
      last.rss_kb <= first.rss_kb * 2 + 64 * 1024;
  if (!fds_flat) std::printf("FAIL: open fds grew\n");
  if (!rss_flat) std::printf("FAIL: RSS grew\n");
  const bool pass = errors == 0 && bad.empty() &&
                    verified == static_cast<uint64_t>(sessions_n) && fds_flat &&
                    rss_flat && server_exit == 0 && stats.agent_ticks > 0;
  std::printf("umwelt-soak: %s\n", pass ? "PASS" : "FAIL");
  if (pass && own_dir) {
    if (std::system(absl::StrCat("rm -rf '", dir, "'").c_str()) != 0) {
      std::printf("umwelt-soak: could not remove %s\n", dir.c_str());
    }
  }
  return pass ? 0 : 1;
}
