// The gRPC services of umwelt.v1 (callback API) over a Registry, one file
// each (server_service.cc, session_service.cc, agent_service.cc; the
// recording service is recording_service.h), with the two stream reactors
// in files of their own. Reactions
// never block: an experiment's RPC finishes when its tick resolves, from
// whichever thread resolves it. Every call passes the server's Gate
// (tokens, rates, drain) first; the registry and the gate must outlive the
// services.
#ifndef UMWELT_SERVER_SERVICE_SERVICE_H_
#define UMWELT_SERVER_SERVICE_SERVICE_H_

#include <string>

#include "server/service/gate.h"
#include "server/service/registry.h"
#include "umwelt/v1/umwelt.grpc.pb.h"

namespace umwelt::service {

class ServerServiceImpl final : public v1::ServerService::CallbackService {
 public:
  explicit ServerServiceImpl(const Registry* registry) : registry_(registry) {}
  grpc::ServerUnaryReactor* GetServerInfo(
      grpc::CallbackServerContext* ctx, const v1::GetServerInfoRequest* req,
      v1::GetServerInfoResponse* resp) override;

 private:
  const Registry* registry_;
};

class SessionServiceImpl final : public v1::SessionService::CallbackService {
 public:
  SessionServiceImpl(Registry* registry, Gate* gate)
      : registry_(registry), gate_(gate) {}
  grpc::ServerUnaryReactor* CreateSession(
      grpc::CallbackServerContext* ctx, const v1::CreateSessionRequest* req,
      v1::CreateSessionResponse* resp) override;
  grpc::ServerUnaryReactor* GetSession(grpc::CallbackServerContext* ctx,
                                       const v1::GetSessionRequest* req,
                                       v1::GetSessionResponse* resp) override;
  grpc::ServerUnaryReactor* ListSessions(
      grpc::CallbackServerContext* ctx, const v1::ListSessionsRequest* req,
      v1::ListSessionsResponse* resp) override;
  grpc::ServerUnaryReactor* CloseSession(
      grpc::CallbackServerContext* ctx, const v1::CloseSessionRequest* req,
      v1::CloseSessionResponse* resp) override;
  grpc::ServerWriteReactor<v1::StreamTicksResponse>* StreamTicks(
      grpc::CallbackServerContext* ctx,
      const v1::StreamTicksRequest* req) override;

 private:
  Registry* registry_;
  Gate* gate_;
};

class AgentServiceImpl final : public v1::AgentService::CallbackService {
 public:
  AgentServiceImpl(Registry* registry, Gate* gate)
      : registry_(registry), gate_(gate) {}
  grpc::ServerUnaryReactor* Join(grpc::CallbackServerContext* ctx,
                                 const v1::JoinRequest* req,
                                 v1::JoinResponse* resp) override;
  grpc::ServerUnaryReactor* Leave(grpc::CallbackServerContext* ctx,
                                  const v1::LeaveRequest* req,
                                  v1::LeaveResponse* resp) override;
  grpc::ServerUnaryReactor* Experiment(grpc::CallbackServerContext* ctx,
                                       const v1::ExperimentRequest* req,
                                       v1::ExperimentResponse* resp) override;
  grpc::ServerBidiReactor<v1::ExperimentStreamRequest,
                          v1::ExperimentStreamResponse>*
  ExperimentStream(grpc::CallbackServerContext* ctx) override;

 private:
  Registry* registry_;
  Gate* gate_;
};

}  // namespace umwelt::service

#endif  // UMWELT_SERVER_SERVICE_SERVICE_H_
