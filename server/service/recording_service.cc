#include "server/service/recording_service.h"

#include <dirent.h>
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <deque>
#include <memory>
#include <optional>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "server/record/recording.h"
#include "spdlog/spdlog.h"
#include "wire/status.h"

namespace umwelt::service {
namespace {

absl::Status RequireRecording(const std::string& dir) {
  if (dir.empty()) {
    return absl::FailedPreconditionError(
        "this server records nothing (started with --no-record)");
  }
  return absl::OkStatus();
}

// A message about the file at `path` as a client may read it: the
// recording named, never the server's file system.
std::string ForClient(absl::string_view message, const std::string& path,
                      const std::string& name) {
  if (path.empty()) return std::string(message);
  return absl::StrReplaceAll(message,
                             {{path, absl::StrCat("recording ", name)}});
}

absl::Status ForClient(const absl::Status& s, const std::string& path,
                       const std::string& name) {
  if (absl::IsNotFound(s)) {
    return absl::NotFoundError(absl::StrCat(
        "no recording ", name,
        " on this server (ListRecordings names those it holds; a session's "
        "recording appears once the session has started)"));
  }
  return absl::Status(s.code(), ForClient(s.message(), path, name));
}

// Streams a recording's Tick and Keyframe entries, then a StreamEnd.
class RecordingStreamReactor
    : public grpc::ServerWriteReactor<v1::StreamRecordingResponse> {
 public:
  // `path` is the file's path on the server, kept out of what the client
  // is told.
  void Begin(absl::StatusOr<std::unique_ptr<record::RecordingReader>> reader,
             const std::string& name, const std::string& path,
             std::optional<uint64_t> from_tick) {
    path_ = path;
    if (!reader.ok()) {
      absl::Status s = ForClient(reader.status(), path, name);
      if (!absl::IsNotFound(s) && !absl::IsInvalidArgument(s) &&
          !absl::IsUnauthenticated(s) && !absl::IsPermissionDenied(s)) {
        s = absl::FailedPreconditionError(s.message());
      }
      Finish(wire::ToGrpc(s));
      return;
    }
    reader_ = *std::move(reader);
    name_ = name;
    if (from_tick) {
      if (auto s = Seek(*from_tick); !s.ok()) {
        Finish(wire::ToGrpc(s));
        return;
      }
    }
    Pump();
  }

  void OnWriteDone(bool ok) override {
    if (!ok) {
      Finish(grpc::Status(grpc::StatusCode::CANCELLED, "the viewer left"));
      return;
    }
    Pump();
  }

  void OnDone() override { delete this; }

 private:
  // Converts a stream entry; false for the others (inputs, joins, …).
  static bool ToMessage(const v1::RecordingEntry& entry,
                        v1::StreamRecordingResponse* out) {
    if (entry.has_tick()) {
      *out->mutable_tick() = entry.tick();
    } else if (entry.has_keyframe()) {
      *out->mutable_keyframe() = entry.keyframe();
    } else {
      return false;
    }
    return true;
  }

  // Buffers from the newest keyframe at or before `from` up to the first
  // message past it.
  absl::Status Seek(uint64_t from) {
    v1::RecordingEntry entry;
    bool found = false;
    while (reader_->Next(&entry)) {
      if (entry.has_end()) last_end_ = entry.end();
      if (entry.has_keyframe() && entry.keyframe().tick() <= from) {
        buffer_.clear();
        found = true;
      }
      v1::StreamRecordingResponse msg;
      if (!ToMessage(entry, &msg)) continue;
      if (msg.has_tick()) last_tick_ = msg.tick().tick() + 1;
      if (!found) continue;
      const bool past = (msg.has_tick() && msg.tick().tick() >= from) ||
                        (msg.has_keyframe() && msg.keyframe().tick() > from);
      buffer_.push_back(std::move(msg));
      if (past) return absl::OkStatus();
    }
    if (!reader_->status().ok()) {
      return absl::FailedPreconditionError(
          ForClient(reader_->status().message(), path_, name_));
    }
    if (!found) {
      return absl::FailedPreconditionError(absl::StrCat(
          "recording ", name_, " has no keyframe at or before tick ", from));
    }
    if (from > last_tick_) {
      return absl::FailedPreconditionError(
          absl::StrCat("from_tick ", from, " lies past the end of recording ",
                       name_, " (tick ", last_tick_, ")"));
    }
    at_end_ = true;
    return absl::OkStatus();
  }

  void Pump() {
    out_.Clear();
    if (!buffer_.empty()) {
      out_ = std::move(buffer_.front());
      buffer_.pop_front();
      StartWrite(&out_);
      return;
    }
    v1::RecordingEntry entry;
    while (!at_end_ && reader_->Next(&entry)) {
      if (entry.has_end()) last_end_ = entry.end();
      if (ToMessage(entry, &out_)) {
        if (out_.has_tick()) last_tick_ = out_.tick().tick() + 1;
        StartWrite(&out_);
        return;
      }
    }
    if (!reader_->status().ok()) {
      Finish(wire::ToGrpc(absl::DataLossError(
          absl::StrCat("recording ", name_, ": ",
                       ForClient(reader_->status().message(), path_, name_)))));
      return;
    }
    auto* end = out_.mutable_end();
    end->set_reason(v1::StreamEnd::REASON_SESSION_ENDED);
    std::string how;
    if (last_end_) {
      how = absl::StrCat("complete: ", last_end_->message());
    } else if (auto w = reader_->warning()) {
      how = absl::StrCat("incomplete: ", *w);
    } else {
      how = "incomplete: it ends without the session's end";
    }
    end->set_message(absl::StrCat(
        "recording ", name_, " of session ", reader_->header().session_id(),
        " ends at tick ", last_tick_, " (", how, ")"));
    // The end and the status in one operation. (StartWriteLast followed by
    // Finish from OnWriteDone can hang: gRPC may hold a last write until
    // the Finish that is to send it with the trailing metadata, so the
    // write never completes and OnWriteDone never comes.)
    StartWriteAndFinish(&out_, grpc::WriteOptions(), grpc::Status::OK);
  }

  std::unique_ptr<record::RecordingReader> reader_;
  std::string path_;
  std::string name_;
  std::deque<v1::StreamRecordingResponse> buffer_;
  std::optional<v1::RecordingEnd> last_end_;
  uint64_t last_tick_ = 0;
  bool at_end_ = false;
  v1::StreamRecordingResponse out_;  // owned by the write in progress
};

}  // namespace

grpc::ServerUnaryReactor* RecordingServiceImpl::ListRecordings(
    grpc::CallbackServerContext* ctx, const v1::ListRecordingsRequest*,
    v1::ListRecordingsResponse* resp) {
  if (auto s = RequireRecording(record_dir_); !s.ok()) {
    return wire::FinishNow(ctx, s);
  }
  DIR* dir = opendir(record_dir_.c_str());
  if (dir == nullptr) {
    spdlog::warn("ListRecordings: cannot read {}: {}", record_dir_,
                 std::strerror(errno));
    return wire::FinishNow(
        ctx, absl::UnavailableError(
                 "cannot read the server's record directory (its log says "
                 "why)"));
  }
  std::vector<std::string> names;
  while (dirent* e = readdir(dir)) {
    if (record::ValidateRecordingName(e->d_name).ok()) {
      names.emplace_back(e->d_name);
    }
  }
  closedir(dir);
  std::sort(names.begin(), names.end());
  for (const auto& name : names) {
    const std::string path = absl::StrCat(record_dir_, "/", name);
    struct stat st {};
    if (stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) continue;
    auto* r = resp->add_recordings();
    r->set_name(name);
    r->set_size_bytes(static_cast<uint64_t>(st.st_size));
    r->set_modified_unix_s(st.st_mtime);
    auto reader = record::RecordingReader::OpenFile(path);
    if (!reader.ok()) {
      r->set_error(ForClient(reader.status().message(), path, name));
      continue;
    }
    r->set_session_id((*reader)->header().session_id());
    *r->mutable_config() = (*reader)->header().config();
  }
  return wire::FinishNow(ctx, absl::OkStatus());
}

grpc::ServerWriteReactor<v1::StreamRecordingResponse>*
RecordingServiceImpl::StreamRecording(grpc::CallbackServerContext* ctx,
                                      const v1::StreamRecordingRequest* req) {
  auto* reactor = new RecordingStreamReactor();
  std::optional<uint64_t> from;
  if (req->has_from_tick()) from = req->from_tick();
  absl::Status s = RequireRecording(record_dir_);
  if (s.ok()) s = record::ValidateRecordingName(req->name());
  if (!s.ok()) {
    reactor->Begin(s, req->name(), "", from);
    return reactor;
  }
  const std::string path = absl::StrCat(record_dir_, "/", req->name());
  auto reader = record::RecordingReader::OpenFile(path);
  if (reader.ok() &&
      (*reader)->header().config().watch_access() == v1::WATCH_ACCESS_TOKEN) {
    s = gate_->CheckProtectedRecording(*ctx, (*reader)->header().session_id());
    if (!s.ok()) {
      reactor->Begin(s, req->name(), path, from);
      return reactor;
    }
  }
  reactor->Begin(std::move(reader), req->name(), path, from);
  return reactor;
}

grpc::ServerUnaryReactor* RecordingServiceImpl::ForkSession(
    grpc::CallbackServerContext* ctx, const v1::ForkSessionRequest* req,
    v1::ForkSessionResponse* resp) {
  if (auto s = gate_->AdmitNewSession(*ctx, "ForkSession", "fork"); !s.ok()) {
    return wire::FinishNow(ctx, s);
  }
  auto session = registry_->Fork(*req);
  if (!session.ok()) {
    spdlog::info("ForkSession refused: {}", session.status().ToString());
    return wire::FinishNow(ctx, session.status());
  }
  *resp->mutable_session() = (*session)->Info();
  resp->set_watch_token((*session)->watch_token());
  spdlog::info("session {} forked at tick {}: {} bod{} waiting for agents",
               (*session)->id(), req->state().tick(),
               req->state().bodies_size(),
               req->state().bodies_size() == 1 ? "y" : "ies");
  return wire::FinishNow(ctx, absl::OkStatus());
}

}  // namespace umwelt::service
