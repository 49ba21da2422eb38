// Whether, and from when, a run became trapped, read from its enactions
// alone (one letter a tick, as enactions.csv holds them: EnactionLetter).
// The paper says long enactions "trap him in suboptimal areas"; here a
// trap is a state the run never leaves again, for at least `min_ticks` to
// its end:
//
//   stuck     the body never steps again: it turns and bumps on one cell;
//   confined  it moves, but among at most `max_cells` cells;
//   cycling   it repeats one cycle of at most `max_period` enactions, over
//             more cells than that.
//
// The body's cells are replayed from the enactions (a successful step
// moves it one cell ahead; turns turn it): counted relative to where it
// started, they need neither the maze nor the start. The trap starts at
// the earliest tick from which one of the three holds to the end; its kind
// is the state the run ends in (a body that walks among four cells and
// then stands still is stuck, from the tick it entered those cells).
//
//   Trap t = ClassifyTrap("SSLLbLbRRRR…");
//   if (t.trapped()) … t.from_tick, t.kind, PatternWords(t.pattern) …
//
// Pure functions.
#ifndef UMWELT_EXPERIMENTS_TRAPS_H_
#define UMWELT_EXPERIMENTS_TRAPS_H_

#include <cstdint>
#include <string>
#include <string_view>

namespace umwelt::experiments {

struct TrapOptions {
  uint64_t min_ticks = 100;  // the shortest trap, which lasts to the end
  int max_cells = 4;         // confined: at most this many cells
  int max_period = 12;       // cycling: a cycle of at most this many ticks
};

enum class TrapKind { kNone, kStuck, kConfined, kCycling };
// "none", "stuck", "confined", "cycling".
const char* TrapKindName(TrapKind kind);

struct Trap {
  TrapKind kind = TrapKind::kNone;
  uint64_t from_tick = 0;  // the trap's first tick (it lasts to the end)
  // The enactions the trap repeats: its cycle in its first rotation in
  // alphabetical order ("LLb", "RS") when it repeats one; else the
  // letters it uses, in the order S b L l R r i, after a '~' ("~LR": turns
  // left and right in no fixed order). Empty when not trapped.
  std::string pattern;
  int cells = 0;  // the cells it stands on from from_tick on
  bool trapped() const { return kind != TrapKind::kNone; }
};

Trap ClassifyTrap(std::string_view enactions, const TrapOptions& options = {});

// A pattern in words: "turn_left, turn_left, step_fail" for "LLb"; "turn_left
// | turn_right, in no fixed order" for "~LR".
std::string PatternWords(std::string_view pattern);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_TRAPS_H_
