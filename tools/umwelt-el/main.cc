// umwelt-el: the enactive learning agent of the paper as a gRPC client.
//
//   umwelt-el --embedded                       # a demo on its own server
//   umwelt-el --create --agents 2 --depth 4    # prints the session id
//   umwelt-el --session ID --valences my.val
//
// The shared flags, output and exit codes are in agents/harness/cli.h.
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "agents/el/agent.h"
#include "agents/el/valences.h"
#include "agents/harness/cli.h"
#include "agents/harness/policies.h"
#include "client/config_file.h"
#include "tools/embedded/embedded_server.h"

namespace umwelt {
namespace {

class ElCommand final : public harness::AgentCommand {
 public:
  std::string program() const override { return "umwelt-el"; }
  std::string description() const override {
    return "The enactive learning (EL) agent: an enactive body that learns "
           "sequences of interactions driven by their valences.";
  }

  void AddFlags(CLI::App& app) override {
    app.add_option("--depth", depth_,
                   "the paper's d: the longest intention, in primitive steps "
                   "(>= 1), or with --depth-counts learned-steps the longest "
                   "composite learned (>= 2)")
        ->capture_default_str();
    app.add_option("--depth-counts", depth_counts_,
                   "what d bounds: intended-steps or learned-steps "
                   "(docs/paper.md)")
        ->check(CLI::IsMember({"intended-steps", "learned-steps"}))
        ->capture_default_str();
    app.add_option("--proclivity", proclivity_,
                   "how a proposal is valued: expected-valence (the paper's "
                   "r x P) or weight-times-valence (Georgeon's)")
        ->check(CLI::IsMember({"expected-valence", "weight-times-valence"}))
        ->capture_default_str();
    app.add_option("--probability", probability_,
                   "how the expected valence estimates P from what the "
                   "context recalls: share (the relative frequency) or "
                   "laplace (one imagined success and failure added)")
        ->check(CLI::IsMember({"share", "laplace"}))
        ->capture_default_str();
    app.add_option("--valences", valences_,
                   "valence file, one 'NAME VALUE' per line for step_ok, "
                   "step_fail, turn_left, turn_right (default: the paper's "
                   "10, -1, -0.3, -0.3)")
        ->check(CLI::ExistingFile);
  }

  absl::StatusOr<std::unique_ptr<harness::Policy>> MakePolicy(
      const harness::CommonFlags& flags) override {
    el::Options options;
    options.depth = depth_;
    auto counts = el::ParseDepthCounts(depth_counts_);
    if (!counts.ok()) return counts.status();
    options.depth_counts = *counts;
    auto proclivity = el::ParseProclivity(proclivity_);
    if (!proclivity.ok()) return proclivity.status();
    options.proclivity = *proclivity;
    auto probability = el::ParseProbability(probability_);
    if (!probability.ok()) return probability.status();
    options.probability = *probability;
    options.alpha = flags.alpha;
    options.seed = flags.seed;
    if (!valences_.empty()) {
      auto text = client::ReadTextFile(valences_);
      if (!text.ok()) return text.status();
      auto valences = el::ParseValences(*text, valences_);
      if (!valences.ok()) return valences.status();
      options.valences = *valences;
    }
    auto policy = harness::ElPolicy::Create(options);
    if (!policy.ok()) return policy.status();
    return std::unique_ptr<harness::Policy>(*std::move(policy));
  }

 private:
  int depth_ = el::Options().depth;
  std::string depth_counts_ = el::DepthCountsName(el::Options().depth_counts);
  std::string proclivity_ = el::ProclivityName(el::Options().proclivity);
  std::string probability_ = el::ProbabilityName(el::Options().probability);
  std::string valences_;
};

}  // namespace
}  // namespace umwelt

int main(int argc, char** argv) {
  umwelt::ElCommand command;
  return umwelt::harness::Main(argc, argv, command,
                               umwelt::tools::StartEmbeddedServer);
}
