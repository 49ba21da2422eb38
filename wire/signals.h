// The signals that ask a program to stop, SIGINT and SIGTERM: how the
// server, the agents and `umwelt sweep` catch them.
#ifndef UMWELT_WIRE_SIGNALS_H_
#define UMWELT_WIRE_SIGNALS_H_

namespace umwelt::wire {

// Installs `handler` for SIGINT and SIGTERM with sigaction (no flags, no
// other signal blocked while it runs). The handler must be
// async-signal-safe: set an atomic flag or write to a pipe.
void HandleStopSignals(void (*handler)(int));

}  // namespace umwelt::wire

#endif  // UMWELT_WIRE_SIGNALS_H_
