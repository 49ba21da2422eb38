// umwelt-rl: the reinforcement learning agent of the paper as a gRPC client.
//
//   umwelt-rl --embedded --scope 12             # a demo on its own server
//   umwelt-rl --session ID --scope 4 --algo q
//
// The shared flags, output and exit codes are in agents/harness/cli.h.
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "agents/harness/cli.h"
#include "agents/harness/policies.h"
#include "agents/rl/agent.h"
#include "tools/embedded/embedded_server.h"

namespace umwelt {
namespace {

class RlCommand final : public harness::AgentCommand {
 public:
  std::string program() const override { return "umwelt-rl"; }
  std::string description() const override {
    return "The reinforcement learning (RL) agent: a scoped body that plans "
           "by value iteration over what it perceives (or learns a Q table).";
  }

  void AddFlags(CLI::App& app) override {
    app.add_option("--scope", options_.scope,
                   "the paper's delta: the body perceives the cells within "
                   "this Euclidean distance, in (0, 1e6]")
        ->capture_default_str();
    app.add_option("--gamma", options_.gamma, "discount, in [0, 1)")
        ->capture_default_str();
    app.add_option("--algo", algo_,
                   "planner: value iteration over the percept (the paper's); "
                   "q: tabular Q-learning")
        ->check(CLI::IsMember({"planner", "q"}))
        ->capture_default_str();
    app.add_option("--learning-rate", options_.learning_rate,
                   "Q-learning's rate, in (0, 1] (--algo q)")
        ->capture_default_str();
  }

  absl::StatusOr<std::unique_ptr<harness::Policy>> MakePolicy(
      const harness::CommonFlags& flags) override {
    rl::Options options = options_;
    options.alpha = flags.alpha;
    options.seed = flags.seed;
    options.algo = algo_ == "q" ? rl::Algo::kQ : rl::Algo::kPlanner;
    auto policy = harness::RlPolicy::Create(options);
    if (!policy.ok()) return policy.status();
    return std::unique_ptr<harness::Policy>(*std::move(policy));
  }

 private:
  rl::Options options_;
  std::string algo_ = "planner";
};

}  // namespace
}  // namespace umwelt

int main(int argc, char** argv) {
  umwelt::RlCommand command;
  return umwelt::harness::Main(argc, argv, command,
                               umwelt::tools::StartEmbeddedServer);
}
