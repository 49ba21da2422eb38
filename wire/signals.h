// The signals that ask a program to stop, SIGINT and SIGTERM: how the
// server, the agents and `umwelt sweep` catch them, and how a server
// started by another program ends with it.
#ifndef UMWELT_WIRE_SIGNALS_H_
#define UMWELT_WIRE_SIGNALS_H_

#include <sys/types.h>

namespace umwelt::wire {

// Installs `handler` for SIGINT and SIGTERM with sigaction (no flags, no
// other signal blocked while it runs). The handler must be
// async-signal-safe: set an atomic flag or write to a pipe.
void HandleStopSignals(void (*handler)(int));

// Asks the kernel (Linux's PR_SET_PDEATHSIG) to send this process SIGTERM
// when the thread of process `parent` that started it ends, however it
// ends; when this process's parent is already no longer `parent` (it ended
// before this call), sends SIGTERM at once. Call it after the handler of
// SIGTERM is installed. For programs started as children of a test, a
// notebook or a supervisor: `--parent-pid PID`.
void EndWithParent(pid_t parent);

}  // namespace umwelt::wire

#endif  // UMWELT_WIRE_SIGNALS_H_
