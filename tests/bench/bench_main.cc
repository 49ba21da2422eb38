// umwelt-bench: how fast the world and the server are, as ratios measured
// in one run on this machine.
//
//   umwelt-bench [--seconds 5] [--agents 64] [--pipelined-agents 1024]
//                [--depth 2] [--tick-history N]
//
// 1. World ticks per second in-process (World::Step, one agent, paper-8x10).
// 2. A plain gRPC ping-pong on a bidirectional stream (a generic echo
//    service, same payload size), and one agent in lockstep over
//    ExperimentStream: the ratio should be at least 0.8.
// 3. One ExperimentStream driving --agents agents in as many sessions, one
//    batched request per tick; then --pipelined-agents agents in --depth
//    groups, each group's request in flight at once (as the sweep runner
//    drives a server): agent-ticks per second against the single-agent
//    rate (target: at least 50 times).
// 4. The process's CPU time per agent-tick (client and server together)
//    in each stream run: what batching saves when the machine is busy.
// 5. Both batched runs again with every experiment annotated (an EL
//    agent's intention: a label and four numbers), in the same rounds:
//    what annotations cost the server, as a ratio of agent-ticks per
//    second with them to without.
//
// Rates are the best of 10 interleaved rounds; ratios are the median of the
// rounds' ratios (and the ratio of the best rates, in parentheses).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <tuple>
#include <type_traits>
#include <vector>

#include "CLI/CLI.hpp"
#include "google/protobuf/arena.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/generic/async_generic_service.h"
#include "grpcpp/generic/generic_stub.h"
#include "grpcpp/security/credentials.h"
#include "grpcpp/security/server_credentials.h"
#include "grpcpp/server_builder.h"
#include "server/service/server.h"
#include "spdlog/spdlog.h"
#include "umwelt/v1/umwelt.grpc.pb.h"
#include "world/world.h"

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

// CPU time of the whole process (client and server threads), in seconds.
double CpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) +
         static_cast<double>(ts.tv_nsec) * 1e-9;
}

// A stream run's wall and CPU time, from Start to Stop, and its deadline.
class Stopwatch {
 public:
  explicit Stopwatch(double seconds) : seconds_(seconds) {}
  // Before the call starts.
  void SetDeadline(grpc::ClientContext* ctx) const {
    ctx->set_deadline(std::chrono::system_clock::now() +
                      std::chrono::seconds(static_cast<int>(seconds_) + 30));
  }
  void Start() {
    cpu_begin_ = CpuSeconds();
    begin_ = Clock::now();
  }
  void Stop() {
    end_ = Clock::now();
    cpu_end_ = CpuSeconds();
  }
  bool expired() const { return Seconds(Clock::now() - begin_) >= seconds_; }
  // Per second, and CPU seconds per unit, of `n` units done.
  double Rate(uint64_t n) const {
    return static_cast<double>(n) / Seconds(end_ - begin_);
  }
  double CpuPer(uint64_t n) const {
    return n == 0 ? 0 : (cpu_end_ - cpu_begin_) / static_cast<double>(n);
  }

 private:
  const double seconds_;
  Clock::time_point begin_, end_;
  double cpu_begin_ = 0, cpu_end_ = 0;
};

// Ping-pong on a client bidi reactor: writes request i, waits for its
// answer (and for the write to complete), then writes request i+1, until
// `seconds` have passed. Returns round trips per second.
template <typename Req, typename Resp>
class PingPong final : public grpc::ClientBidiReactor<Req, Resp> {
 public:
  using Fill = std::function<void(uint64_t round, Req* req)>;
  PingPong(Fill fill, double seconds)
      : fill_(std::move(fill)), watch_(seconds) {}

  template <typename StartFn>
  double Run(StartFn start) {
    watch_.SetDeadline(&ctx_);
    start(&ctx_, this);
    watch_.Start();
    Next();
    this->StartCall();
    done_.get_future().wait();
    return watch_.Rate(rounds_);
  }
  // Process CPU seconds per round trip during Run.
  double cpu_per_round() const { return watch_.CpuPer(rounds_); }

