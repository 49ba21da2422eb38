#include "experiments/traps.h"

#include <algorithm>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace umwelt::experiments {
namespace {

using CellXY = std::pair<int, int>;

// The cell the body stands on at the start of each tick, and after the
// last: cells[t] for t = 0 … n.
std::vector<CellXY> ReplayCells(std::string_view enactions) {
  static constexpr int kDx[] = {1, 0, -1, 0};  // east, south, west, north
  static constexpr int kDy[] = {0, 1, 0, -1};
  std::vector<CellXY> cells;
  cells.reserve(enactions.size() + 1);
  int x = 0, y = 0, heading = 0;
  cells.push_back({x, y});
  for (char c : enactions) {
    if (c == 'S') {
      x += kDx[heading];
      y += kDy[heading];
    } else if (c == 'R') {
      heading = (heading + 1) % 4;
    } else if (c == 'L') {
      heading = (heading + 3) % 4;
    }
    cells.push_back({x, y});
  }
  return cells;
}

// The earliest tick from which the body stands on at most `max_cells`
// cells to the end.
uint64_t ConfinedFrom(const std::vector<CellXY>& cells, int max_cells) {
  std::vector<CellXY> seen;
  for (size_t t = cells.size(); t-- > 0;) {
    if (std::find(seen.begin(), seen.end(), cells[t]) == seen.end()) {
      if (static_cast<int>(seen.size()) == max_cells) return t + 1;
      seen.push_back(cells[t]);
    }
  }
  return 0;
}

// The cells of `cells` from tick `from` on.
int CellsFrom(const std::vector<CellXY>& cells, uint64_t from) {
  std::vector<CellXY> seen(cells.begin() + static_cast<ptrdiff_t>(from),
                           cells.end());
  std::sort(seen.begin(), seen.end());
  return static_cast<int>(std::unique(seen.begin(), seen.end()) - seen.begin());
}

// The earliest tick from which the enactions repeat with period `p` to
// the end.
uint64_t PeriodicFrom(std::string_view e, size_t p) {
  if (e.size() <= p) return 0;
  size_t t = e.size() - p;
  while (t > 0 && e[t - 1] == e[t - 1 + p]) --t;
  return t;
}

// The smallest rotation of `cycle` in byte order.
std::string FirstRotation(std::string_view cycle) {
  std::string best(cycle);
  for (size_t k = 1; k < cycle.size(); ++k) {
    std::string r =
        std::string(cycle.substr(k)) + std::string(cycle.substr(0, k));
    best = std::min(best, r);
  }
  return best;
}

// "~" and the letters of `e`, in the order S b L l R r i.
std::string LettersUsed(std::string_view e) {
  std::string out = "~";
  for (char c : std::string_view("SbLlRri")) {
    if (e.find(c) != std::string_view::npos) out.push_back(c);
  }
  return out;
}

const char* LetterWord(char c) {
  switch (c) {
    case 'S':
      return "step";
    case 'b':
      return "step_fail";
    case 'L':
      return "turn_left";
    case 'l':
      return "turn_left_fail";
    case 'R':
      return "turn_right";
    case 'r':
      return "turn_right_fail";
    case 'i':
      return "idle";
  }
  return "?";
}

}  // namespace

const char* TrapKindName(TrapKind kind) {
  switch (kind) {
    case TrapKind::kNone:
      return "none";
    case TrapKind::kStuck:
      return "stuck";
    case TrapKind::kConfined:
      return "confined";
    case TrapKind::kCycling:
      return "cycling";
  }
  return "?";
}

Trap ClassifyTrap(std::string_view e, const TrapOptions& options) {
  const uint64_t n = e.size();
  const auto lasts = [&](uint64_t from, uint64_t longer_than = 0) {
    return n >= from && n - from >= std::max(options.min_ticks, longer_than);
  };
  const std::vector<CellXY> cells = ReplayCells(e);
  uint64_t from = n + 1;  // none yet
  const uint64_t confined = ConfinedFrom(cells, options.max_cells);
  if (lasts(confined)) from = confined;
  // The cycle that starts earliest, the shortest of those.
  std::string cycle;
  uint64_t cycle_from = n + 1;
  for (int p = 1; p <= options.max_period; ++p) {
    const uint64_t s = PeriodicFrom(e, static_cast<size_t>(p));
    if (s < cycle_from && lasts(s, 2 * static_cast<uint64_t>(p))) {
      cycle_from = s;
      cycle = std::string(e.substr(s, static_cast<size_t>(p)));
    }
  }
  from = std::min(from, cycle_from);
  Trap trap;
  if (from > n) return trap;
  trap.from_tick = from;
  trap.cells = CellsFrom(cells, from);
  const size_t last_step = e.rfind('S');
  const uint64_t still_from =
      last_step == std::string_view::npos ? 0 : last_step + 1;
  const std::string_view tail = e.substr(from);
  if (lasts(still_from)) {
    trap.kind = TrapKind::kStuck;
    trap.pattern = LettersUsed(e.substr(still_from));
    if (!cycle.empty() && cycle_from <= still_from)
      trap.pattern = FirstRotation(cycle);
    return trap;
  }
  trap.kind = trap.cells <= options.max_cells ? TrapKind::kConfined
                                              : TrapKind::kCycling;
  trap.pattern = cycle.empty() ? LettersUsed(tail) : FirstRotation(cycle);
  return trap;
}

std::string PatternWords(std::string_view pattern) {
  std::vector<std::string> words;
  const bool mix = !pattern.empty() && pattern[0] == '~';
  for (char c : mix ? pattern.substr(1) : pattern)
    words.push_back(LetterWord(c));
  return mix ? absl::StrCat(absl::StrJoin(words, " | "), ", in no fixed order")
             : absl::StrJoin(words, ", ");
}

}  // namespace umwelt::experiments
