// libFuzzer target: the server's handling of ExperimentStream requests.
// Each input is a serialized ExperimentStreamRequest; its experiments are
// submitted, in order, to a fresh two-agent lockstep session, as the
// stream reactor submits a batch. So that inputs reach the tick logic and
// not only the token check, an experiment whose session_id, agent_id or
// agent_token is empty gets the session's real one (agent_id "1" or "2"
// names an agent too); any other value is passed as it is.
//
// Whatever the input: every experiment is answered exactly once (with a
// result or an error), a session closed afterwards answers everything
// still pending, and nothing crashes, hangs or grows without bound.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "google/protobuf/stubs/logging.h"
#include "google/protobuf/text_format.h"
#include "server/service/session.h"
#include "server/service/timers.h"
#include "umwelt/v1/umwelt.pb.h"
#include "wire/config.h"

namespace {

namespace service = umwelt::service;
namespace v1 = umwelt::v1;

// At most this many experiments of one input are submitted (each costs a
// few microseconds; a tick at most a few more).
constexpr int kMaxExperiments = 512;

service::Timers& SharedTimers() {
  static auto* timers = new service::Timers();
  return *timers;
}

const umwelt::wire::ResolvedConfig& Config() {
  static const auto* config = [] {
    v1::SessionConfig c;
    if (!google::protobuf::TextFormat::ParseFromString(
            "agents: 2 tick_limit: 64 keyframe_interval: 8 "
            "maze { builtin: 'paper-8x10' }",
            &c)) {
      std::abort();
    }
    auto r = umwelt::wire::Resolve(c, umwelt::wire::Limits(), 7);
    if (!r.ok()) std::abort();
    return new umwelt::wire::ResolvedConfig(*std::move(r));
  }();
  return *config;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  google::protobuf::SetLogHandler(nullptr);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  v1::ExperimentStreamRequest request;
  if (!request.ParseFromArray(data, static_cast<int>(size))) return 0;
  auto session =
      service::Session::Create("s-fuzz", Config(), {}, &SharedTimers());
  if (!session.ok()) std::abort();
  std::vector<v1::JoinResponse> agents;
  for (int i = 0; i < 2; ++i) {
    auto joined = (*session)->Join(v1::JoinRequest());
    if (!joined.ok()) std::abort();
    agents.push_back(*joined);
  }
  // How many times each experiment was answered; shared with callbacks
  // that may run after this function's loop (a tick resolved later).
  auto answers = std::make_shared<std::vector<int>>();
  const int n = std::min(request.experiments_size(), kMaxExperiments);
  answers->resize(n);
  for (int i = 0; i < n; ++i) {
    v1::Experiment e = request.experiments(i);
    if (e.session_id().empty()) e.set_session_id("s-fuzz");
    int who = i % 2;
    if (e.agent_id() == "1" || e.agent_id() == "2") {
      who = e.agent_id()[0] - '1';
      e.clear_agent_id();
    }
    if (e.agent_id().empty()) e.set_agent_id(agents[who].agent_id());
    if (e.agent_token().empty()) e.set_agent_token(agents[who].agent_token());
    if (e.session_id() != "s-fuzz") {
      ++(*answers)[i];  // the registry would answer NOT_FOUND
      continue;
    }
    (*session)->Submit(e, [answers, i](absl::StatusOr<const v1::Result*> r) {
      if (r.ok() && *r == nullptr) std::abort();
      if (!r.ok() && r.status().message().empty()) std::abort();
      ++(*answers)[i];
    });
  }
  (*session)->Close("fuzz input done");
  for (int a : *answers) {
    if (a != 1) std::abort();
  }
  return 0;
}
