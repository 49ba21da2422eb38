// The EL agent's motivation model: the valence of each primitive interaction.
//
// The enactive agent gets no reward from the world; what drives it is the
// intrinsic valence it gives to each (experiment, result) pair (the paper's
// r: I -> R, eq. rfunc). The defaults are the paper's:
//
//   step_ok     +10    a step forward that succeeded
//   step_fail    -1    a step into an obstacle ("bump")
//   turn_left  -0.3    a 90° turn to the left
//   turn_right -0.3    a 90° turn to the right
//
// Turns always succeed in the Umwelt world. The interactions "turn failed"
// exist anyway (an agent must be able to represent every result a server may
// send), and they have the same valence as the turn itself: the body did not
// move either way, so the agent has no ground to value them differently.
//
// Valences are plain values: copy them freely, read them from any thread.
#ifndef UMWELT_AGENTS_EL_VALENCES_H_
#define UMWELT_AGENTS_EL_VALENCES_H_

#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "world/world.h"

namespace umwelt::el {

struct Valences {
  double step_ok = 10.0;
  double step_fail = -1.0;
  double turn_left = -0.3;
  double turn_right = -0.3;

  // The valence of the primitive interaction (experiment, success). A failed
  // turn has the valence of the turn (see the file comment).
  double Of(world::Experiment experiment, bool success) const;

  friend bool operator==(const Valences&, const Valences&) = default;
};

// Valence files
// -------------
// One `NAME VALUE` pair per line, NAME one of step_ok, step_fail, turn_left,
// turn_right, and VALUE a finite decimal number. '#' starts a comment that
// runs to the end of the line; blank lines are ignored. Each name must be
// given exactly once: a motivation model is stated in full, never completed
// silently from the defaults. Example (the paper's model):
//
//   # Hadfi, eq. rfunc
//   step_ok     10
//   step_fail   -1
//   turn_left   -0.3
//   turn_right  -0.3
//
// Errors are INVALID_ARGUMENT and say where and what, prefixed by `source`
// (the file name, for example):
//   "my.val line 3: unknown name 'jump' (expected one of step_ok, step_fail,
//    turn_left, turn_right)"
//   "my.val line 2: expected 'NAME VALUE', got 1 field(s)"
//   "my.val line 4: 'abc' is not a number (step_ok)"
//   "my.val line 4: step_ok must be finite, got 'inf'"
//   "my.val line 5: step_ok is given twice (first on line 1)"
//   "my.val: turn_right is missing"
absl::StatusOr<Valences> ParseValences(std::string_view text,
                                       std::string_view source = "valences");

// The file format for `valences`, one name per line in the order above, each
// number in the shortest form that parses back to the same double:
// ParseValences(FormatValences(v)) == v.
std::string FormatValences(const Valences& valences);

}  // namespace umwelt::el

#endif  // UMWELT_AGENTS_EL_VALENCES_H_
