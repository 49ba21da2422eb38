// Mazes: an immutable grid of walls and free cells, with start cells and
// optional food at tick 0.
//
// A Maze is built once (parsed, built in, or generated) and then shared by
// every world that uses it as std::shared_ptr<const Maze>; it is immutable
// and safe to read from any thread.
//
// Text format (one line per row, all rows the same width, '\n' or "\r\n"):
//   '#' wall   '.' free   'f' free, with food at tick 0
//   'S' start facing east   '^' '>' 'v' '<' start facing N, E, S, W
// Lines whose first character is ';' are comments and are skipped (they
// still count in line numbers); trailing empty lines are ignored, while an
// empty line followed by another row is an error. Everything outside the
// grid is wall.
#ifndef UMWELT_WORLD_MAZE_H_
#define UMWELT_WORLD_MAZE_H_

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace umwelt::world {

enum class Heading : uint8_t { kNorth = 0, kEast = 1, kSouth = 2, kWest = 3 };

// 90° counter-clockwise / clockwise.
Heading TurnLeft(Heading h);
Heading TurnRight(Heading h);
// "N", "E", "S", "W".
const char* HeadingName(Heading h);

// A cell: x is the column (0 = west), y the row (0 = north).
struct Cell {
  int32_t x = 0;
  int32_t y = 0;
  friend bool operator==(const Cell&, const Cell&) = default;
};

// The cell one step ahead of `c` facing `h` (north is y - 1).
Cell Ahead(Cell c, Heading h);

struct StartCell {
  Cell cell;
  Heading heading = Heading::kEast;
  friend bool operator==(const StartCell&, const StartCell&) = default;
};

// Limits a parser or generator enforces; the server passes its flags.
struct MazeLimits {
  int32_t max_side = 1024;
  int64_t max_cells = 1 << 20;
};

class Maze {
 public:
  // Parses the text format. Errors are INVALID_ARGUMENT and name the line
  // and column (1-based) of the first problem, e.g.
  // clang-format off
  //   "maze line 3, column 7: unexpected character 'x' (expected one of # . f S ^ > v <)"
  //   "maze line 4, column 10: row has 9 cells, but row 1 has 10"
  //   "maze line 5: empty row (only trailing empty lines are ignored)"
  //   "maze has no rows"
  //   "maze has no free cell"
  // clang-format on
  // ("row 1" is the first row of the grid, wherever its line is), and
  // RESOURCE_EXHAUSTED naming the line where it exceeds `limits`.
  static absl::StatusOr<std::shared_ptr<const Maze>> Parse(
      std::string_view text, std::string name = "inline",
      const MazeLimits& limits = {});

  // A built-in maze by name; INVALID_ARGUMENT naming the known names for
  // an unknown one.
  static absl::StatusOr<std::shared_ptr<const Maze>> Builtin(
      std::string_view name);
  // The built-in names, "paper-8x10" first.
  static std::vector<std::string> BuiltinNames();

  // A seeded maze: rectangular wall blocks placed at random until about
  // `wall_density` of the cells are walls, keeping every free cell connected
  // to every other (4-neighbourhood); one start cell facing east at the
  // first free cell in reading order. INVALID_ARGUMENT for sides < 2 or a
  // density outside [0, 0.6); RESOURCE_EXHAUSTED beyond `limits`.
  // Blocks have sides in [1, max(1, min(width, height) / 8)]; a block that
  // would disconnect the free cells is rejected. The wall count reaches
  // round(wall_density * cells) unless 256 + 4 * that many attempts run
  // out first. The same arguments give the same maze everywhere: the
  // draws are specified in docs/determinism.md.
  static absl::StatusOr<std::shared_ptr<const Maze>> Generate(
      int32_t width, int32_t height, uint64_t seed, double wall_density = 0.2,
      const MazeLimits& limits = {});

  const std::string& name() const { return name_; }
  int32_t width() const { return width_; }
  int32_t height() const { return height_; }
  int64_t cell_count() const { return int64_t{width_} * height_; }

  bool InGrid(Cell c) const {
    return c.x >= 0 && c.y >= 0 && c.x < width_ && c.y < height_;
  }
  // Outside the grid counts as wall.
  bool IsWall(Cell c) const { return !InGrid(c) || walls_[Index(c)] != 0; }
  // Row-major index of an in-grid cell.
  int64_t Index(Cell c) const { return int64_t{c.y} * width_ + c.x; }
  Cell CellAt(int64_t index) const {
    return Cell{static_cast<int32_t>(index % width_),
                static_cast<int32_t>(index / width_)};
  }

  // Start cells in reading order. Never empty: a maze without an explicit
  // start uses its first free cell, facing east.
  const std::vector<StartCell>& starts() const { return starts_; }
  // Cells marked 'f', in reading order.
  const std::vector<Cell>& initial_food() const { return initial_food_; }
  // Free cells in reading order.
  const std::vector<Cell>& free_cells() const { return free_cells_; }

  // The maze in the text format (no comments, '\n' after every row, east
  // starts as 'S', the implicit start of a maze without one written out);
  // Parse(ToText()) gives an equal maze.
  std::string ToText() const;
  // FNV-1a 64 of ToText(): identifies the maze in state hashes.
  uint64_t Fingerprint() const { return fingerprint_; }

 private:
  Maze() = default;
  // Parse's steps: one row of a checked line (height_ grows by one), and
  // the checks and defaults once every row is in.
  void AppendRow(std::string_view line);
  static absl::StatusOr<std::shared_ptr<const Maze>> Finish(
      std::shared_ptr<Maze> maze);
  std::string name_;
  int32_t width_ = 0;
  int32_t height_ = 0;
  std::vector<uint8_t> walls_;  // row-major, 1 = wall
  std::vector<StartCell> starts_;
  std::vector<Cell> initial_food_;
  std::vector<Cell> free_cells_;
  uint64_t fingerprint_ = 0;
};

// FNV-1a 64 over bytes, continuing from `h` (offset basis by default).
uint64_t Fnv1a64(std::string_view bytes, uint64_t h = 0xcbf29ce484222325ULL);

}  // namespace umwelt::world

#endif  // UMWELT_WORLD_MAZE_H_
