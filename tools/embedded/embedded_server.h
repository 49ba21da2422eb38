// The in-process server of the agent binaries' --embedded: an umwelt-server
// on 127.0.0.1 with a free port and the default limits, recording nothing.
#ifndef UMWELT_TOOLS_EMBEDDED_EMBEDDED_SERVER_H_
#define UMWELT_TOOLS_EMBEDDED_EMBEDDED_SERVER_H_

#include <memory>

#include "absl/status/statusor.h"
#include "agents/harness/cli.h"

namespace umwelt::tools {

// Starts it; UNAVAILABLE when no port can be bound.
absl::StatusOr<std::unique_ptr<harness::EmbeddedServer>> StartEmbeddedServer();

}  // namespace umwelt::tools

#endif  // UMWELT_TOOLS_EMBEDDED_EMBEDDED_SERVER_H_
