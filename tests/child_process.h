// Programs a test starts end with the test's process, however it ends: a
// crash, a sanitizer's halt_on_error, CTest's SIGKILL at a timeout. The
// child asks the kernel, between fork and exec, for SIGKILL when the thread
// that started it ends (Linux's PR_SET_PDEATHSIG), so that no server or
// agent is left running after its test.
#ifndef UMWELT_TESTS_CHILD_PROCESS_H_
#define UMWELT_TESTS_CHILD_PROCESS_H_

#include <signal.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <string>
#include <vector>

namespace umwelt::test_child {

// In the child, after fork(): SIGKILL when `test` (the pid that forked)
// ends; exits at once if it has already ended. Async-signal-safe.
inline void EndWithTest(pid_t test) {
  prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (getppid() != test) _exit(127);
}

// The descriptors the child gets as its stdin, stdout and stderr (-1:
// the test's own). Open them with O_CLOEXEC (pipe2(fds, O_CLOEXEC)): the
// child keeps only the copies made onto 0, 1 and 2.
struct Stdio {
  int in = -1;
  int out = -1;
  int err = -1;
};

// Starts `argv` (argv[0] is the program's path) as a child of this
// thread, ended with the test (EndWithTest). Its pid, or -1 when fork
// fails; a program that cannot be executed exits 127.
inline pid_t Spawn(const std::vector<std::string>& argv, Stdio stdio = {}) {
  // Made before fork(): after it, only async-signal-safe calls are allowed
  // in a threaded process.
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t test = getpid();
  const pid_t pid = fork();
  if (pid != 0) return pid;
  EndWithTest(test);
  if (stdio.in >= 0) dup2(stdio.in, STDIN_FILENO);
  if (stdio.out >= 0) dup2(stdio.out, STDOUT_FILENO);
  if (stdio.err >= 0) dup2(stdio.err, STDERR_FILENO);
  execv(args[0], args.data());
  _exit(127);
}

}  // namespace umwelt::test_child

#endif  // UMWELT_TESTS_CHILD_PROCESS_H_
