#include "agents/harness/play.h"

#include <optional>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "spdlog/spdlog.h"
#include "wire/annotation.h"
#include "wire/convert.h"

namespace umwelt::harness {
namespace {

const v1::AgentInfo* FindAgent(const v1::SessionInfo& info,
                               const std::string& agent_id) {
  for (const auto& a : info.agents()) {
    if (a.agent_id() == agent_id) return &a;
  }
  return nullptr;
}

// The loop's state between ticks.
class Game {
 public:
  Game(Policy& policy, SessionLink& link, const PlayOptions& options,
       PlayObserver* observer)
      : policy_(policy), link_(link), options_(options), observer_(observer) {}

  absl::StatusOr<Report> Run() {
    if (options_.window == 0) {
      return absl::InvalidArgumentError("the window must be at least 1 tick");
    }
    v1::JoinRequest request;
    *request.mutable_body() = policy_.Body();
    request.set_name(options_.name.empty() ? policy_.Label() : options_.name);
    auto joined = link_.Join(std::move(request));
    if (!joined.ok()) return joined.status();
    join_ = *std::move(joined);
    report_.session_id = join_.session_id();
    report_.agent_id = join_.agent_id();
    report_.label = policy_.Label();
    report_.value_kind = policy_.value_kind();
    report_.memory_name = policy_.memory_name();
    report_.first_tick = join_.next_tick();
    report_.tick_limit = join_.tick_limit();

    absl::Status played = PlayJoined();
    if (!played.ok()) {
      // Best effort: the others in a lockstep session stop waiting for us.
      if (absl::Status left =
              link_.Leave(join_.agent_id(), join_.agent_token());
          !left.ok()) {
        spdlog::debug("leaving after an error failed too: {}",
                      std::string(left.message()));
      }
      return played;
    }
    report_.reconnects = link_.reconnects();
    report_.policy = policy_.Summarize();
    return std::move(report_);
  }

 private:
  // After a refusal for a tick, what AfterRefusal found.
  enum class Refusal {
    kEnded,     // the session has ended (report_.status says how)
    kCaughtUp,  // the tick resolved without this agent; the loop moves on
  };

  absl::Status PlayJoined() {
    auto session = link_.GetSession();
    if (!session.ok()) return session.status();
    if (observer_ != nullptr) observer_->OnJoined(join_, *session);
    auto experiment = policy_.Start(join_, *session);
    if (!experiment.ok()) return experiment.status();
    if (absl::Status s = PlayTicks(*experiment); !s.ok()) return s;
    FlushWindow();

    auto info = link_.GetSession();
    if (!info.ok()) return info.status();
    if (const v1::AgentInfo* me = FindAgent(*info, join_.agent_id())) {
      report_.score = me->score();
    }
    return absl::OkStatus();
  }

  // Sends `experiment` for the join's first tick, then each next decision
  // of the policy, until the session ends.
  absl::Status PlayTicks(world::Experiment experiment) {
    uint64_t tick = join_.next_tick();
    uint64_t seq = 1;
    int catch_up = 0;
    window_first_ = tick - tick % options_.window;
    while (true) {
      if (options_.interrupted != nullptr && options_.interrupted->load()) {
        return absl::CancelledError(
            absl::StrCat("interrupted before tick ", tick));
      }
      const v1::Experiment e = ExperimentFor(tick, seq, experiment);
      auto result = link_.Enact(e);
      if (!result.ok() && RefusedForItsAnnotation(e, result.status())) {
        continue;  // the same (tick, seq) again, without it
      }
      if (!result.ok()) {
        if (result.status().code() != absl::StatusCode::kFailedPrecondition) {
          return Annotate(result.status(), tick);
        }
        auto refusal = AfterRefusal(result.status(), &tick, &catch_up);
        if (!refusal.ok()) return refusal.status();
        if (*refusal == Refusal::kEnded) return absl::OkStatus();
        ++seq;
        continue;
      }
      catch_up = 0;
      const v1::Result& r = *result;
      if (absl::Status s = CheckAnswers(e, r); !s.ok()) return s;
      TickRecord record = RecordOf(r, experiment);
      if (absl::Status s = policy_.Observe(r, &record); !s.ok()) {
        return Annotate(s, tick);
      }
      Record(record);
      report_.last_seq = seq;
      report_.last_tick = r.tick();
      if (wire::EpisodeEnded(r.status())) {
        report_.status = r.status();
        return absl::OkStatus();
      }
      auto next = policy_.Decide();
      if (!next.ok()) return Annotate(next.status(), tick + 1);
      experiment = *next;
      tick = r.tick() + 1;
      ++seq;
    }
  }

  v1::Experiment ExperimentFor(uint64_t tick, uint64_t seq,
                               world::Experiment experiment) const {
    v1::Experiment e;
    e.set_session_id(join_.session_id());
    e.set_agent_id(join_.agent_id());
    e.set_agent_token(join_.agent_token());
    e.set_tick(tick);
    e.set_seq(seq);
    e.set_experiment(wire::ToProto(experiment));
    if (options_.annotate && !annotations_refused_ &&
        !policy_.Annotate(e.mutable_annotation())) {
      e.clear_annotation();
    }
    return e;
  }

