#include "agents/harness/run.h"

#include <utility>

#include "absl/strings/cord.h"
#include "absl/strings/str_cat.h"

namespace umwelt::harness {
namespace {

constexpr char kUsagePayload[] = "type.umwelt.dev/harness.UsageError";

// Notes whether the join happened, so that Run can tell a refused Join
// (the user's choice of session) from what goes wrong later.
class JoinWatch final : public PlayObserver {
 public:
  explicit JoinWatch(PlayObserver* next) : next_(next) {}
  void OnJoined(const v1::JoinResponse& join,
                const v1::SessionInfo& session) override {
    joined_ = true;
    if (next_ != nullptr) next_->OnJoined(join, session);
  }
  void OnTick(const TickRecord& record) override {
    if (next_ != nullptr) next_->OnTick(record);
  }
  void OnWindow(const WindowReport& window) override {
    if (next_ != nullptr) next_->OnWindow(window);
  }
  bool joined() const { return joined_; }

 private:
  PlayObserver* const next_;
  bool joined_ = false;
};

bool UserInputAtFault(absl::StatusCode code) {
  return code == absl::StatusCode::kInvalidArgument ||
         code == absl::StatusCode::kNotFound ||
         code == absl::StatusCode::kFailedPrecondition;
}

}  // namespace

absl::Status AsUsageError(absl::Status status) {
  status.SetPayload(kUsagePayload, absl::Cord("1"));
  return status;
}

bool IsUsageError(const absl::Status& status) {
  return !status.ok() && status.GetPayload(kUsagePayload).has_value();
}

absl::StatusOr<Report> Run(Policy& policy, const AgentRunOptions& options,
                           PlayObserver* observer) {
  if (options.session_id.has_value() == options.create.has_value()) {
    return AsUsageError(absl::InvalidArgumentError(
        "give either a session to join or a config to create one from"));
  }
  client::ConnectOptions connect = options.link.connect;
  connect.isolated = true;  // the link reconnects on its own
  auto conn = client::Connection::Open(connect);
  if (!conn.ok()) return conn.status();

  std::string session_id;
  if (options.create.has_value()) {
    auto created = (*conn)->CreateSession(*options.create);
    if (!created.ok()) {
      const absl::Status& s = created.status();
      absl::Status refused(s.code(), absl::StrCat("the server refused to "
                                                  "create the session: ",
                                                  s.message()));
      const bool config_at_fault =
          s.code() == absl::StatusCode::kInvalidArgument ||
          s.code() == absl::StatusCode::kResourceExhausted;
      return config_at_fault ? AsUsageError(refused) : refused;
    }
    session_id = created->session().session_id();
  } else {
    session_id = *options.session_id;
  }

  GrpcLink link(session_id, *std::move(conn), options.link);
  JoinWatch watch(observer);
  absl::StatusOr<Report> report = Play(policy, link, options.play, &watch);
  if (!report.ok() && !watch.joined() &&
      UserInputAtFault(report.status().code())) {
    return AsUsageError(absl::Status(
        report.status().code(), absl::StrCat("cannot join session ", session_id,
                                             ": ", report.status().message())));
  }
  return report;
}

absl::StatusOr<v1::Keyframe> FetchKeyframe(
    const client::ConnectOptions& options, const std::string& session_id) {
  auto conn = client::Connection::Unchecked(options);
  v1::StreamTicksRequest request;
  request.set_session_id(session_id);
  auto reader = conn->StreamTicks(request, absl::Now() + options.timeout);
  v1::StreamTicksResponse first;
  if (!reader->Read(&first)) {
    absl::Status s = reader->Finish();
    if (s.ok()) {
      s = absl::UnknownError(absl::StrCat("the tick stream of session ",
                                          session_id, " ended at once"));
    }
    return s;
  }
  // The first message is all that is needed; the stream would go on while
  // the session runs.
  reader->Stop();
  if (!first.has_keyframe()) {
    return absl::InternalError(absl::StrCat("the tick stream of session ",
                                            session_id,
                                            " did not start with a keyframe"));
  }
  return std::move(*first.mutable_keyframe());
}

}  // namespace umwelt::harness
