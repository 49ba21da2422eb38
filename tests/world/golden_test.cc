// The independent Python reference (tests/world/rng_golden.py, which shares
// no code with the C++ and follows docs/determinism.md) run from the tests:
// its whole output must equal the same values computed here by the world
// core. The goldens pinned in rng_test.cc and maze_test.cc came from it;
// this keeps the reference itself checked. Skipped where /usr/bin/python3
// is missing.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "gtest/gtest.h"
#include "tests/paths.h"
#include "world/maze.h"
#include "world/rng.h"

namespace umwelt::world {
namespace {

constexpr char kPython[] = "/usr/bin/python3";
constexpr uint64_t kM64 = ~uint64_t{0};

std::string H(uint64_t x) { return absl::StrFormat("0x%016xULL", x); }

std::string Hs(const std::vector<uint64_t>& v) {
  std::vector<std::string> parts;
  for (uint64_t x : v) parts.push_back(H(x));
  return absl::StrJoin(parts, ", ");
}

std::string List(const std::vector<int>& v) {
  return absl::StrCat("[", absl::StrJoin(v, ", "), "]");
}

// What rng_golden.py prints, computed by the world core.
std::string Expected() {
  std::string out;
  auto line = [&](const std::string& l) { absl::StrAppend(&out, l, "\n"); };
  line("// SplitMix64 from state 0, five outputs");
  uint64_t s = 0;
  std::vector<uint64_t> v;
  for (int i = 0; i < 5; ++i) v.push_back(SplitMix64(s));
  line(Hs(v));
  line("// DeriveSeed(base, stream)");
  for (auto [base, stream] : std::vector<std::pair<uint64_t, uint64_t>>{
           {0, 0}, {0, 1}, {1, 0}, {42, 7}, {0xDEADBEEF, 1000}, {kM64, kM64}}) {
    line(absl::StrCat("{", H(base), ", ", H(stream), ", ",
                      H(DeriveSeed(base, stream)), "},"));
  }
  line("// Rng(seed): state, then six Next()");
  for (uint64_t seed :
       {uint64_t{0}, uint64_t{1}, uint64_t{42}, uint64_t{0xDEADBEEF}}) {
    Rng r(seed);
    const auto st = r.state();  // a copy: the draws below move it
    std::vector<uint64_t> next;
    for (int i = 0; i < 6; ++i) next.push_back(r.Next());
    line(absl::StrCat("seed ", seed, ": state {", Hs({st.begin(), st.end()}),
                      "}"));
    line(absl::StrCat("  next {", Hs(next), "}"));
  }
  line("// Rng(7).Uniform(n) for n in order");
  Rng r7(7);
  for (uint64_t n : {uint64_t{1}, uint64_t{2}, uint64_t{3}, uint64_t{6},
                     uint64_t{10}, uint64_t{100}, (uint64_t{1} << 32) + 1,
                     (uint64_t{1} << 63) + (uint64_t{1} << 62), kM64,
                     uint64_t{3}, uint64_t{1000000007}}) {
    line(absl::StrCat("{", H(n), ", ", H(r7.Uniform(n)), "},"));
  }
  line("// Rng(7) state after those draws");
  line(Hs({r7.state().begin(), r7.state().end()}));
  line("// Lemire rejection: first seed whose first Uniform(3 * 2^62) rejects");
  const uint64_t n = uint64_t{3} << 62;
  for (uint64_t seed = 0; seed < 1000; ++seed) {
    Rng probe(seed);
    if (probe.Next() * n >= (0 - n) % n) continue;
    Rng r(seed);
    const uint64_t value = r.Uniform(n);
    int draws = 0;
    for (Rng q(seed); !(q == r); q.Next()) ++draws;
    line(absl::StrCat("seed ", seed, ": ", H(value), " after ", draws,
                      " draws"));
    break;
  }
  line("// Rng(42).UniformReal() x4 (hex floats)");
  Rng r42(42);
  std::vector<std::string> reals;
  for (int i = 0; i < 4; ++i) {
    reals.push_back(absl::StrFormat("%.13a", r42.UniformReal()));
  }
  line(absl::StrJoin(reals, ", "));
  line("// Rng(seed).Shuffle(0..9)");
  for (uint64_t seed : {uint64_t{0}, uint64_t{1}, uint64_t{2024}}) {
    std::vector<int> x = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9};
    Rng(seed).Shuffle(x);
    line(absl::StrCat(seed, " ", List(x)));
  }
  line("// Rng(seed).Shuffle(0..1) for seeds 0..15: element 0");
  std::vector<int> first;
  for (uint64_t seed = 0; seed < 16; ++seed) {
    std::vector<int> x = {0, 1};
    Rng(seed).Shuffle(x);
    first.push_back(x[0]);
  }
  line(List(first));
  line("// Maze::Generate(w, h, seed, density): fingerprint, walls");
  struct Args {
    int32_t w, h;
    uint64_t seed;
    double density;
    const char* as_python_prints_it;
  };
  for (const Args& a : {Args{16, 16, 5, 0.3, "(16, 16, 5, 0.3)"},
                        Args{32, 32, 11, 0.2, "(32, 32, 11, 0.2)"},
                        Args{100, 60, 12, 0.3, "(100, 60, 12, 0.3)"},
                        Args{10, 8, 3, 0.45, "(10, 8, 3, 0.45)"}}) {
    MazeLimits limits;
    auto maze = Maze::Generate(a.w, a.h, a.seed, a.density, limits);
    if (!maze.ok())
      return absl::StrCat("Generate failed: ", maze.status().ToString());
    const std::string text = (*maze)->ToText();
    line(absl::StrCat(a.as_python_prints_it, " ", H((*maze)->Fingerprint()),
                      " ", std::count(text.begin(), text.end(), '#')));
  }
  line("// Maze::Generate(16, 16, 5, 0.3).ToText()");
  auto maze = Maze::Generate(16, 16, 5, 0.3);
  if (maze.ok()) absl::StrAppend(&out, (*maze)->ToText());
  line("// Maze::Builtin(\"paper-8x10\"): fingerprint of its ToText()");
  auto paper = Maze::Builtin("paper-8x10");
  if (paper.ok()) line(H((*paper)->Fingerprint()));
  return out;
}

// The script's stdout; `*ok` false when it could not be run or failed.
std::string RunPython(bool* ok) {
  const std::string command =
      absl::StrCat(kPython, " ", UMWELT_RNG_GOLDEN_PY, " 2>&1");
  FILE* p = popen(command.c_str(), "r");
  std::string out;
  if (p == nullptr) {
    *ok = false;
    return out;
  }
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int status = pclose(p);
  *ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  return out;
}

TEST(PythonReference, AgreesWithTheWorldCoreOnEveryGolden) {
  if (access(kPython, X_OK) != 0) {
    GTEST_SKIP() << kPython << " is missing; the reference cannot run";
  }
  bool ok = false;
  const std::string python = RunPython(&ok);
  ASSERT_TRUE(ok) << python;
  EXPECT_EQ(python, Expected());
}

}  // namespace
}  // namespace umwelt::world
