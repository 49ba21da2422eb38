// Where the tests find the programs they start and the repository's files,
// looked up when they run rather than compiled in: no absolute path of a
// checkout is part of any compile command, so a fresh clone elsewhere reuses
// the compiler cache for every test source.
//   - programs: next to the test binary (every executable is in BUILD/bin);
//   - BUILD: the parent of that directory;
//   - the source tree: the path CMake wrote into BUILD/source-dir.txt.
#ifndef UMWELT_TESTS_PATHS_H_
#define UMWELT_TESTS_PATHS_H_

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <set>
#include <string>

namespace umwelt::test_paths {

inline const std::string& BinDir() {
  static const std::string dir = [] {
    char buf[4096];
    const ssize_t n = readlink("/proc/self/exe", buf, sizeof(buf) - 1);
    if (n <= 0) {
      std::fprintf(stderr, "tests: cannot read /proc/self/exe\n");
      std::abort();
    }
    const std::string exe(buf, static_cast<size_t>(n));
    return exe.substr(0, exe.rfind('/'));
  }();
  return dir;
}

inline const std::string& BuildDir() {
  static const std::string dir = BinDir().substr(0, BinDir().rfind('/'));
  return dir;
}

inline const std::string& SourceDir() {
  static const std::string dir = [] {
    const std::string file = BuildDir() + "/source-dir.txt";
    std::ifstream in(file);
    std::string line;
    if (!std::getline(in, line) || line.empty()) {
      std::fprintf(stderr,
                   "tests: cannot read the source tree's path from %s\n",
                   file.c_str());
      std::abort();
    }
    return line;
  }();
  return dir;
}

// A stable C string of `dir` + "/" + `rel` (kept for the process's life, so
// it can be passed to exec and posix_spawn).
inline const char* Join(const std::string& dir, const char* rel) {
  static std::mutex mu;
  static std::set<std::string>* paths = new std::set<std::string>;
  std::lock_guard<std::mutex> lock(mu);
  return paths->insert(dir + "/" + rel).first->c_str();
}

}  // namespace umwelt::test_paths

#define UMWELT_TEST_BIN(name) \
  (::umwelt::test_paths::Join(::umwelt::test_paths::BinDir(), name))
#define UMWELT_TEST_SOURCE(rel) \
  (::umwelt::test_paths::Join(::umwelt::test_paths::SourceDir(), rel))

#define UMWELT_CLI_PATH UMWELT_TEST_BIN("umwelt")
#define UMWELT_SERVER_PATH UMWELT_TEST_BIN("umwelt-server")
#define UMWELT_EL_PATH UMWELT_TEST_BIN("umwelt-el")
#define UMWELT_RL_PATH UMWELT_TEST_BIN("umwelt-rl")
#define UMWELT_FAULT_AGENT_PATH UMWELT_TEST_BIN("umwelt-fault-agent")
#define UMWELT_PY_STUBS                                         \
  (::umwelt::test_paths::Join(::umwelt::test_paths::BuildDir(), \
                              "client/python/lib"))
#define UMWELT_SOURCE_DIR (::umwelt::test_paths::SourceDir().c_str())
#define UMWELT_MAKE_PKI UMWELT_TEST_SOURCE("tests/remote/make_pki.sh")
#define UMWELT_PY_AGENT UMWELT_TEST_SOURCE("agents/python/umwelt_agent.py")
#define UMWELT_NODE_AGENT UMWELT_TEST_SOURCE("agents/node/umwelt-agent.js")
#define UMWELT_RNG_GOLDEN_PY UMWELT_TEST_SOURCE("tests/world/rng_golden.py")
#define READ_RECORDING_PY UMWELT_TEST_SOURCE("tests/record/read_recording.py")
#define UMWELT_FUZZ_CORPUS UMWELT_TEST_SOURCE("fuzz/corpus")

#endif  // UMWELT_TESTS_PATHS_H_
