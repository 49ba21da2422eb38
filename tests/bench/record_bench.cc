// umwelt-record-bench: what recording costs a session, as a ratio measured
// in one run: lockstep ticks per second of an in-process session with two
// agents (Session::Submit, no gRPC), recorded into a temporary directory
// and not recorded, interleaved in rounds, best round each.
//
//   umwelt-record-bench [--seconds 5] [--dir DIR] [--sync none tick 100 …]
//
// With several --sync policies, each is measured on its own recorder.
#include <stdlib.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/strings/str_cat.h"
#include "server/service/recorder.h"
#include "server/service/registry.h"
#include "spdlog/spdlog.h"

namespace {

using Clock = std::chrono::steady_clock;

// Ticks per second of one session played for `seconds`; `*fell_behind`
// is set when its recording could not keep up, and `*written` (if given)
// to the ticks per second its recording wrote, from the start to the end
// of the file.
double Play(umwelt::service::Registry& registry, double seconds,
            bool* fell_behind, double* written = nullptr) {
  umwelt::v1::SessionConfig config;
  config.set_tick_limit(uint64_t{1} << 30);
  config.set_agents(2);
  auto session = registry.Create(config);
  if (!session.ok()) std::abort();
  std::vector<umwelt::v1::JoinResponse> agents;
  for (int i = 0; i < 2; ++i) {
    umwelt::v1::JoinRequest j;
    j.set_session_id((*session)->id());
    if (i == 1) j.mutable_body()->mutable_scoped()->set_scope(4);
    auto joined = (*session)->Join(j);
    if (!joined.ok()) std::abort();
    agents.push_back(*joined);
  }
  const auto start = Clock::now();
  const auto end = start + std::chrono::duration<double>(seconds);
  uint64_t t = 0;
  umwelt::v1::Experiment e;
  while (Clock::now() < end) {
    for (int k = 0; k < 1000; ++k, ++t) {
      for (const auto& a : agents) {
        e.set_session_id(a.session_id());
        e.set_agent_id(a.agent_id());
        e.set_agent_token(a.agent_token());
        e.set_tick(t);
        e.set_seq(t + 1);
        e.set_experiment(t % 5 == 4 ? umwelt::v1::EXPERIMENT_TYPE_TURN_LEFT
                                    : umwelt::v1::EXPERIMENT_TYPE_STEP);
        (*session)->Submit(e, [](absl::StatusOr<const umwelt::v1::Result*> r) {
          if (!r.ok()) std::abort();
        });
      }
    }
  }
  const double rate =
      t / std::chrono::duration<double>(Clock::now() - start).count();
  (*session)->Close("benchmark round over");
  *fell_behind |= (*session)->Info().recording().state() ==
                  umwelt::v1::RecordingStatus::STATE_FELL_BEHIND;
  if (written != nullptr) {
    // The recording is written on the recorder's thread: wait for its end.
    const auto limit = Clock::now() + std::chrono::seconds(120);
    umwelt::v1::RecordingStatus rs;
    do {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      rs = (*session)->Info().recording();
    } while (rs.state() == umwelt::v1::RecordingStatus::STATE_RECORDING &&
             Clock::now() < limit);
    *written = rs.ticks_written() /
               std::chrono::duration<double>(Clock::now() - start).count();
  }
  return rate;
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 5;
  std::string dir;
  std::vector<std::string> syncs = {"none"};
  CLI::App app{"umwelt-record-bench: what recording costs a session"};
  app.add_option("--seconds", seconds, "duration of each measurement")
      ->check(CLI::Range(0.1, 600.0));
  app.add_option("--dir", dir, "record directory (default: a new one in /tmp)");
  app.add_option("--sync", syncs,
                 "--record-sync policies to measure, each recorded run "
                 "with one (none, tick, N)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::err);
  if (dir.empty()) {
    std::string tmpl = "/tmp/umwelt-record-bench-XXXXXX";
    if (mkdtemp(tmpl.data()) == nullptr) return 1;
    dir = tmpl;
  }
  umwelt::service::RegistryOptions plain;
  plain.limits.max_tick_limit = uint64_t{1} << 30;
  umwelt::service::Registry off(plain);
  std::vector<std::unique_ptr<umwelt::service::Registry>> on;
  for (const auto& policy : syncs) {
    auto every = umwelt::service::ParseRecordSync(policy);
    if (!every.ok()) {
      std::fprintf(stderr, "umwelt-record-bench: %s\n",
                   std::string(every.status().message()).c_str());
      return 2;
    }
    umwelt::service::RegistryOptions recorded = plain;
    auto recorder = umwelt::service::Recorder::Open(
        {.dir = dir, .sync_every_ticks = *every});
    if (!recorder.ok()) {
      std::fprintf(stderr, "umwelt-record-bench: %s\n",
                   recorder.status().ToString().c_str());
      return 1;
    }
    recorded.recorder = *recorder;
    on.push_back(std::make_unique<umwelt::service::Registry>(recorded));
  }
  constexpr int kRounds = 5;
  double best_off = 0;
  std::vector<double> best_on(syncs.size(), 0);
  std::vector<char> fell_behind(syncs.size(), 0);
  std::vector<double> best_written(syncs.size(), 0);
  bool unused = false;
  for (int r = 0; r < kRounds; ++r) {
    best_off = std::max(best_off, Play(off, seconds / kRounds, &unused));
    for (size_t i = 0; i < syncs.size(); ++i) {
      bool fell = false;
      double written = 0;
      best_on[i] = std::max(best_on[i],
                            Play(*on[i], seconds / kRounds, &fell, &written));
      best_written[i] = std::max(best_written[i], written);
      fell_behind[i] |= fell;
    }
  }
  std::printf("umwelt-record-bench: %.1f s per measurement in %d rounds\n",
              seconds, kRounds);
  std::printf("%-62s %10.0f\n", "lockstep ticks/s, 2 agents, not recorded",
              best_off);
  for (size_t i = 0; i < syncs.size(); ++i) {
    const std::string what = absl::StrCat(
        "lockstep ticks/s, 2 agents, recorded, --record-sync ", syncs[i]);
    std::printf(
        "%-62s %10.0f   %.2f x not recorded; written %.0f ticks/s%s\n",
        what.c_str(), best_on[i], best_on[i] / best_off, best_written[i],
        fell_behind[i] ? " (the disk fell behind: the files stop early)" : "");
  }
  std::printf("recordings in %s\n", dir.c_str());
  return 0;
}