  void OnWriteDone(bool ok) override { Step(ok); }
  void OnReadDone(bool ok) override { Step(ok); }
  void OnDone(const grpc::Status& s) override {
    if (!s.ok())
      std::fprintf(stderr, "stream ended: %s\n", s.error_message().c_str());
    done_.set_value();
  }
  const Resp& last() const { return *resp_; }
  uint64_t rounds() const { return rounds_; }

 private:
  void Next() {
    fill_(rounds_, &req_);
    if constexpr (kOnArena) {
      arena_.Reset();
      resp_ = google::protobuf::Arena::CreateMessage<Resp>(&arena_);
    }
    pending_ = 2;
    this->StartWrite(&req_);
    this->StartRead(resp_);
  }
  void Step(bool ok) {
    if (finishing_) return;  // the drain read at the end
    if (!ok) failed_ = true;
    if (--pending_ > 0) return;
    ++rounds_;
    if (failed_ || watch_.expired()) {
      watch_.Stop();
      finishing_ = true;
      this->StartWritesDone();
      this->StartRead(resp_);  // drains to the end of the stream
      return;
    }
    Next();
  }

  Fill fill_;
  Stopwatch watch_;
  grpc::ClientContext ctx_;
  Req req_;
  // A protobuf answer is read onto an arena reset each round, as a client
  // reading large answers would.
  static constexpr bool kOnArena =
      std::is_base_of_v<google::protobuf::Message, Resp>;
  google::protobuf::Arena arena_;
  Resp plain_;
  Resp* resp_ = &plain_;
  std::atomic<int> pending_{0};
  bool failed_ = false;
  bool finishing_ = false;
  uint64_t rounds_ = 0;
  std::promise<void> done_;
};

