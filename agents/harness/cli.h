// The command line shared by the agent binaries (umwelt-el, umwelt-rl):
// where the server is, which session to play in, the agent's seed and α,
// metrics, logging, resumption. Each binary adds the flags of its own agent
// through an AgentCommand and calls Main.
//
//   umwelt-el --create --agents 2 --ticks 1000   # prints the session id
//   umwelt-rl --session s-1-3f9a… --scope 12
//   umwelt-el --embedded                          # its own in-process server
//   umwelt-rl --server umwelt.example:50051 --tls-ca ca.pem --session …
//
// Exit codes (client/exit_codes.h):
//   0  the episode finished (TRUNCATED at its tick limit, or CLOSED);
//   1  a runtime or RPC error: the server cannot be reached or speaks an
//      incompatible protocol, the connection was lost beyond resumption, the
//      server refused an experiment, a file could not be written; or the
//      agent was interrupted (SIGINT, SIGTERM), after leaving its session;
//   2  a usage or config error: bad or conflicting flags, an unreadable or
//      invalid --config or --valences file, a --metrics-out path that cannot
//      be opened, a config the server refuses, a --session that does not
//      exist or has ended.
#ifndef UMWELT_AGENTS_HARNESS_CLI_H_
#define UMWELT_AGENTS_HARNESS_CLI_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/status/statusor.h"
#include "agents/harness/policy.h"
#include "client/connection.h"

namespace umwelt::harness {

// The flags every agent has, as parsed.
struct CommonFlags {
  // --server, TLS and tokens (client::AddConnectionFlags).
  client::ConnectionFlags connection;
  std::string session;  // --session ID
  bool create = false;
  bool embedded = false;
  std::string config;   // --config FILE
  uint64_t ticks = 0;   // --ticks; 0: not given
  std::string maze;     // --maze NAME; empty: not given
  uint32_t agents = 0;  // --agents; 0: not given
  uint64_t world_seed = 1;
  bool world_seed_given = false;
  uint64_t seed = 1;
  double alpha = 0;
  std::string metrics_out;
  std::string log_level = "warn";
  std::string name;
  uint32_t window = 100;
  bool annotate = false;  // --annotate
  double rpc_timeout_s = 10;
  int max_retries = 8;
  double resume_deadline_s = 60;
};

// What an agent binary adds to the shared command line.
class AgentCommand {
 public:
  virtual ~AgentCommand() = default;
  // The program's name and a one-line description for --help.
  virtual std::string program() const = 0;
  virtual std::string description() const = 0;
  // Adds the agent's own flags, bound to members of the command.
  virtual void AddFlags(CLI::App& app) = 0;
  // The policy for the parsed flags. INVALID_ARGUMENT (exit code 2) for bad
  // values or an unreadable or invalid file.
  virtual absl::StatusOr<std::unique_ptr<Policy>> MakePolicy(
      const CommonFlags& flags) = 0;
};

// A server in this process, for --embedded. The agent binaries start one
// (they link the server; the harness does not).
class EmbeddedServer {
 public:
  virtual ~EmbeddedServer() = default;
  // HOST:PORT on 127.0.0.1.
  virtual const std::string& address() const = 0;
  // Ends its sessions and stops it.
  virtual void Shutdown() = 0;
};
using StartEmbeddedServer =
    std::function<absl::StatusOr<std::unique_ptr<EmbeddedServer>>()>;

// Parses the command line, runs the agent and prints what happened; returns
// the exit code. `embedded` starts the server of --embedded.
int Main(int argc, char** argv, AgentCommand& agent,
         const StartEmbeddedServer& embedded);

}  // namespace umwelt::harness

#endif  // UMWELT_AGENTS_HARNESS_CLI_H_