  // Whether the server refused `e` for its annotation (over the server's
  // max_annotation_bytes, or malformed): then the agent plays on without
  // annotations, warning once, and sends the tick's experiment again.
  bool RefusedForItsAnnotation(const v1::Experiment& e,
                               const absl::Status& status) {
    if (!e.has_annotation() || annotations_refused_ ||
        !wire::RefusesAnnotation(status)) {
      return false;
    }
    spdlog::warn(
        "{}: the server refused an annotation ({}); playing on "
        "without annotations",
        join_.agent_id(), std::string(status.message()));
    annotations_refused_ = true;
    return true;
  }

  // The server refused the experiment for `*tick` with FAILED_PRECONDITION
  // (`refused`): either the session has ended, or the tick resolved without
  // this agent, which then catches up to the session's tick (at most
  // max_catch_up times in a row, counted in `*catch_up`). Otherwise the
  // refusal, as an error.
  absl::StatusOr<Refusal> AfterRefusal(const absl::Status& refused,
                                       uint64_t* tick, int* catch_up) {
    auto info = link_.GetSession();
    if (!info.ok()) {
      return Annotate(
          absl::Status(refused.code(),
                       absl::StrCat(refused.message(),
                                    "; and the session could not be read "
                                    "afterwards: ",
                                    info.status().message())),
          *tick);
    }
    const v1::AgentInfo* me = FindAgent(*info, join_.agent_id());
    if (wire::EpisodeEnded(info->status())) {
      report_.status = info->status();
      return Refusal::kEnded;
    }
    if (me != nullptr && me->active() && info->tick() > *tick &&
        ++*catch_up <= options_.max_catch_up) {
      spdlog::warn(
          "{}: tick {} resolved without this agent; sending its "
          "decision for tick {} instead",
          join_.agent_id(), *tick, info->tick());
      report_.missed_ticks += info->tick() - *tick;
      *tick = info->tick();
      return Refusal::kCaughtUp;
    }
    return Annotate(refused, *tick);
  }

  // INTERNAL unless `r` is the result of `e`.
  absl::Status CheckAnswers(const v1::Experiment& e,
                            const v1::Result& r) const {
    if (r.tick() != e.tick() || r.seq() != e.seq() ||
        r.experiment() != e.experiment() || r.agent_id() != join_.agent_id()) {
      return absl::InternalError(absl::StrCat(
          "the server answered experiment (tick ", e.tick(), ", seq ", e.seq(),
          ") of ", join_.agent_id(), " with a result for (tick ", r.tick(),
          ", seq ", r.seq(), ") of ", r.agent_id()));
    }
    return absl::OkStatus();
  }

  // The tick's record before the policy adds what it knows.
  static TickRecord RecordOf(const v1::Result& r,
                             world::Experiment experiment) {
    TickRecord record;
    record.tick = r.tick();
    record.seq = r.seq();
    record.experiment = experiment;
    record.success = r.success();
    record.bump = experiment == world::Experiment::kStep && !r.success();
    record.step = experiment == world::Experiment::kStep && r.success();
    if (r.has_reward()) record.reward = r.reward();
    record.result = r;
    return record;
  }

  void Record(const TickRecord& record) {
    if (record.tick >= window_first_ + options_.window) {
      FlushWindow();
      window_first_ = record.tick - record.tick % options_.window;
    }
    window_.Add(record);
    window_last_ = record.tick;
    window_memory_ = record.memory;
    report_.totals.Add(record);
    if (observer_ != nullptr) observer_->OnTick(record);
    if ((record.tick + 1) % options_.window == 0) {
      FlushWindow();
      window_first_ = record.tick + 1;
    }
  }

  // Reports the current window if it holds any tick.
  void FlushWindow() {
    if (window_.ticks == 0) return;
    WindowReport w;
    w.first_tick = window_first_;
    w.last_tick = window_last_;
    w.totals = window_;
    w.memory = window_memory_;
    if (auto info = link_.GetSession(); info.ok()) {
      if (const v1::AgentInfo* me = FindAgent(*info, join_.agent_id())) {
        w.food_so_far = me->score().food();
      }
    } else {
      spdlog::warn("could not read the food count: {}",
                   std::string(info.status().message()));
    }
    window_ = Totals();
    report_.windows.push_back(w);
    if (observer_ != nullptr) observer_->OnWindow(w);
  }

  static absl::Status Annotate(const absl::Status& s, uint64_t tick) {
    return absl::Status(s.code(),
                        absl::StrCat("at tick ", tick, ": ", s.message()));
  }

  Policy& policy_;
  SessionLink& link_;
  const PlayOptions& options_;
  PlayObserver* const observer_;
  v1::JoinResponse join_;
  Report report_;
  bool annotations_refused_ = false;  // RefusedForItsAnnotation
  uint64_t window_first_ = 0;
  Totals window_;
  uint64_t window_last_ = 0;
  uint64_t window_memory_ = 0;
};

}  // namespace

absl::StatusOr<Report> Play(Policy& policy, SessionLink& link,
                            const PlayOptions& options,
                            PlayObserver* observer) {
  return Game(policy, link, options, observer).Run();
}

}  // namespace umwelt::harness
