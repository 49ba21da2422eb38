#include "server/service/gate.h"

#include <sys/random.h>

#include <algorithm>
#include <cstring>

#include "absl/strings/ascii.h"
#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "spdlog/spdlog.h"
#include "wire/token_file.h"

namespace umwelt::service {

std::string RandomToken() {
  constexpr size_t kBytes = 16;
  std::string raw(kBytes, '\0');
  size_t got = 0;
  while (got < kBytes) {
    const ssize_t n = getrandom(raw.data() + got, kBytes - got, 0);
    if (n > 0) got += static_cast<size_t>(n);
  }
  return absl::BytesToHexString(raw);
}

bool SecretEquals(absl::string_view a, absl::string_view b) {
  if (a.size() != b.size()) return false;
  // Every byte is compared whatever differs, eight at a time (it runs for
  // every experiment).
  uint64_t diff = 0;
  size_t i = 0;
  for (; i + 8 <= a.size(); i += 8) {
    uint64_t x, y;
    std::memcpy(&x, a.data() + i, 8);
    std::memcpy(&y, b.data() + i, 8);
    diff |= x ^ y;
  }
  for (; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

std::optional<std::string> BearerToken(const grpc::ServerContextBase& ctx) {
  const auto& metadata = ctx.client_metadata();
  auto it = metadata.find(kAuthorizationKey);
  if (it == metadata.end()) return std::nullopt;
  absl::string_view value(it->second.data(), it->second.size());
  constexpr absl::string_view kBearer = "Bearer ";
  if (!absl::StartsWithIgnoreCase(value, kBearer)) return std::nullopt;
  value.remove_prefix(kBearer.size());
  value = absl::StripAsciiWhitespace(value);
  if (value.empty()) return std::nullopt;
  return std::string(value);
}

absl::StatusOr<std::string> ReadAdminToken(const std::string& path) {
  return wire::ReadTokenFile("--admin-token-file", path, kMinAdminTokenLength);
}

bool ConnectionRates::Take(const std::string& connection, int n,
                           absl::Time now) {
  if (rate_ == 0) return true;
  const double capacity = rate_;
  absl::MutexLock lock(&mu_);
  // Forget connections idle for a minute (a full bucket is what a new one
  // gets anyway), at most once a minute.
  if (now - last_sweep_ > absl::Minutes(1)) {
    absl::erase_if(buckets_, [&](const auto& entry) {
      return now - entry.second.updated > absl::Minutes(1);
    });
    last_sweep_ = now;
  }
  auto [it, inserted] = buckets_.try_emplace(connection);
  Bucket& b = it->second;
  if (inserted) {
    b.tokens = capacity;
  } else {
    const double elapsed = absl::ToDoubleSeconds(now - b.updated);
    if (elapsed > 0) b.tokens = std::min(capacity, b.tokens + elapsed * rate_);
  }
  b.updated = std::max(b.updated, now);
  if (b.tokens < n) return false;
  b.tokens -= n;
  return true;
}

namespace {

absl::Status CheckToken(const grpc::ServerContextBase& ctx,
                        absl::string_view want, absl::string_view also,
                        absl::string_view needs, absl::string_view hint) {
  auto got = BearerToken(ctx);
  if (!got.has_value()) {
    return absl::UnauthenticatedError(
        absl::StrCat(needs, ", and the call carries none; ", hint));
  }
  // Both comparisons run, whatever the first one found.
  const bool first = SecretEquals(*got, want);
  const bool second = !also.empty() && SecretEquals(*got, also);
  if (!(first || second)) {
    return absl::PermissionDeniedError(
        absl::StrCat(needs, ", and the call carries another token"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status Gate::CheckAdmin(const grpc::ServerContextBase& ctx,
                              absl::string_view rpc) const {
  if (admin_token_.empty()) return absl::OkStatus();
  return CheckToken(ctx, admin_token_, "",
                    absl::StrCat(rpc, " needs this server's admin token"),
                    "send the metadata 'authorization: Bearer <token>' "
                    "(umwelt --admin-token-file FILE)");
}

absl::Status Gate::AdmitNewSession(const grpc::ServerContextBase& ctx,
                                   absl::string_view rpc,
                                   absl::string_view verb) const {
  if (auto s = CheckAdmin(ctx, rpc); !s.ok()) {
    spdlog::info("{} from {} refused: {}", std::string(rpc), ctx.peer(),
                 std::string(s.message()));
    return s;
  }
  if (draining()) {
    return absl::UnavailableError(
        absl::StrCat("the server is draining before it stops; ", verb,
                     " the session on another server"));
  }
  return absl::OkStatus();
}

absl::Status Gate::CheckWatch(const grpc::ServerContextBase& ctx,
                              absl::string_view session_id,
                              absl::string_view watch_token) const {
  if (watch_token.empty()) return absl::OkStatus();
  return CheckToken(
      ctx, watch_token, admin_token_,
      absl::StrCat("watching session ", session_id,
                   " needs its watch token (its config has watch_access "
                   "WATCH_ACCESS_TOKEN)"),
      "send the metadata 'authorization: Bearer <token>' with the "
      "watch_token CreateSession returned (umwelt --watch-token-file FILE)");
}

absl::Status Gate::CheckProtectedRecording(const grpc::ServerContextBase& ctx,
                                           absl::string_view session_id) const {
  const std::string what =
      absl::StrCat("the recording of session ", session_id,
                   ", which was watched by token, is served to the admin "
                   "token only");
  if (admin_token_.empty()) {
    return absl::PermissionDeniedError(
        absl::StrCat(what, ", and this server has none (--admin-token-file)"));
  }
  return CheckToken(ctx, admin_token_, "", what,
                    "send the metadata 'authorization: Bearer <token>' "
                    "(umwelt --admin-token-file FILE)");
}

void Gate::NoteCall() {
  if (draining()) {
    last_call_ns_.store(absl::GetCurrentTimeNanos(), std::memory_order_relaxed);
  }
}

void Gate::WaitForQuiet(absl::Duration quiet, absl::Time until,
                        bool from_now) const {
  const absl::Time start = from_now ? absl::Now() : absl::InfinitePast();
  while (true) {
    const absl::Time last = std::max(
        start,
        absl::FromUnixNanos(last_call_ns_.load(std::memory_order_relaxed)));
    const absl::Time now = absl::Now();
    if (now - last >= quiet || now >= until) return;
    absl::SleepFor(std::min(last + quiet, until) - now);
  }
}

absl::Status Gate::AdmitExperiments(const std::string& connection, int n) {
  NoteCall();
  if (rates_.rate() == 0) return absl::OkStatus();
  if (rates_.Take(connection, n, absl::Now())) return absl::OkStatus();
  return absl::ResourceExhaustedError(absl::StrCat(
      "this connection sends experiments faster than the server limit "
      "max_experiments_per_second=",
      rates_.rate(), "; slow down and send again"));
}

uint64_t Gate::RegisterStream(std::function<void()> stop) {
  NoteCall();
  absl::MutexLock lock(&streams_mu_);
  const uint64_t handle = ++next_stream_;
  if (stopped_) {
    stop();
  } else {
    streams_.emplace(handle, std::move(stop));
  }
  return handle;
}

void Gate::UnregisterStream(uint64_t handle) {
  absl::MutexLock lock(&streams_mu_);
  streams_.erase(handle);
}

void Gate::Stop() {
  absl::MutexLock lock(&streams_mu_);
  if (stopped_) return;
  stopped_ = true;
  for (auto& [_, stop] : streams_) stop();
  streams_.clear();
}

}  // namespace umwelt::service
