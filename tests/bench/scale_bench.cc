// umwelt-scale-bench: sessions of many agents on a large generated maze,
// driven over a few batched streams, with umwelt-server in a process of
// its own so that its CPU time can be told from the clients'.
//
//   umwelt-scale-bench [--seconds 5] [--streams 4] [--server-bin PATH]
//
// 1. One lockstep session of 1000 enactive agents on a generated 256×256
//    maze: ticks per second, and the server's CPU time per tick and per
//    agent-tick (target: at most 1 ms per tick, so at least 1000 ticks a
//    second of 1000 agents on one core).
// 2. 64 lockstep sessions of 16 agents each, on the same maze: agent-ticks
//    per second and the server's CPU time per agent-tick.
// 3. One session of 64 scoped agents (δ = 8) on the same maze: what
//    percepts cost.
//
// Every request of a stream carries one experiment of each of its agents;
// the agents step, and turn every fifth tick.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "agents/harness/experiment_stream.h"
#include "client/connection.h"

extern char** environ;

namespace {

using umwelt::v1::ExperimentStreamRequest;
using umwelt::v1::ExperimentStreamResponse;

// umwelt-server as a child process on 127.0.0.1 with a free port.
class ServerProcess {
 public:
  ServerProcess(const std::string& bin) {
    int out[2];
    if (pipe(out) != 0) std::abort();
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, out[1], 1);
    posix_spawn_file_actions_addclose(&actions, out[0]);
    std::vector<std::string> args = {bin,
                                     "--listen",
                                     "127.0.0.1:0",
                                     "--no-record",
                                     "--log-level",
                                     "warn",
                                     "--max-agents-per-session",
                                     "1024",
                                     "--max-sessions",
                                     "1024",
                                     "--max-batch",
                                     "4096",
                                     "--max-message-bytes",
                                     "67108864",
                                     "--max-experiments-per-second",
                                     "0",
                                     "--tick-history",
                                     "64",
                                     "--max-tick-limit",
                                     "1099511627776"};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, bin.c_str(), &actions, nullptr, argv.data(),
                    environ) != 0) {
      std::fprintf(stderr, "umwelt-scale-bench: cannot start %s\n",
                   bin.c_str());
      std::exit(1);
    }
    posix_spawn_file_actions_destroy(&actions);
    close(out[1]);
    std::string line;
    char c;
    while (read(out[0], &c, 1) == 1 && c != '\n') line += c;
    close(out[0]);
    // "listening on 127.0.0.1:PORT"
    const size_t at = line.rfind(' ');
    if (line.rfind("listening on ", 0) != 0 || at == std::string::npos) {
      std::fprintf(stderr, "umwelt-scale-bench: the server said '%s'\n",
                   line.c_str());
      std::exit(1);
    }
    address_ = line.substr(at + 1);
  }
  ~ServerProcess() {
    kill(pid_, SIGTERM);
    int status = 0;
    waitpid(pid_, &status, 0);
  }
  const std::string& address() const { return address_; }

  // The server's CPU time so far (user + system), in seconds.
  double CpuSeconds() const {
    std::ifstream in(absl::StrCat("/proc/", pid_, "/stat"));
    std::string text((std::istreambuf_iterator<char>(in)),
                     std::istreambuf_iterator<char>());
    // Fields after the command name, which is in parentheses.
    const std::vector<std::string> fields =
        absl::StrSplit(text.substr(text.rfind(')') + 2), ' ');
    const double ticks = static_cast<double>(sysconf(_SC_CLK_TCK));
    return (std::stod(fields[11]) + std::stod(fields[12])) / ticks;
  }

 private:
  pid_t pid_ = 0;
  std::string address_;
};

struct Agent {
  umwelt::v1::JoinResponse join;
};

// What a scenario measured.
struct Figures {
  double ticks_per_s = 0;        // of one session
  double agent_ticks_per_s = 0;  // all sessions
  double server_us_per_agent_tick = 0;
  double server_ms_per_tick = 0;  // per session-tick
};

