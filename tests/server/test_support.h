// Helpers shared by the server tests.
#ifndef UMWELT_TESTS_SERVER_TEST_SUPPORT_H_
#define UMWELT_TESTS_SERVER_TEST_SUPPORT_H_

#include <cstdint>

#include "umwelt/v1/umwelt.pb.h"

namespace umwelt::service {

// The experiment `type` of the agent `j` joined as, for (tick, seq).
inline v1::Experiment Exp(const v1::JoinResponse& j, uint64_t tick,
                          uint64_t seq,
                          v1::ExperimentType type = v1::EXPERIMENT_TYPE_STEP) {
  v1::Experiment e;
  e.set_session_id(j.session_id());
  e.set_agent_id(j.agent_id());
  e.set_agent_token(j.agent_token());
  e.set_tick(tick);
  e.set_seq(seq);
  e.set_experiment(type);
  return e;
}

}  // namespace umwelt::service

#endif  // UMWELT_TESTS_SERVER_TEST_SUPPORT_H_
