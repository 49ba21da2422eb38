// The server's sessions: creation within the limits, lookup, listing,
// reaping of ended sessions after their time to live. Thread-safe.
#ifndef UMWELT_SERVER_SERVICE_REGISTRY_H_
#define UMWELT_SERVER_SERVICE_REGISTRY_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "server/service/recorder.h"
#include "server/service/session.h"
#include "server/service/timers.h"
#include "wire/config.h"

namespace umwelt::service {

struct RegistryOptions {
  wire::Limits limits;
  SessionOptions session;
  // How long an ended session stays readable (GetSession, late watchers).
  absl::Duration session_ttl = absl::Minutes(10);
  // Records every session when set (umwelt-server --record-dir).
  std::shared_ptr<Recorder> recorder;
};

class Registry {
 public:
  explicit Registry(RegistryOptions options);
  // Closes every session.
  ~Registry();

  // INVALID_ARGUMENT for a bad config; RESOURCE_EXHAUSTED when
  // max_sessions sessions are running.
  absl::StatusOr<std::shared_ptr<Session>> Create(
      const v1::SessionConfig& config);
  // A session in a recorded state (RecordingService.ForkSession; see
  // Session::CreateFromState). INVALID_ARGUMENT for a config or state that
  // does not fit; RESOURCE_EXHAUSTED at max_sessions.
  absl::StatusOr<std::shared_ptr<Session>> Fork(
      const v1::ForkSessionRequest& request);
  // NOT_FOUND for an unknown or reaped id; INVALID_ARGUMENT for an empty
  // one.
  absl::StatusOr<std::shared_ptr<Session>> Get(const std::string& id) const;
  // Oldest first.
  std::vector<std::shared_ptr<Session>> List() const;
  // Forgets sessions that ended more than session_ttl ago.
  void Reap();
  // Closes every session for shutdown (pending experiments fail
  // UNAVAILABLE, watchers are told the server stops); later Creates fail
  // UNAVAILABLE. The number of sessions that were still running.
  size_t CloseAll(absl::string_view why);

  const RegistryOptions& options() const { return options_; }

 private:
  void ScheduleReap();
  // Checks max_sessions and makes a new id.
  absl::StatusOr<std::string> NewId();
  void Add(const std::shared_ptr<Session>& session);

  const RegistryOptions options_;
  mutable absl::Mutex mu_;
  absl::flat_hash_map<std::string, std::shared_ptr<Session>> sessions_
      ABSL_GUARDED_BY(mu_);
  std::vector<std::string> order_ ABSL_GUARDED_BY(mu_);  // oldest first
  uint64_t created_ ABSL_GUARDED_BY(mu_) = 0;
  bool closed_ ABSL_GUARDED_BY(mu_) = false;
  // Last, so that its thread stops before the sessions are destroyed.
  Timers timers_;
};

}  // namespace umwelt::service

#endif  // UMWELT_SERVER_SERVICE_REGISTRY_H_