Figures RunScenario(const ServerProcess& server, int sessions,
                    int agents_per_session, double scope, int streams,
                    double seconds) {
  umwelt::client::ConnectOptions connect;
  connect.server = server.address();
  connect.timeout = absl::Seconds(60);
  auto conn = umwelt::client::Connection::Open(connect);
  if (!conn.ok()) {
    std::fprintf(stderr, "umwelt-scale-bench: %s\n",
                 conn.status().ToString().c_str());
    std::exit(1);
  }
  std::vector<Agent> agents;
  for (int s = 0; s < sessions; ++s) {
    umwelt::v1::SessionConfig config;
    auto* g = config.mutable_maze()->mutable_generated();
    g->set_width(256);
    g->set_height(256);
    g->set_seed(3);
    config.set_tick_limit(uint64_t{1} << 30);
    config.set_agents(static_cast<uint32_t>(agents_per_session));
    config.mutable_clock()->set_deadline_ms(600000);
    config.mutable_limits()->set_max_agents(
        static_cast<uint32_t>(agents_per_session));
    auto created = (*conn)->CreateSession(config);
    if (!created.ok()) {
      std::fprintf(stderr, "umwelt-scale-bench: %s\n",
                   created.status().ToString().c_str());
      std::exit(1);
    }
    for (int a = 0; a < agents_per_session; ++a) {
      umwelt::v1::JoinRequest join;
      join.set_session_id(created->session().session_id());
      if (scope > 0) join.mutable_body()->mutable_scoped()->set_scope(scope);
      auto joined = (*conn)->Join(join);
      if (!joined.ok()) {
        std::fprintf(stderr, "umwelt-scale-bench: %s\n",
                     joined.status().ToString().c_str());
        std::exit(1);
      }
      agents.push_back({*joined});
    }
  }
  // Agent k goes on stream k mod streams; every stream plays until time is
  // up, then stops at the same tick as the others (lockstep waits for all).
  std::atomic<uint64_t> stop_at{UINT64_MAX};
  std::vector<uint64_t> reached(static_cast<size_t>(streams), 0);
  const double cpu_begin = server.CpuSeconds();
  const absl::Time begin = absl::Now();
  std::vector<std::thread> threads;
  for (int st = 0; st < streams; ++st) {
    threads.emplace_back([&, st] {
      umwelt::harness::ExperimentStream stream((*conn)->agents(),
                                               absl::Hours(1));
      if (!stream.Started(absl::Seconds(10))) std::abort();
      ExperimentStreamRequest request;
      for (size_t k = static_cast<size_t>(st); k < agents.size();
           k += static_cast<size_t>(streams)) {
        auto* e = request.add_experiments();
        e->set_session_id(agents[k].join.session_id());
        e->set_agent_id(agents[k].join.agent_id());
        e->set_agent_token(agents[k].join.agent_token());
      }
      google::protobuf::Arena arena;
      for (uint64_t tick = 0;; ++tick) {
        if (tick == 0 || tick % 64 == 0) {
          if (absl::Now() - begin >= absl::Seconds(seconds) &&
              stop_at.load() == UINT64_MAX) {
            uint64_t expected = UINT64_MAX;
            stop_at.compare_exchange_strong(expected, tick + 64);
          }
        }
        if (tick >= stop_at.load()) {
          reached[static_cast<size_t>(st)] = tick;
          break;
        }
        for (auto& e : *request.mutable_experiments()) {
          e.set_tick(tick);
          e.set_seq(tick + 1);
          e.set_experiment(tick % 5 == 4 ? umwelt::v1::EXPERIMENT_TYPE_TURN_LEFT
                                         : umwelt::v1::EXPERIMENT_TYPE_STEP);
        }
        arena.Reset();
        auto* response =
            google::protobuf::Arena::CreateMessage<ExperimentStreamResponse>(
                &arena);
        if (!stream.Write(request, absl::Seconds(60)) ||
            stream.Read(response, absl::Seconds(60), nullptr) !=
                umwelt::harness::ExperimentStream::ReadOutcome::kMessage) {
          std::fprintf(stderr, "umwelt-scale-bench: the stream broke\n");
          std::exit(1);
        }
        for (const auto& o : response->outcomes()) {
          if (o.has_error()) {
            std::fprintf(stderr, "umwelt-scale-bench: %s\n",
                         o.error().message().c_str());
            std::exit(1);
          }
        }
      }
      stream.Finish(umwelt::harness::ExperimentStream::End::kOrderly,
                    absl::Seconds(10));
    });
  }
  for (auto& t : threads) t.join();
  const double wall = absl::ToDoubleSeconds(absl::Now() - begin);
  const double cpu = server.CpuSeconds() - cpu_begin;
  const double ticks = static_cast<double>(reached[0]);
  const double agent_ticks = ticks * static_cast<double>(agents.size());
  for (const Agent& a : agents) {
    (void)(*conn)->CloseSession(a.join.session_id());
  }
  Figures f;
  f.ticks_per_s = ticks / wall;
  f.agent_ticks_per_s = agent_ticks / wall;
  f.server_us_per_agent_tick = cpu / agent_ticks * 1e6;
  f.server_ms_per_tick = cpu / (ticks * sessions) * 1e3;
  return f;
}