// Pipelined batches on one client bidi reactor: the agents form groups,
// and each group's request is in flight on the stream at once; when a
// group's answer has been read (and its request written), its next request
// is queued. Answers come back in the order the requests were written.
// Returns agent-ticks per second.
class Pipelined final
    : public grpc::ClientBidiReactor<umwelt::v1::ExperimentStreamRequest,
                                     umwelt::v1::ExperimentStreamResponse> {
 public:
  // fill(group, round, req): the group's request for its round-th tick.
  using Fill = std::function<void(int group, uint64_t round,
                                  umwelt::v1::ExperimentStreamRequest* req)>;
  Pipelined(int groups, Fill fill, double seconds)
      : fill_(std::move(fill)), watch_(seconds), groups_(groups) {}

  template <typename StartFn>
  double Run(StartFn start) {
    watch_.SetDeadline(&ctx_);
    start(&ctx_, this);
    watch_.Start();
    {
      std::lock_guard<std::mutex> lock(mu_);
      for (size_t g = 0; g < groups_.size(); ++g) QueueLocked(g);
    }
    this->StartCall();
    done_.get_future().wait();
    return watch_.Rate(agent_ticks_);
  }
  double cpu_per_agent_tick() const { return watch_.CpuPer(agent_ticks_); }
  // Each group's rounds (ticks played) in this run.
  uint64_t rounds(int group) const { return groups_[group].rounds; }
  // The first error an answer held, if any.
  const std::string& error() const { return error_; }

  void OnWriteDone(bool ok) override {
    std::lock_guard<std::mutex> lock(mu_);
    if (!ok) failed_ = true;
    const size_t g = writes_.front();
    writes_.pop_front();
    writing_ = false;
    if (finishing_) {
      this->StartWritesDone();
      return;
    }
    Settle(g);
    StartNextWriteLocked();
  }
  void OnReadDone(bool ok) override {
    std::lock_guard<std::mutex> lock(mu_);
    if (finishing_) {  // draining to the end of the stream
      if (ok) this->StartRead(&drain_);
      return;
    }
    reading_ = false;
    if (!ok) {
      failed_ = true;
      Finish();
      return;
    }
    const size_t g = reads_.front();
    reads_.pop_front();
    Group& group = groups_[g];
    ++group.rounds;
    agent_ticks_ += static_cast<uint64_t>(group.response->outcomes_size());
    for (const auto& o : group.response->outcomes()) {
      if (o.has_error() && error_.empty()) error_ = o.error().message();
    }
    Settle(g);
    StartNextReadLocked();
  }
  void OnDone(const grpc::Status& s) override {
    if (!s.ok())
      std::fprintf(stderr, "stream ended: %s\n", s.error_message().c_str());
    done_.set_value();
  }

 private:
  // Each answer is read into a message on the group's arena, reset every
  // round, as the sweep runner does: a reused message would free and
  // allocate every outcome's result (a oneof) at each parse.
  struct Group {
    static constexpr size_t kArenaBlock = 1 << 20;
    Group()
        : block(new char[kArenaBlock]),
          arena(
              std::make_unique<google::protobuf::Arena>(ArenaOn(block.get()))) {
    }
    static google::protobuf::ArenaOptions ArenaOn(char* block) {
      google::protobuf::ArenaOptions o;
      o.initial_block = block;
      o.initial_block_size = kArenaBlock;
      return o;
    }
    umwelt::v1::ExperimentStreamRequest request;
    std::unique_ptr<char[]> block;
    std::unique_ptr<google::protobuf::Arena> arena;
    umwelt::v1::ExperimentStreamResponse* response = nullptr;
    int pending = 0;  // its write and its read, while in flight
    uint64_t rounds = 0;
  };

  // The group's next request is filled and queued for writing.
  void QueueLocked(size_t g) {
    Group& group = groups_[g];
    fill_(static_cast<int>(g), group.rounds, &group.request);
    group.pending = 2;
    writes_.push_back(g);
    reads_.push_back(g);
    StartNextWriteLocked();
    StartNextReadLocked();
  }
  // One of the group's two events is in; with both, it goes again.
  void Settle(size_t g) {
    if (--groups_[g].pending > 0) return;
    if (!failed_ && !error_.empty()) failed_ = true;
    if (!failed_ && !watch_.expired()) {
      QueueLocked(g);
    } else if (reads_.empty() && writes_.empty()) {
      Finish();
    }
  }
  void StartNextWriteLocked() {
    if (writing_ || writes_.empty() || finishing_) return;
    writing_ = true;
    this->StartWrite(&groups_[writes_.front()].request);
  }
  void StartNextReadLocked() {
    if (reading_ || reads_.empty() || finishing_) return;
    reading_ = true;
    Group& group = groups_[reads_.front()];
    group.arena->Reset();
    group.response = google::protobuf::Arena::CreateMessage<
        umwelt::v1::ExperimentStreamResponse>(group.arena.get());
    this->StartRead(group.response);
  }
  void Finish() {
    if (finishing_) return;
    watch_.Stop();
    finishing_ = true;
    if (!writing_) this->StartWritesDone();  // else once the write is done
    this->StartRead(&drain_);
  }

  Fill fill_;
  Stopwatch watch_;
  grpc::ClientContext ctx_;
  std::mutex mu_;
  std::vector<Group> groups_;
  std::deque<size_t> writes_;  // groups whose request is to be written
  std::deque<size_t> reads_;   // groups whose answer is to be read, in order
  bool writing_ = false;
  bool reading_ = false;
  bool failed_ = false;
  bool finishing_ = false;
  std::string error_;
  umwelt::v1::ExperimentStreamResponse drain_;
  uint64_t agent_ticks_ = 0;
  std::promise<void> done_;
};

// Echoes a fixed answer for every message: the plain gRPC baseline.
class Echo final : public grpc::CallbackGenericService {
 public:
  explicit Echo(grpc::ByteBuffer answer) : answer_(std::move(answer)) {}
  grpc::ServerGenericBidiReactor* CreateReactor(
      grpc::GenericCallbackServerContext*) override {
    class Reactor final : public grpc::ServerGenericBidiReactor {
     public:
      explicit Reactor(const grpc::ByteBuffer& answer) : answer_(answer) {
        StartRead(&in_);
      }
      void OnReadDone(bool ok) override {
        if (!ok) {
          Finish(grpc::Status::OK);
          return;
        }
        StartWrite(&answer_);
      }
      void OnWriteDone(bool) override { StartRead(&in_); }
      void OnDone() override { delete this; }

     private:
      grpc::ByteBuffer in_;
      grpc::ByteBuffer answer_;
    };
    return new Reactor(answer_);
  }

