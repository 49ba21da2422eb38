#include "tests/agents/in_process.h"

#include <memory>
#include <optional>
#include <utility>

#include "absl/synchronization/mutex.h"

namespace umwelt::harness {

absl::StatusOr<v1::JoinResponse> InProcessLink::Join(v1::JoinRequest request) {
  request.set_session_id(session_->id());
  return session_->Join(request);
}

absl::StatusOr<v1::Result> InProcessLink::Enact(const v1::Experiment& e) {
  // The callback may run on this thread (the experiment completed the tick)
  // or on another agent's or the timer thread; it outlives neither the
  // shared state nor this wait.
  struct Answer {
    absl::Mutex mu;
    std::optional<absl::StatusOr<v1::Result>> result ABSL_GUARDED_BY(mu);
  };
  auto answer = std::make_shared<Answer>();
  session_->Submit(e, [answer](absl::StatusOr<const v1::Result*> r) {
    absl::MutexLock lock(&answer->mu);
    if (r.ok()) {
      answer->result = **r;
    } else {
      answer->result = r.status();
    }
  });
  absl::MutexLock lock(&answer->mu);
  answer->mu.Await(absl::Condition(
      +[](std::optional<absl::StatusOr<v1::Result>>* r) {
        return r->has_value();
      },
      &answer->result));
  return *std::move(answer->result);
}

absl::StatusOr<v1::SessionInfo> InProcessLink::GetSession() {
  return session_->Info();
}

absl::Status InProcessLink::Leave(const std::string& agent_id,
                                  const std::string& agent_token) {
  return session_->Leave(agent_id, agent_token).status();
}

}  // namespace umwelt::harness
