#include <string>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "server/service/experiment_stream_reactor.h"
#include "server/service/service.h"
#include "spdlog/spdlog.h"
#include "wire/body_kind.h"
#include "wire/status.h"

namespace umwelt::service {

grpc::ServerUnaryReactor* AgentServiceImpl::Join(
    grpc::CallbackServerContext* ctx, const v1::JoinRequest* req,
    v1::JoinResponse* resp) {
  gate_->NoteCall();
  auto session = registry_->Get(req->session_id());
  if (!session.ok()) return wire::FinishNow(ctx, session.status());
  auto joined = (*session)->Join(*req);
  if (!joined.ok()) return wire::FinishNow(ctx, joined.status());
  *resp = *std::move(joined);
  spdlog::info("session {}: {} joined ({})", resp->session_id(),
               resp->agent_id(), wire::BodyName(req->body()));
  return wire::FinishNow(ctx, absl::OkStatus());
}

grpc::ServerUnaryReactor* AgentServiceImpl::Leave(
    grpc::CallbackServerContext* ctx, const v1::LeaveRequest* req,
    v1::LeaveResponse* resp) {
  gate_->NoteCall();
  auto session = registry_->Get(req->session_id());
  if (!session.ok()) return wire::FinishNow(ctx, session.status());
  auto score = (*session)->Leave(req->agent_id(), req->agent_token());
  if (!score.ok()) return wire::FinishNow(ctx, score.status());
  *resp->mutable_score() = *std::move(score);
  spdlog::info("session {}: {} left", req->session_id(), req->agent_id());
  return wire::FinishNow(ctx, absl::OkStatus());
}

grpc::ServerUnaryReactor* AgentServiceImpl::Experiment(
    grpc::CallbackServerContext* ctx, const v1::ExperimentRequest* req,
    v1::ExperimentResponse* resp) {
  const v1::Experiment& e = req->experiment();
  if (auto s = gate_->AdmitExperiments(ctx->peer(), 1); !s.ok()) {
    return wire::FinishNow(ctx, s);
  }
  auto session = registry_->Get(e.session_id());
  if (!session.ok()) return wire::FinishNow(ctx, session.status());
  auto* reactor = ctx->DefaultReactor();
  (*session)->Submit(e, [reactor, resp](absl::StatusOr<const v1::Result*> r) {
    if (r.ok()) *resp->mutable_result() = **r;
    reactor->Finish(wire::ToGrpc(r.status()));
  });
  return reactor;
}

grpc::ServerBidiReactor<v1::ExperimentStreamRequest,
                        v1::ExperimentStreamResponse>*
AgentServiceImpl::ExperimentStream(grpc::CallbackServerContext* ctx) {
  return NewExperimentStreamReactor(registry_, gate_, ctx->peer(),
                                    registry_->options().limits.max_batch);
}

}  // namespace umwelt::service
