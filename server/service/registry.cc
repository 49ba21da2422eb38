#include "server/service/registry.h"

#include <sys/random.h>

#include <algorithm>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/string_view.h"

namespace umwelt::service {
namespace {

uint64_t RandomU64() {
  uint64_t v = 0;
  while (getrandom(&v, sizeof v, 0) != static_cast<ssize_t>(sizeof v)) {
  }
  return v;
}

// The sessions check what the server's limits bound in their experiments.
RegistryOptions WithSessionLimits(RegistryOptions options) {
  options.session.max_annotation_bytes = options.limits.max_annotation_bytes;
  return options;
}

}  // namespace

Registry::Registry(RegistryOptions options)
    : options_(WithSessionLimits(std::move(options))) {
  ScheduleReap();
}

Registry::~Registry() { (void)CloseAll("the server is shutting down"); }

void Registry::ScheduleReap() {
  // The registry outlives its timers (a member), so `this` is safe here.
  timers_.At(absl::Now() + absl::Seconds(5), [this] {
    Reap();
    ScheduleReap();
  });
}

absl::StatusOr<std::string> Registry::NewId() {
  absl::MutexLock lock(&mu_);
  if (closed_) {
    return absl::UnavailableError("the server is shutting down");
  }
  size_t running = 0;
  for (const auto& [_, s] : sessions_) running += s->ended() ? 0 : 1;
  if (running >= options_.limits.max_sessions) {
    return absl::ResourceExhaustedError(
        absl::StrCat("the server already runs its max_sessions=",
                     options_.limits.max_sessions,
                     " sessions; close one or wait for one to end"));
  }
  return absl::StrFormat("s-%04d-%06x", ++created_, RandomU64() & 0xffffff);
}

void Registry::Add(const std::shared_ptr<Session>& session) {
  absl::MutexLock lock(&mu_);
  sessions_[session->id()] = session;
  order_.push_back(session->id());
}

absl::StatusOr<std::shared_ptr<Session>> Registry::Create(
    const v1::SessionConfig& config) {
  auto resolved = wire::Resolve(config, options_.limits, RandomU64());
  if (!resolved.ok()) return resolved.status();
  Reap();
  auto id = NewId();
  if (!id.ok()) return id.status();
  auto session = Session::Create(
      *id, *std::move(resolved), options_.session, &timers_,
      options_.recorder ? options_.recorder->ForSession(*id) : nullptr);
  if (!session.ok()) return session.status();
  Add(*session);
  return *session;
}

absl::StatusOr<std::shared_ptr<Session>> Registry::Fork(
    const v1::ForkSessionRequest& request) {
  v1::SessionConfig config = request.config();
  if (!config.has_seed()) {
    return absl::InvalidArgumentError(
        "config.seed is unset; a forked session continues the recorded "
        "session's seed");
  }
  if (!request.name().empty()) config.set_name(request.name());
  uint32_t active = 0;
  for (const auto& b : request.state().bodies()) active += b.active() ? 1 : 0;
  config.set_agents(std::max<uint32_t>(active, 1));
  if (config.limits().has_max_agents() &&
      config.limits().max_agents() <
          static_cast<uint32_t>(request.state().bodies_size())) {
    config.mutable_limits()->set_max_agents(
        static_cast<uint32_t>(request.state().bodies_size()));
  }
  auto resolved = wire::Resolve(config, options_.limits, RandomU64());
  if (!resolved.ok()) return resolved.status();
  Reap();
  auto id = NewId();
  if (!id.ok()) return id.status();
  auto session = Session::CreateFromState(
      *id, *std::move(resolved), request.state(), options_.session, &timers_,
      options_.recorder ? options_.recorder->ForSession(*id) : nullptr);
  if (!session.ok()) return session.status();
  Add(*session);
  return *session;
}

absl::StatusOr<std::shared_ptr<Session>> Registry::Get(
    const std::string& id) const {
  if (id.empty()) {
    return absl::InvalidArgumentError(
        "session_id is empty; pass the id CreateSession returned");
  }
  absl::ReaderMutexLock lock(&mu_);
  auto it = sessions_.find(id);
  if (it == sessions_.end()) {
    return absl::NotFoundError(absl::StrCat(
        "no session '", id, "' (unknown, or ended and reaped after ",
        absl::FormatDuration(options_.session_ttl), ")"));
  }
  return it->second;
}

std::vector<std::shared_ptr<Session>> Registry::List() const {
  absl::ReaderMutexLock lock(&mu_);
  std::vector<std::shared_ptr<Session>> out;
  out.reserve(order_.size());
  for (const auto& id : order_) out.push_back(sessions_.at(id));
  return out;
}

void Registry::Reap() {
  const absl::Time cutoff = absl::Now() - options_.session_ttl;
  std::vector<std::shared_ptr<Session>> reaped;  // destroyed unlocked
  absl::MutexLock lock(&mu_);
  order_.erase(std::remove_if(order_.begin(), order_.end(),
                              [&](const std::string& id) {
                                auto it = sessions_.find(id);
                                if (it->second->ended_at() > cutoff) {
                                  return false;
                                }
                                reaped.push_back(std::move(it->second));
                                sessions_.erase(it);
                                return true;
                              }),
               order_.end());
}

size_t Registry::CloseAll(absl::string_view why) {
  std::vector<std::shared_ptr<Session>> all;
  {
    absl::MutexLock lock(&mu_);
    closed_ = true;
    for (const auto& [_, s] : sessions_) all.push_back(s);
  }
  size_t running = 0;
  for (const auto& s : all) {
    running += s->ended() ? 0 : 1;
    s->Close(why, /*server_stopping=*/true);
  }
  return running;
}

}  // namespace umwelt::service
