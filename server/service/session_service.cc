#include <optional>
#include <string>
#include <utility>

#include "absl/container/flat_hash_set.h"
#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "server/service/service.h"
#include "server/service/tick_stream_reactor.h"
#include "spdlog/spdlog.h"
#include "wire/status.h"

namespace umwelt::service {

grpc::ServerUnaryReactor* SessionServiceImpl::CreateSession(
    grpc::CallbackServerContext* ctx, const v1::CreateSessionRequest* req,
    v1::CreateSessionResponse* resp) {
  if (auto s = gate_->AdmitNewSession(*ctx, "CreateSession", "create");
      !s.ok()) {
    return wire::FinishNow(ctx, s);
  }
  auto session = registry_->Create(req->config());
  if (!session.ok()) {
    spdlog::info("CreateSession refused: {}", session.status().ToString());
    return wire::FinishNow(ctx, session.status());
  }
  *resp->mutable_session() = (*session)->Info();
  resp->set_watch_token((*session)->watch_token());
  spdlog::info("session {} created: maze {}x{}, seed {}, {} ticks, {} agent(s)",
               (*session)->id(), resp->session().width(),
               resp->session().height(), resp->session().config().seed(),
               resp->session().config().tick_limit(),
               resp->session().config().agents());
  return wire::FinishNow(ctx, absl::OkStatus());
}

grpc::ServerUnaryReactor* SessionServiceImpl::GetSession(
    grpc::CallbackServerContext* ctx, const v1::GetSessionRequest* req,
    v1::GetSessionResponse* resp) {
  gate_->NoteCall();
  auto session = registry_->Get(req->session_id());
  if (!session.ok()) return wire::FinishNow(ctx, session.status());
  *resp->mutable_session() = (*session)->Info();
  return wire::FinishNow(ctx, absl::OkStatus());
}

grpc::ServerUnaryReactor* SessionServiceImpl::ListSessions(
    grpc::CallbackServerContext* ctx, const v1::ListSessionsRequest* req,
    v1::ListSessionsResponse* resp) {
  const bool with_config = !req->omit_config();
  if (req->session_ids().empty()) {
    for (const auto& s : registry_->List()) {
      s->FillInfo(resp->add_sessions(), with_config);
    }
  } else {
    absl::flat_hash_set<absl::string_view> listed;
    for (const std::string& id : req->session_ids()) {
      if (!listed.insert(id).second) continue;
      auto session = registry_->Get(id);
      if (session.ok()) (*session)->FillInfo(resp->add_sessions(), with_config);
    }
  }
  return wire::FinishNow(ctx, absl::OkStatus());
}

grpc::ServerUnaryReactor* SessionServiceImpl::CloseSession(
    grpc::CallbackServerContext* ctx, const v1::CloseSessionRequest* req,
    v1::CloseSessionResponse* resp) {
  if (auto s = gate_->CheckAdmin(*ctx, "CloseSession"); !s.ok()) {
    spdlog::info("CloseSession from {} refused: {}", ctx->peer(),
                 std::string(s.message()));
    return wire::FinishNow(ctx, s);
  }
  auto session = registry_->Get(req->session_id());
  if (!session.ok()) return wire::FinishNow(ctx, session.status());
  (*session)->Close("closed by CloseSession");
  *resp->mutable_session() = (*session)->Info();
  spdlog::info("session {} closed", req->session_id());
  return wire::FinishNow(ctx, absl::OkStatus());
}

grpc::ServerWriteReactor<v1::StreamTicksResponse>*
SessionServiceImpl::StreamTicks(grpc::CallbackServerContext* ctx,
                                const v1::StreamTicksRequest* req) {
  std::optional<uint64_t> from;
  if (req->has_from_tick()) from = req->from_tick();
  auto session = registry_->Get(req->session_id());
  if (session.ok()) {
    if (auto s = gate_->CheckWatch(*ctx, req->session_id(),
                                   (*session)->watch_token());
        !s.ok()) {
      session = s;
    }
  }
  return NewTickStreamReactor(std::move(session), from);
}

}  // namespace umwelt::service
