// What a call passes before it reaches the registry: the admin token of
// CreateSession and CloseSession, the watch token of a protected session's
// StreamTicks, the per-connection rate of experiments, and the drain that
// precedes a shutdown. One Gate per server, shared by its services;
// thread-safe.
//
// Tokens travel as the call metadata "authorization: Bearer TOKEN". They
// are compared in constant time and never logged; a refusal names what was
// missing, never the token.
#ifndef UMWELT_SERVER_SERVICE_GATE_H_
#define UMWELT_SERVER_SERVICE_GATE_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "grpcpp/server_context.h"

namespace umwelt::service {

// The metadata key of bearer tokens (gRPC keys are lower case).
inline constexpr char kAuthorizationKey[] = "authorization";
// Admin tokens shorter than this are refused at start: a token an attacker
// can guess protects nothing.
inline constexpr size_t kMinAdminTokenLength = 16;

// 128 random bits (getrandom) as 32 lower-case hex digits.
std::string RandomToken();

// Whether two secrets are equal, in time that depends only on their
// lengths.
bool SecretEquals(absl::string_view a, absl::string_view b);

// The TOKEN of the "authorization: Bearer TOKEN" metadata of a call;
// nullopt when the call carries none (or no "Bearer " value).
std::optional<std::string> BearerToken(const grpc::ServerContextBase& ctx);

// The admin token in `path`, surrounding white space removed.
// INVALID_ARGUMENT naming the file when it cannot be read, or the token is
// shorter than kMinAdminTokenLength or holds white space or control
// characters.
absl::StatusOr<std::string> ReadAdminToken(const std::string& path);

// A token bucket per connection: each connection may take `rate` tokens a
// second, with bursts of up to `rate`. Connections idle for a minute are
// forgotten. Thread-safe.
class ConnectionRates {
 public:
  // rate 0: no limit.
  explicit ConnectionRates(uint32_t rate) : rate_(rate) {}
  // Takes `n` tokens from the bucket of `connection` at `now`; false (and
  // nothing taken) when it holds fewer.
  bool Take(const std::string& connection, int n, absl::Time now);
  uint32_t rate() const { return rate_; }

 private:
  struct Bucket {
    double tokens = 0;
    absl::Time updated;
  };
  const uint32_t rate_;
  absl::Mutex mu_;
  absl::flat_hash_map<std::string, Bucket> buckets_ ABSL_GUARDED_BY(mu_);
  absl::Time last_sweep_ ABSL_GUARDED_BY(mu_) = absl::InfinitePast();
};

struct GateOptions {
  // Empty: CreateSession and CloseSession are open to every caller.
  std::string admin_token;
  // Experiments per second and connection; 0: no limit.
  uint32_t max_experiments_per_second = 0;
};

class Gate {
 public:
  explicit Gate(GateOptions options)
      : admin_token_(std::move(options.admin_token)),
        rates_(options.max_experiments_per_second) {}

  // OK without an admin token configured or with the right one.
  // UNAUTHENTICATED when the call carries no token, PERMISSION_DENIED when
  // it carries another; `rpc` names the call in the message.
  absl::Status CheckAdmin(const grpc::ServerContextBase& ctx,
                          absl::string_view rpc) const;

  // OK when `watch_token` is empty (a public session), or the call carries
  // it or the admin token. UNAUTHENTICATED / PERMISSION_DENIED as
  // CheckAdmin, naming `session_id`.
  absl::Status CheckWatch(const grpc::ServerContextBase& ctx,
                          absl::string_view session_id,
                          absl::string_view watch_token) const;

  // The recording of a session whose config has WATCH_ACCESS_TOKEN (its
  // watch token is not kept in the file): OK with the admin token only;
  // PERMISSION_DENIED when this server has no admin token, for then no one
  // may read it.
  absl::Status CheckProtectedRecording(const grpc::ServerContextBase& ctx,
                                       absl::string_view session_id) const;

  // Admits `n` experiments from `connection` (a call's peer address,
  // ServerContextBase::peer(): one per TCP connection). RESOURCE_EXHAUSTED
  // naming max_experiments_per_second when it is over its rate.
  absl::Status AdmitExperiments(const std::string& connection, int n);

  // Whether `rpc`, which makes a new session, may run: CheckAdmin, then
  // UNAVAILABLE while draining ("<verb> the session on another server").
  // Refusals are logged with the caller's address.
  absl::Status AdmitNewSession(const grpc::ServerContextBase& ctx,
                               absl::string_view rpc,
                               absl::string_view verb) const;

  // From StartDrain on, draining() is true: new sessions are refused with
  // UNAVAILABLE while running ones go on.
  void StartDrain() { draining_.store(true); }
  bool draining() const { return draining_.load(); }

  // While draining: notes that an agent called (an experiment, a stream, a
  // Join, a Leave, a GetSession), for WaitForQuiet. Cheap otherwise.
  void NoteCall();
  // Blocks until no call has been noted for `quiet`, counting from now
  // too when `from_now`, or until `until`.
  void WaitForQuiet(absl::Duration quiet, absl::Time until,
                    bool from_now) const;

  // Calls that stay open across sessions (ExperimentStream) register here
  // to be told when the server stops, so that they end themselves with
  // UNAVAILABLE before the gRPC server's grace runs out and cancels them.
  // `stop` runs once, from Stop(), or at once when Stop() has already run;
  // it runs under the gate's stream lock, which Unregister also takes, so
  // a call that unregisters (before it is deleted) never sees it run later.
  uint64_t RegisterStream(std::function<void()> stop);
  void UnregisterStream(uint64_t handle);
  // Runs every registered `stop`. Idempotent.
  void Stop();

 private:
  const std::string admin_token_;
  ConnectionRates rates_;
  std::atomic<bool> draining_{false};
  std::atomic<int64_t> last_call_ns_{0};  // absl::GetCurrentTimeNanos()
  absl::Mutex streams_mu_;
  bool stopped_ ABSL_GUARDED_BY(streams_mu_) = false;
  uint64_t next_stream_ ABSL_GUARDED_BY(streams_mu_) = 0;
  absl::flat_hash_map<uint64_t, std::function<void()>> streams_
      ABSL_GUARDED_BY(streams_mu_);
};

}  // namespace umwelt::service

#endif  // UMWELT_SERVER_SERVICE_GATE_H_
