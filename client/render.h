// Text renderings of a WorldView and of tick-stream messages, for
// terminals, logs and tests. Pure functions; safe from any thread.
//
// A frame (RenderFrame) for a 5x2 maze with one body and one food unit:
//
//   session s-1-ab12  tick 3/10  RUNNING  food 1
//   #######
//   #.>.*.#
//   #.#...#
//   #######
//   > agent-1  (1,0) E  food 0  bumps 1  steps 1  idles 0  step ok
//   # wall  . free  * food  ^ > v < agent-1 facing N E S W
//
// (with more bodies the legend adds "2-9 a-z agents 2-35").
//
// Legend: '#' wall (the border is the wall outside the grid), '.' free,
// '*' food. The first body to join is drawn as an arrow showing its
// heading ('^' north, '>' east, 'v' south, '<' west); the n-th body
// (n ≥ 2) as the character n in base 36 ('2' … '9', then 'a' … 'z'), or
// '@' beyond 35; each body's line under the maze gives its heading.
#ifndef UMWELT_CLIENT_RENDER_H_
#define UMWELT_CLIENT_RENDER_H_

#include <cstdint>
#include <optional>
#include <string>

#include "client/world_view.h"
#include "umwelt/v1/umwelt.pb.h"

namespace umwelt::client {

struct RenderOptions {
  // The session's tick limit, shown as "tick 3/10"; unknown: "tick 3".
  std::optional<uint64_t> tick_limit;
  // The largest part of the maze drawn, in cells; 0 means no limit. A
  // larger maze is drawn through a window that keeps the first active body
  // in view, and the status line says which columns and rows it shows.
  int32_t max_columns = 0;
  int32_t max_rows = 0;
  // Whether the legend line ends the frame.
  bool legend = true;
};

// The frame: a status line, the maze with its border, one line per body,
// and the legend; every line ends with '\n'. A view without a keyframe
// renders as a single "waiting for the first keyframe" line.
std::string RenderFrame(const WorldView& view, const RenderOptions& options);

// The maze of `keyframe` alone, as at the end of an agent's run: one line
// per row of maze_text (no border; lines that are empty or start with ';'
// are left out), '#' wall, '.' free, '*' food, and every active body as
// '^' '>' 'v' '<' by its heading; then a legend line
//   # wall  . free  * food (1 unit)  ^ > v < the agent, by heading
// and, when there are several bodies, a line per body:
//     agent-2 at (3,1) facing west
// Every line ends with '\n'. Cells outside the text's rows are not drawn.
std::string DrawMaze(const v1::Keyframe& keyframe);

// The character drawn for bodies()[index] heading `heading` (see above).
char BodySymbol(size_t index, v1::Heading heading);
// "N", "E", "S", "W" ("?" for UNSPECIFIED).
const char* HeadingLetter(v1::Heading heading);
// "step", "turn_left", "turn_right" ("none" for UNSPECIFIED).
std::string ExperimentName(v1::ExperimentType experiment);

// One plain line for a tick, without '\n':
//   tick 12 agent-1 step ok (3,4) E food=2 bumps=1 steps=5 idles=0 ate
// with " | " between agents, " reward=R" (the running total) for scoped
// bodies, " food_added=N" when a batch appeared and the status when it
// is not RUNNING:
//   tick 999 agent-1 idle (3,4) E food=9 bumps=0 steps=700 idles=3 TRUNCATED
std::string FormatTickLine(const v1::Tick& tick);

// One plain line for a keyframe, without '\n':
//   keyframe 0 RUNNING 10x8 food=18 agents=1
std::string FormatKeyframeLine(const v1::Keyframe& keyframe);

}  // namespace umwelt::client

#endif  // UMWELT_CLIENT_RENDER_H_
