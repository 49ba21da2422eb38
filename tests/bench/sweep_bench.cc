// umwelt-sweep-bench: the paper's experiments (`umwelt reproduce`'s sweep,
// 915 trials of 1000 ticks at 15 runs per setting) on each transport of the
// runner, timed in one run, as ratios:
//
//   in-process  the world and the agents called directly, no server: the
//               agents' own work, the floor
//   batched     the runner's default: a few batched ExperimentStreams, on
//               the embedded server's in-process channel (target: within
//               3 times the in-process time)
//   batched, TCP  the same streams over the loopback port (--over-tcp)
//   per-trial   a thread, a stream and a watcher per trial, one round trip
//               per tick: the runner's first design (target: batched at
//               least 15 times faster)
//
// Every transport must write the same rows (wall_s aside); the benchmark
// checks it and says so.
//
//   umwelt-sweep-bench [--reps 15] [--skip-per-trial] [--streams N] [--depth N]
#include <sys/resource.h>

#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "experiments/runner.h"
#include "experiments/settings.h"
#include "spdlog/spdlog.h"

namespace {

using umwelt::experiments::ReadTable;
using umwelt::experiments::TrialTransport;

double CpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

// The rows of a CSV file without wall_s, sorted.
std::vector<std::string> Rows(const std::string& path) {
  auto table = ReadTable(path, "");
  if (!table.ok()) return {};
  const int wall = table->Column("wall_s");
  std::vector<std::string> rows;
  for (auto& row : table->rows) {
    if (wall >= 0) row.erase(row.begin() + wall);
    rows.push_back(absl::StrJoin(row, ","));
  }
  std::sort(rows.begin(), rows.end());
  return rows;
}

struct Timing {
  double wall_s = 0;
  double cpu_s = 0;
  std::string dir;
};

Timing Run(const umwelt::experiments::Sweep& sweep, TrialTransport transport,
           uint32_t streams, uint32_t depth, const std::string& dir,
           bool over_tcp = false) {
  umwelt::experiments::SweepOptions options;
  options.streams = streams;
  options.depth = depth;
  options.over_tcp = over_tcp;
  options.out_dir = dir;
  options.transport = transport;
  options.mode = umwelt::experiments::ResultsDir::Mode::kOverwrite;
  options.progress = nullptr;
  const double cpu = CpuSeconds();
  const absl::Time start = absl::Now();
  auto summary = umwelt::experiments::RunSweep(sweep, options);
  Timing t{absl::ToDoubleSeconds(absl::Now() - start), CpuSeconds() - cpu, dir};
  if (!summary.ok() || !summary->failures.empty()) {
    std::fprintf(stderr, "umwelt-sweep-bench: the run in %s failed: %s\n",
                 dir.c_str(),
                 summary.ok() ? summary->failures.front().why.c_str()
                              : summary.status().ToString().c_str());
    std::exit(1);
  }
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  uint32_t reps = 15;
  bool skip_per_trial = false;
  uint32_t streams = 0;
  uint32_t depth = 0;
  std::string out = "/tmp/umwelt-sweep-bench";
  CLI::App app{"umwelt-sweep-bench: the paper's sweep on every transport"};
  app.add_option("--reps", reps, "runs per setting")
      ->check(CLI::Range(1u, 100u));
  app.add_flag("--skip-per-trial", skip_per_trial,
               "leave out the slow per-trial transport");
  app.add_option(
      "--streams", streams,
      "batched streams (0: one per core); in-process runs a thread per core");
  app.add_option("--depth", depth,
                 "requests in flight per batched stream (0: the runner's "
                 "default)")
      ->check(CLI::Range(0u, 64u));
  app.add_option("--out", out, "where the runs write (replaced)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);

  auto sweep = umwelt::experiments::ResolveSweep(
      umwelt::experiments::PaperSpec(reps, /*base_seed=*/1));
  if (!sweep.ok()) {
    std::fprintf(stderr, "umwelt-sweep-bench: %s\n",
                 sweep.status().ToString().c_str());
    return 1;
  }
  const Timing in_process =
      Run(*sweep, TrialTransport::kInProcess, 0, 0, out + "/in-process");
  const Timing batched =
      Run(*sweep, TrialTransport::kBatched, streams, depth, out + "/batched");
  const Timing batched_tcp =
      Run(*sweep, TrialTransport::kBatched, streams, depth,
          out + "/batched-tcp", /*over_tcp=*/true);
  Timing per_trial;
  if (!skip_per_trial) {
    per_trial =
        Run(*sweep, TrialTransport::kPerTrial, 0, 0, out + "/per-trial");
  }
  bool same = true;
  for (const Timing* t :
       std::vector<const Timing*>{&batched, &batched_tcp, &per_trial}) {
    if (t->dir.empty()) continue;
    for (const char* file : {"/trials.csv", "/windows.csv"}) {
      same = same && Rows(t->dir + file) == Rows(in_process.dir + file);
    }
  }
  const double ticks =
      static_cast<double>(sweep->trials.size()) * sweep->spec.ticks();
  std::printf(
      "umwelt-sweep-bench: the paper's sweep, %zu trials of %llu ticks, %d "
      "cores\n",
      sweep->trials.size(),
      static_cast<unsigned long long>(sweep->spec.ticks()),
      static_cast<int>(std::thread::hardware_concurrency()));
  auto line = [&](const char* name, const Timing& t, const std::string& note) {
    std::printf("%-13s %8.2f s wall %8.2f s CPU %10.0f ticks/s   %s\n", name,
                t.wall_s, t.cpu_s, ticks / t.wall_s, note.c_str());
  };
  line("in-process", in_process, "the agents' own work");
  line("batched", batched,
       absl::StrCat(absl::StrFormat("%.2f", batched.wall_s / in_process.wall_s),
                    " x in-process (target <= 3)"));
  line("batched, TCP", batched_tcp,
       absl::StrCat(
           absl::StrFormat("%.2f", batched_tcp.wall_s / in_process.wall_s),
           " x in-process (over the loopback port: --over-tcp)"));
  if (!skip_per_trial) {
    line(
        "per-trial", per_trial,
        absl::StrCat(absl::StrFormat("%.1f", per_trial.wall_s / batched.wall_s),
                     " x batched (target: batched >= 15 x faster)"));
  }
  std::printf("rows: %s\n", same ? "identical on every transport (wall_s aside)"
                                 : "DIFFERENT between transports");
  return same ? 0 : 1;
}
