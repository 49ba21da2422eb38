// Runtime checks of the invariants the code relies on, as LevelDB's
// assert()s are: a condition that can only fail through a bug here, never
// through input (input is validated and refused with a Status). On in
// debug builds and in the sanitizer and fuzzing builds (UMWELT_CHECKS),
// compiled out of release builds, where the condition is not evaluated.
//
//   UMWELT_DCHECK(!proposals.empty());
//
// A failed check prints "FILE:LINE: check failed: CONDITION" and aborts.
#ifndef UMWELT_WORLD_CHECK_H_
#define UMWELT_WORLD_CHECK_H_

#include <cstdio>
#include <cstdlib>

namespace umwelt::check_internal {

[[noreturn]] inline void Fail(const char* condition, const char* file,
                              int line) {
  std::fprintf(stderr, "%s:%d: check failed: %s\n", file, line, condition);
  std::abort();
}

}  // namespace umwelt::check_internal

#if !defined(NDEBUG) || defined(UMWELT_CHECKS)
#define UMWELT_CHECKS_ON 1
#define UMWELT_DCHECK(condition) \
  ((condition)                   \
       ? (void)0                 \
       : ::umwelt::check_internal::Fail(#condition, __FILE__, __LINE__))
#else
#define UMWELT_CHECKS_ON 0
// Not evaluated, but still compiled: what only a check uses stays used.
#define UMWELT_DCHECK(condition) ((void)sizeof((condition) ? 1 : 0))
#endif

#endif  // UMWELT_WORLD_CHECK_H_
