#include "wire/signals.h"

#include <signal.h>
#include <sys/prctl.h>
#include <unistd.h>

namespace umwelt::wire {

void HandleStopSignals(void (*handler)(int)) {
  struct sigaction action = {};
  action.sa_handler = handler;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

void EndWithParent(pid_t parent) {
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  // The parent may have ended between this process's start and the call
  // above: then no signal would come.
  if (getppid() != parent) kill(getpid(), SIGTERM);
}

}  // namespace umwelt::wire
