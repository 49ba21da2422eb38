// The exit codes of every Umwelt program (umwelt, umwelt-el, umwelt-rl).
#ifndef UMWELT_CLIENT_EXIT_CODES_H_
#define UMWELT_CLIENT_EXIT_CODES_H_

namespace umwelt::client {

// Success; for an agent, its episode finished (TRUNCATED or CLOSED).
inline constexpr int kExitOk = 0;
// A runtime or RPC error: a call failed (the message names the status code
// and the server's sentence), the server could not be reached or speaks an
// incompatible protocol, a file could not be written, or the program was
// interrupted.
inline constexpr int kExitError = 1;
// A usage error: the command line, a file it names, or a config the server
// refuses.
inline constexpr int kExitUsage = 2;

}  // namespace umwelt::client

#endif  // UMWELT_CLIENT_EXIT_CODES_H_