std::string SiblingBinary(const char* argv0, const std::string& name) {
  std::string self = argv0;
  const size_t slash = self.rfind('/');
  return slash == std::string::npos ? name : self.substr(0, slash + 1) + name;
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 5;
  int streams = 4;
  std::string server_bin = SiblingBinary(argv[0], "umwelt-server");
  CLI::App app{"umwelt-scale-bench: many agents in one session, many sessions"};
  app.add_option("--seconds", seconds, "duration of each measurement")
      ->check(CLI::Range(0.5, 600.0));
  app.add_option("--streams", streams, "batched streams driving the agents")
      ->check(CLI::Range(1, 64));
  app.add_option("--server-bin", server_bin, "the umwelt-server to measure")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  ServerProcess server(server_bin);
  const Figures one = RunScenario(server, 1, 1000, 0, streams, seconds);
  const Figures many = RunScenario(server, 64, 16, 0, streams, seconds);
  const Figures scoped = RunScenario(server, 1, 64, 8, streams, seconds);
  std::printf(
      "umwelt-scale-bench: %.1f s per measurement, %d streams, %d "
      "cores, generated 256x256 maze\n",
      seconds, streams, static_cast<int>(std::thread::hardware_concurrency()));
  std::printf("%-58s %10.0f ticks/s  %10.0f agent-ticks/s\n",
              "1 session x 1000 enactive agents", one.ticks_per_s,
              one.agent_ticks_per_s);
  std::printf(
      "%-58s %10.3f ms/tick   %10.3f us/agent-tick   (target <= 1 "
      "ms/tick)\n",
      "  server CPU", one.server_ms_per_tick, one.server_us_per_agent_tick);
  std::printf("%-58s %10.0f ticks/s  %10.0f agent-ticks/s\n",
              "64 sessions x 16 enactive agents", many.ticks_per_s,
              many.agent_ticks_per_s);
  std::printf("%-58s %10.3f ms/tick   %10.3f us/agent-tick\n", "  server CPU",
              many.server_ms_per_tick, many.server_us_per_agent_tick);
  std::printf("%-58s %10.0f ticks/s  %10.0f agent-ticks/s\n",
              "1 session x 64 scoped agents (scope 8)", scoped.ticks_per_s,
              scoped.agent_ticks_per_s);
  std::printf("%-58s %10.3f ms/tick   %10.3f us/agent-tick\n", "  server CPU",
              scoped.server_ms_per_tick, scoped.server_us_per_agent_tick);
  return 0;
}
