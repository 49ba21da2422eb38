// The in-process driver: a SessionLink straight to a service::Session, with
// no gRPC and no sockets. Play() over it runs exactly the loop it runs over
// gRPC, so tests can check that both paths give the same ticks (state
// hashes via Session::Watch) and the same Results.
//
//   service::Timers timers;
//   auto session = service::Session::Create(
//       "s-test", *wire::Resolve(config, wire::Limits(), /*seed=*/1), {},
//       &timers);
//   InProcessLink link(*session);
//   auto report = Play(policy, link, {});
//
// The link borrows the session, which must outlive it. Several links (one
// per agent, each on its own thread) may share one session.
#ifndef UMWELT_TESTS_AGENTS_IN_PROCESS_H_
#define UMWELT_TESTS_AGENTS_IN_PROCESS_H_

#include <memory>
#include <string>

#include "agents/harness/session_link.h"
#include "server/service/session.h"

namespace umwelt::harness {

class InProcessLink final : public SessionLink {
 public:
  explicit InProcessLink(std::shared_ptr<service::Session> session)
      : session_(std::move(session)) {}

  const std::string& session_id() const override { return session_->id(); }
  absl::StatusOr<v1::JoinResponse> Join(v1::JoinRequest request) override;
  // Waits for the tick to resolve (there is no timeout: a lockstep session
  // resolves at its deadline at the latest).
  absl::StatusOr<v1::Result> Enact(const v1::Experiment& e) override;
  absl::StatusOr<v1::SessionInfo> GetSession() override;
  absl::Status Leave(const std::string& agent_id,
                     const std::string& agent_token) override;
  uint64_t reconnects() const override { return 0; }

 private:
  std::shared_ptr<service::Session> session_;
};

}  // namespace umwelt::harness

#endif  // UMWELT_TESTS_AGENTS_IN_PROCESS_H_
