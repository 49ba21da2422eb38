// umwelt-fault-agent: the smallest agent that survives its own death, for
// the fault tests. It joins a session (or, given --agent-id and
// --agent-token, takes up an agent that is already in it), writes
// "AGENT_ID TOKEN" to --id-file, and sends one experiment per tick with
// unary Experiment calls until the session ends. Its seq is always tick+1:
// started again after being killed, it asks the session for the open tick
// and sends (tick, tick+1), which the server applies once — a repeat of
// an experiment already pending for that tick joins it rather than
// counting twice.
//
//   umwelt-fault-agent --server ADDR --session ID --id-file PATH
//                      [--agent-id ID --agent-token TOKEN] [--scope D]
#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>

#include "CLI/CLI.hpp"
#include "grpcpp/grpcpp.h"
#include "umwelt/v1/umwelt.grpc.pb.h"

namespace v1 = umwelt::v1;

namespace {
std::chrono::system_clock::time_point In(int seconds) {
  return std::chrono::system_clock::now() + std::chrono::seconds(seconds);
}
}  // namespace

int main(int argc, char** argv) {
  std::string server, session, id_file, agent_id, token;
  double scope = 0;
  CLI::App app{"umwelt-fault-agent: an agent for the fault tests"};
  app.add_option("--server", server)->required();
  app.add_option("--session", session)->required();
  app.add_option("--id-file", id_file)->required();
  app.add_option("--agent-id", agent_id);
  app.add_option("--agent-token", token);
  app.add_option("--scope", scope, "a scoped body of this scope (join only)");
  CLI11_PARSE(app, argc, argv);
  auto channel =
      grpc::CreateChannel(server, grpc::InsecureChannelCredentials());
  auto agents = v1::AgentService::NewStub(channel);
  auto sessions = v1::SessionService::NewStub(channel);
  uint64_t tick = 0;
  if (agent_id.empty()) {
    grpc::ClientContext ctx;
    ctx.set_deadline(In(20));
    v1::JoinRequest req;
    req.set_session_id(session);
    if (scope > 0) req.mutable_body()->mutable_scoped()->set_scope(scope);
    v1::JoinResponse resp;
    if (auto s = agents->Join(&ctx, req, &resp); !s.ok()) {
      std::fprintf(stderr, "Join: %s\n", s.error_message().c_str());
      return 1;
    }
    agent_id = resp.agent_id();
    token = resp.agent_token();
    tick = resp.next_tick();
  } else {
    grpc::ClientContext ctx;
    ctx.set_deadline(In(20));
    v1::GetSessionRequest req;
    req.set_session_id(session);
    v1::GetSessionResponse resp;
    if (auto s = sessions->GetSession(&ctx, req, &resp); !s.ok()) {
      std::fprintf(stderr, "GetSession: %s\n", s.error_message().c_str());
      return 1;
    }
    tick = resp.session().tick();
  }
  {
    const std::string tmp = id_file + ".tmp";
    std::ofstream(tmp) << agent_id << " " << token << "\n";
    std::rename(tmp.c_str(), id_file.c_str());
  }
  while (true) {
    grpc::ClientContext ctx;
    ctx.set_deadline(In(120));
    v1::ExperimentRequest req;
    auto* e = req.mutable_experiment();
    e->set_session_id(session);
    e->set_agent_id(agent_id);
    e->set_agent_token(token);
    e->set_tick(tick);
    e->set_seq(tick + 1);
    e->set_experiment(static_cast<v1::ExperimentType>(1 + tick % 3));
    v1::ExperimentResponse resp;
    const grpc::Status s = agents->Experiment(&ctx, req, &resp);
    if (!s.ok()) {
      // The session's end (its tick limit) is the normal way out.
      if (s.error_code() == grpc::StatusCode::FAILED_PRECONDITION &&
          s.error_message().find("has ended") != std::string::npos) {
        return 0;
      }
      if (s.error_code() == grpc::StatusCode::FAILED_PRECONDITION &&
          s.error_message().find("already resolved") != std::string::npos) {
        // A realtime clock went on without it: on to the open tick.
        grpc::ClientContext gctx;
        gctx.set_deadline(In(20));
        v1::GetSessionRequest greq;
        greq.set_session_id(session);
        v1::GetSessionResponse gresp;
        if (sessions->GetSession(&gctx, greq, &gresp).ok()) {
          tick = gresp.session().tick();
          continue;
        }
      }
      std::fprintf(stderr, "Experiment (tick %llu): %s\n",
                   static_cast<unsigned long long>(tick),
                   s.error_message().c_str());
      return 1;
    }
    tick = resp.result().tick() + 1;
  }
}
