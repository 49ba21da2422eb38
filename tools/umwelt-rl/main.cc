// umwelt-rl: the reinforcement learning agent of the paper as a gRPC client.
//
//   umwelt-rl --embedded --scope 12             # a demo on its own server
//   umwelt-rl --session ID --scope 4 --algo q
//
// The shared flags, output and exit codes are in agents/harness/cli.h.
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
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
    app.add_option("--ties", ties_,
                   "which of equally valued experiments to take: step-first, "
                   "turns-first or random (docs/paper.md)")
        ->check(CLI::IsMember({"step-first", "turns-first", "random"}))
        ->capture_default_str();
    app.add_option("--scope-mode", scope_mode_,
                   "moving: the scope moves with the body; fixed-disc: the "
                   "agent keeps to the disc of radius delta around its start")
        ->check(CLI::IsMember({"moving", "fixed-disc"}))
        ->capture_default_str();
    app.add_option("--frontier-value", frontier_value_text_,
                   "the planner's value of stepping beyond the scope "
                   "(default: the free-cell reward / (1 - gamma))");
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
    auto ties = rl::ParseTieOrder(ties_);
    if (!ties.ok()) return ties.status();
    options.ties = *ties;
    auto mode = rl::ParseScopeMode(scope_mode_);
    if (!mode.ok()) return mode.status();
    options.scope_mode = *mode;
    if (!frontier_value_text_.empty()) {
      double v = 0;
      if (!absl::SimpleAtod(frontier_value_text_, &v)) {
        return absl::InvalidArgumentError(absl::StrCat(
            "--frontier-value: '", frontier_value_text_, "' is not a number"));
      }
      options.frontier_value = v;  // RlPolicy::Create checks it is finite
    }
    auto policy = harness::RlPolicy::Create(options);
    if (!policy.ok()) return policy.status();
    return std::unique_ptr<harness::Policy>(*std::move(policy));
  }

 private:
  rl::Options options_;
  std::string algo_ = "planner";
  std::string ties_ = rl::TieOrderName(rl::Options().ties);
  std::string scope_mode_ = rl::ScopeModeName(rl::Options().scope_mode);
  std::string frontier_value_text_;
};

}  // namespace
}  // namespace umwelt

int main(int argc, char** argv) {
  umwelt::RlCommand command;
  return umwelt::harness::Main(argc, argv, command,
                               umwelt::tools::StartEmbeddedServer);
}
