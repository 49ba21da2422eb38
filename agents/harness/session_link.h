// How one agent reaches one session: over gRPC (GrpcLink, with resumption
// after a broken connection) or in the same process (InProcessLink, straight
// to a service::Session). Play() drives either the same way, so the two
// paths give the same ticks for the same seeds.
//
// A link is used by one thread at a time.
#ifndef UMWELT_AGENTS_HARNESS_SESSION_LINK_H_
#define UMWELT_AGENTS_HARNESS_SESSION_LINK_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "umwelt/v1/umwelt.pb.h"

namespace umwelt::harness {

class SessionLink {
 public:
  virtual ~SessionLink() = default;

  // The session this link reaches.
  virtual const std::string& session_id() const = 0;

  // Places the agent's body (JoinRequest.session_id is set by the link).
  // Not retried: a second Join would place a second body.
  virtual absl::StatusOr<v1::JoinResponse> Join(v1::JoinRequest request) = 0;

  // Sends one experiment and waits for its Result. Errors are the server's
  // refusal of this experiment (its code and sentence, e.g.
  // FAILED_PRECONDITION for a tick that already resolved), or, over gRPC,
  // UNAVAILABLE / DEADLINE_EXCEEDED once resumption has given up.
  virtual absl::StatusOr<v1::Result> Enact(const v1::Experiment& e) = 0;

  virtual absl::StatusOr<v1::SessionInfo> GetSession() = 0;

  virtual absl::Status Leave(const std::string& agent_id,
                             const std::string& agent_token) = 0;

  // Times the link re-established its connection and re-sent an
  // experiment (always 0 in process).
  virtual uint64_t reconnects() const = 0;
};

}  // namespace umwelt::harness

#endif  // UMWELT_AGENTS_HARNESS_SESSION_LINK_H_