 private:
  grpc::ByteBuffer answer_;
};

grpc::ByteBuffer Serialize(const google::protobuf::Message& m) {
  std::string bytes = m.SerializeAsString();
  grpc::Slice slice(bytes);
  return grpc::ByteBuffer(&slice, 1);
}

double WorldTicksPerSecond(double seconds) {
  umwelt::world::WorldConfig config;
  config.maze = *umwelt::world::Maze::Builtin("paper-8x10");
  config.tick_limit = uint64_t{1} << 40;
  auto world = *umwelt::world::World::Create(config);
  (void)*world->AddAgent();
  umwelt::world::Rng rng(1);
  std::vector<std::optional<umwelt::world::Experiment>> intents(1);
  uint64_t ticks = 0;
  const auto begin = Clock::now();
  while (true) {
    for (int i = 0; i < 4096; ++i) {
      intents[0] = static_cast<umwelt::world::Experiment>(rng.Uniform(3));
      auto r = world->Step(intents);
      if (!r.ok()) return 0;
    }
    ticks += 4096;
    if (Seconds(Clock::now() - begin) >= seconds) break;
  }
  return static_cast<double>(ticks) / Seconds(Clock::now() - begin);
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 5;
  int agents = 64;
  int pipelined_agents = 1024;
  int depth = 2;
  CLI::App app{"umwelt-bench: world and server throughput, as ratios"};
  app.add_option("--seconds", seconds, "duration of each measurement")
      ->check(CLI::Range(0.1, 600.0));
  app.add_option("--agents", agents,
                 "agents (and sessions) in the batched run, one request in "
                 "flight")
      ->check(CLI::Range(1, 1024));
  app.add_option("--pipelined-agents", pipelined_agents,
                 "agents (and sessions) in the pipelined batched run")
      ->check(CLI::Range(1, 4096));
  app.add_option("--depth", depth,
                 "requests in flight in the pipelined run (the agents form "
                 "as many groups)")
      ->check(CLI::Range(1, 16));
  uint32_t tick_history = umwelt::service::SessionOptions().tick_history;
  app.add_option("--tick-history", tick_history,
                 "ticks each session keeps for late watchers (0: none, as "
                 "the sweep runner's embedded server keeps for its batched "
                 "trials)")
      ->capture_default_str();
  std::string only;
  app.add_option("--only", only, "run one measurement (for profiling)")
      ->check(
          CLI::IsMember({"world", "ping", "single", "batched", "pipelined"}));
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);

  auto wanted = [&](const char* name) { return only.empty() || only == name; };
  const double world_rate = wanted("world") ? WorldTicksPerSecond(seconds) : 0;

  umwelt::service::ServerConfig config;
  config.listen = "127.0.0.1:0";
  config.registry.limits.max_sessions =
      static_cast<uint32_t>(2 * (agents + pipelined_agents)) + 8;
  config.registry.limits.max_tick_limit = uint64_t{1} << 30;
  config.registry.session.tick_history = tick_history;
  auto server = umwelt::service::Server::Start(config);
  if (!server.ok()) {
    std::fprintf(stderr, "umwelt-bench: %s\n",
                 server.status().ToString().c_str());
    return 1;
  }
  auto channel = grpc::CreateChannel((*server)->address(),
                                     grpc::InsecureChannelCredentials());
  auto sessions = umwelt::v1::SessionService::NewStub(channel);
  auto agent_stub = umwelt::v1::AgentService::NewStub(channel);

  auto join_new_session = [&]() {
    umwelt::v1::CreateSessionRequest create;
    create.mutable_config()->set_tick_limit(uint64_t{1} << 30);
    create.mutable_config()->mutable_food()->set_period(1000000);
    // A session waits for its agent however long the other measurements
    // (and the joins of the annotated runs' sessions) take before its own.
    create.mutable_config()->mutable_clock()->set_deadline_ms(3'600'000);
    umwelt::v1::CreateSessionResponse created;
    grpc::ClientContext c1;
    c1.set_deadline(std::chrono::system_clock::now() +
                    std::chrono::seconds(10));
    if (!sessions->CreateSession(&c1, create, &created).ok()) std::abort();
    umwelt::v1::JoinRequest join;
    join.set_session_id(created.session().session_id());
    umwelt::v1::JoinResponse joined;
    grpc::ClientContext c2;
    c2.set_deadline(std::chrono::system_clock::now() +
                    std::chrono::seconds(10));
    if (!agent_stub->Join(&c2, join, &joined).ok()) std::abort();
    return joined;
  };
  // What an annotating EL agent attaches to an experiment.
  umwelt::v1::Annotation note;
  note.set_text("<step_ok <turn_left step_ok>>");
  for (auto [name, value] :
       {std::pair{"step", 1.0}, std::pair{"length", 3.0},
        std::pair{"random", 0.0}, std::pair{"proclivity", 3.1}}) {
    auto* v = note.add_values();
    v->set_name(name);
    v->set_value(value);
  }
  // Builds the batch once; each round only sets tick and seq, as a client
  // driving many agents would. `annotated`: each experiment carries `note`.
  auto fill_for = [&note](std::vector<umwelt::v1::JoinResponse> joined,
                          bool annotated = false) {
    return [joined, annotated, note](uint64_t round,
                                     umwelt::v1::ExperimentStreamRequest* req) {
      if (req->experiments_size() != static_cast<int>(joined.size())) {
        req->Clear();
        for (const auto& j : joined) {
          auto* e = req->add_experiments();
          e->set_session_id(j.session_id());
          e->set_agent_id(j.agent_id());
          e->set_agent_token(j.agent_token());
          if (annotated) *e->mutable_annotation() = note;
        }
      }
      for (auto& e : *req->mutable_experiments()) {
        e.set_tick(round);
        e.set_seq(round + 1);
        e.set_experiment(round % 5 == 4 ? umwelt::v1::EXPERIMENT_TYPE_TURN_LEFT
                                        : umwelt::v1::EXPERIMENT_TYPE_STEP);
      }
    };
  };
  // Plays `joined` agents on one stream for `secs`, continuing at `*tick`.
  auto run_stream = [&](const std::vector<umwelt::v1::JoinResponse>& joined,
                        uint64_t* tick, double secs) {
    using R = PingPong<umwelt::v1::ExperimentStreamRequest,
                       umwelt::v1::ExperimentStreamResponse>;
    const uint64_t first = *tick;
    auto fill = fill_for(joined);
    R pp(
        [&, first](uint64_t round, umwelt::v1::ExperimentStreamRequest* req) {
          fill(first + round, req);
        },
        secs);
    const double rate = pp.Run([&](grpc::ClientContext* ctx, R* r) {
      agent_stub->async()->ExperimentStream(ctx, r);
    });
    *tick += pp.rounds();
    for (const auto& o : pp.last().outcomes()) {
      if (o.has_error()) {
        std::fprintf(stderr, "umwelt-bench: %s\n", o.error().message().c_str());
        std::exit(1);
      }
    }
    return std::tuple{rate, pp.last(), pp.cpu_per_round()};
  };

  // The baseline: the same request bytes, answered with a result-sized reply.
  std::vector<umwelt::v1::JoinResponse> single{join_new_session()};
  uint64_t single_tick = 0;
  umwelt::v1::ExperimentStreamRequest sample;
  fill_for(single)(0, &sample);
  auto sample_answer = std::get<1>(run_stream(single, &single_tick, 0.2));
  Echo echo(Serialize(sample_answer));
  grpc::ServerBuilder builder;
  int echo_port = 0;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(),
                           &echo_port);
  builder.RegisterCallbackGenericService(&echo);
  auto echo_server = builder.BuildAndStart();
  auto echo_channel =
      grpc::CreateChannel("127.0.0.1:" + std::to_string(echo_port),
                          grpc::InsecureChannelCredentials());
  grpc::GenericStub generic(echo_channel);
  const grpc::ByteBuffer request_bytes = Serialize(sample);
  auto run_ping = [&](double secs) {
    using G = PingPong<grpc::ByteBuffer, grpc::ByteBuffer>;
    G ping([&](uint64_t, grpc::ByteBuffer* b) { *b = request_bytes; }, secs);
    return ping.Run([&](grpc::ClientContext* ctx, G* r) {
      generic.PrepareBidiStreamingCall(ctx, "/umwelt.bench.Echo/PingPong",
                                       grpc::StubOptions(), r);
    });
  };

  // Plays `joined` agents in `groups` groups (each a request in flight) on
  // one stream for `secs`; `ticks` holds each group's next tick. Returns
  // agent-ticks per second and CPU seconds per agent-tick.
  auto run_batched = [&](const std::vector<umwelt::v1::JoinResponse>& joined,
                         std::vector<uint64_t>* ticks, double secs,
                         bool annotated = false) {
    const size_t groups = ticks->size();
    std::vector<
        std::function<void(uint64_t, umwelt::v1::ExperimentStreamRequest*)>>
        fills;
    for (size_t g = 0; g < groups; ++g) {
      const size_t from = joined.size() * g / groups;
      const size_t to = joined.size() * (g + 1) / groups;
      fills.push_back(fill_for({joined.begin() + static_cast<long>(from),
                                joined.begin() + static_cast<long>(to)},
                               annotated));
    }
    Pipelined p(
        static_cast<int>(groups),
        [&](int g, uint64_t round, umwelt::v1::ExperimentStreamRequest* req) {
          fills[static_cast<size_t>(g)](
              (*ticks)[static_cast<size_t>(g)] + round, req);
        },
        secs);
    const double rate = p.Run([&](grpc::ClientContext* ctx, Pipelined* r) {
      agent_stub->async()->ExperimentStream(ctx, r);
    });
    if (!p.error().empty()) {
      std::fprintf(stderr, "umwelt-bench: %s\n", p.error().c_str());
      std::exit(1);
    }
    for (size_t g = 0; g < groups; ++g)
      (*ticks)[g] += p.rounds(static_cast<int>(g));
    return std::pair{rate, p.cpu_per_agent_tick()};
  };

  // The annotated runs have sessions of their own, as many.
  std::vector<umwelt::v1::JoinResponse> many, more, many_noted, more_noted;
  if (wanted("batched")) {
    for (int i = 0; i < agents; ++i) many.push_back(join_new_session());
    for (int i = 0; i < agents; ++i) many_noted.push_back(join_new_session());
  }
  if (wanted("pipelined")) {
    for (int i = 0; i < pipelined_agents; ++i)
      more.push_back(join_new_session());
    for (int i = 0; i < pipelined_agents; ++i)
      more_noted.push_back(join_new_session());
  }
  std::vector<uint64_t> many_ticks(1, 0), many_noted_ticks(1, 0);
  std::vector<uint64_t> more_ticks(static_cast<size_t>(depth), 0);
  std::vector<uint64_t> more_noted_ticks(static_cast<size_t>(depth), 0);

  // The machine is shared: the measurements are interleaved in rounds, and
  // each rate is the best of its rounds (rate: highest; CPU time per
  // agent-tick: lowest). A ratio of two rates is the median of the rounds'
  // ratios, each of two measurements made one after the other: a rate can
  // swing by a fifth within seconds here, and the best of each alone can
  // pair one's lucky round with the other's ordinary ones.
  constexpr int kRounds = 10;
  const double slice = seconds / kRounds;
  std::vector<double> ping_rates, single_rates, batch_rates, piped_rates;
  std::vector<double> noted_batch_rates, noted_piped_rates;
  double single_cpu = 0, batch_cpu = 0, piped_cpu = 0;
  auto lowest = [](double* best, double v) {
    if (*best == 0 || v < *best) *best = v;
  };
  for (int r = 0; r < kRounds; ++r) {
    if (wanted("ping")) ping_rates.push_back(run_ping(slice));
    if (wanted("single")) {
      auto [rate, last, cpu] = run_stream(single, &single_tick, slice);
      single_rates.push_back(rate);
      lowest(&single_cpu, cpu);
    }
    if (wanted("batched")) {
      auto [rate, cpu] = run_batched(many, &many_ticks, slice);
      batch_rates.push_back(rate);
      lowest(&batch_cpu, cpu);
      noted_batch_rates.push_back(
          run_batched(many_noted, &many_noted_ticks, slice, true).first);
    }
    if (wanted("pipelined")) {
      auto [rate, cpu] = run_batched(more, &more_ticks, slice);
      piped_rates.push_back(rate);
      lowest(&piped_cpu, cpu);
      noted_piped_rates.push_back(
          run_batched(more_noted, &more_noted_ticks, slice, true).first);
    }
  }
  auto best = [](const std::vector<double>& rates) {
    return rates.empty() ? 0.0 : *std::max_element(rates.begin(), rates.end());
  };
  const double ping_rate = best(ping_rates), single_rate = best(single_rates),
               batch_rate = best(batch_rates), piped_rate = best(piped_rates);

  // A ratio is printed only when both of its figures were measured.
  auto ratio = [](double a, double b) { return b > 0 ? a / b : 0.0; };
  // The median of the rounds' ratios a[r] / b[r].
  auto paired = [&](const std::vector<double>& a,
                    const std::vector<double>& b) {
    if (a.size() != b.size() || a.empty()) return 0.0;
    std::vector<double> r;
    for (size_t i = 0; i < a.size(); ++i) r.push_back(ratio(a[i], b[i]));
    std::sort(r.begin(), r.end());
    const size_t n = r.size();
    return n % 2 ? r[n / 2] : (r[n / 2 - 1] + r[n / 2]) / 2;
  };
  std::printf(
      "umwelt-bench: %.1f s per measurement in %d rounds, %d cores, %u ticks "
      "of history per session\n",
      seconds, kRounds, static_cast<int>(std::thread::hardware_concurrency()),
      tick_history);
  std::printf("%-62s %10.0f\n",
              "world ticks/s in-process (1 agent, paper-8x10)", world_rate);
  std::printf("%-62s %10.0f\n",
              "gRPC ping-pong round trips/s (bidi, same bytes)", ping_rate);
  std::printf(
      "%-62s %10.0f   %.2f x ping-pong (target >= 0.8; best/best %.2f)\n",
      "lockstep ticks/s, 1 agent over ExperimentStream", single_rate,
      paired(single_rates, ping_rates), ratio(single_rate, ping_rate));
  std::printf("%-62s %10.0f   %.1f x single agent (best/best %.1f)\n",
              ("agent-ticks/s, " + std::to_string(agents) +
               " agents in as many sessions, one stream, batched")
                  .c_str(),
              batch_rate, paired(batch_rates, single_rates),
              ratio(batch_rate, single_rate));
  std::printf(
      "%-62s %10.0f   %.1f x single agent (target >= 50; best/best %.1f)\n",
      ("agent-ticks/s, " + std::to_string(pipelined_agents) +
       " agents, one stream, " + std::to_string(depth) + " requests in flight")
          .c_str(),
      piped_rate, paired(piped_rates, single_rates),
      ratio(piped_rate, single_rate));
  std::printf("%-62s %10.0f   %.2f x without (best/best %.2f)\n",
              ("agent-ticks/s, " + std::to_string(agents) +
               " agents batched, every experiment annotated")
                  .c_str(),
              best(noted_batch_rates), paired(noted_batch_rates, batch_rates),
              ratio(best(noted_batch_rates), batch_rate));
  std::printf("%-62s %10.0f   %.2f x without (best/best %.2f)\n",
              ("agent-ticks/s, " + std::to_string(pipelined_agents) +
               " agents pipelined, every experiment annotated")
                  .c_str(),
              best(noted_piped_rates), paired(noted_piped_rates, piped_rates),
              ratio(best(noted_piped_rates), piped_rate));
  std::printf("%-62s %10.2f\n",
              "CPU us per agent-tick, 1 agent (client + server)",
              single_cpu * 1e6);
  std::printf("%-62s %10.2f   %.1f x less\n",
              "CPU us per agent-tick, batched (client + server)",
              batch_cpu * 1e6, ratio(single_cpu, batch_cpu));
  std::printf("%-62s %10.2f   %.1f x less\n",
              "CPU us per agent-tick, pipelined (client + server)",
              piped_cpu * 1e6, ratio(single_cpu, piped_cpu));
  echo_server->Shutdown(std::chrono::system_clock::now());
  (*server)->Shutdown(absl::Seconds(1));
  return 0;
}
