#include "world/maze.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "world/rng.h"

namespace umwelt::world {
namespace {

// The default maze of the paper's experiments ("Methodology and
// experimental scenario"): an 8 x 10 grid, 10 columns by 8 rows, in which
// obstacles limit the access to parts of the maze; every free cell is
// reachable from every other and both agents start from the same cell.
// The paper's figure is not available, so this layout was drawn once from
// that description. It must not be tuned to make results look like the
// paper's.
constexpr std::string_view kPaper8x10 =
    "; paper-8x10: drawn once from the paper's description; do not tune.\n"
    "S...#.....\n"
    ".##.#..#..\n"
    "....#..#..\n"
    ".#......#.\n"
    ".#..##..#.\n"
    ".#...#....\n"
    "...#.#.##.\n"
    "...#......\n";

// The paper's results speak of "the 8 × 20 maze" ("the scope covers most of
// the 8 × 20 maze", "δ ≃ 20 covers all the space"), twice the set-up's
// 8 × 10. This second drawing, 20 columns by 8 rows, was made once from the
// same description: its west half is paper-8x10, its east half drawn in the
// same manner (a quarter of the cells obstacles, every free cell reachable
// from every other, the start in the north-west corner). Not tuned either.
constexpr std::string_view kPaper8x20 =
    "; paper-8x20: drawn once from the paper's description; do not tune.\n"
    "S...#.........#.....\n"
    ".##.#..#...##...#.#.\n"
    "....#..#....#...#...\n"
    ".#......#...#.##....\n"
    ".#..##..#...#...#.#.\n"
    ".#...#.....#.#..#...\n"
    "...#.#.##..#....##..\n"
    "...#..........#.....\n";

// The same grid without obstacles, start at the top-left facing east.
constexpr std::string_view kOpen8x10 =
    "S.........\n"
    "..........\n"
    "..........\n"
    "..........\n"
    "..........\n"
    "..........\n"
    "..........\n"
    "..........\n";

struct BuiltinMaze {
  const char* name;
  std::string_view text;
};
constexpr BuiltinMaze kBuiltins[] = {
    {"paper-8x10", kPaper8x10},
    {"open-8x10", kOpen8x10},
    {"paper-8x20", kPaper8x20},
};

// A character as a person can read it in an error message.
std::string Printable(unsigned char c) {
  if (c >= 0x20 && c < 0x7f) return std::string(1, static_cast<char>(c));
  char buf[8];
  std::snprintf(buf, sizeof buf, "\\x%02x", c);
  return buf;
}

char StartChar(Heading h) {
  switch (h) {
    case Heading::kNorth:
      return '^';
    case Heading::kEast:
      return 'S';
    case Heading::kSouth:
      return 'v';
    case Heading::kWest:
      return '<';
  }
  return 'S';
}

// The line of `text` that starts at `*pos`, without its '\n' or a '\r'
// before it; `*pos` moves to the next line.
std::string_view NextLine(std::string_view text, size_t* pos) {
  size_t end = text.find('\n', *pos);
  if (end == std::string_view::npos) end = text.size();
  std::string_view line = text.substr(*pos, end - *pos);
  *pos = end + 1;
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  return line;
}

// The first row sets the width: no wider than a side may be.
absl::Status CheckFirstRowSide(std::string_view line, int64_t line_number,
                               const MazeLimits& limits) {
  if (line.size() <= static_cast<size_t>(limits.max_side)) {
    return absl::OkStatus();
  }
  return absl::ResourceExhaustedError(absl::StrCat(
      "maze line ", line_number, ": row has ", line.size(),
      " cells, more than the limit of ", limits.max_side, " per side"));
}

absl::Status CheckCharacters(std::string_view line, int64_t line_number) {
  for (size_t i = 0; i < line.size(); ++i) {
    switch (line[i]) {
      case '#':
      case '.':
      case 'f':
      case 'S':
      case '^':
      case '>':
      case 'v':
      case '<':
        break;
      default:
        return absl::InvalidArgumentError(
            absl::StrCat("maze line ", line_number, ", column ", i + 1,
                         ": unexpected character '",
                         Printable(static_cast<unsigned char>(line[i])),
                         "' (expected one of # . f S ^ > v <)"));
    }
  }
  return absl::OkStatus();
}

// Whether `line`, after `rows` rows of `width` cells, may be the next row:
// as wide as the first (the column named is the first where they differ:
// a missing cell or an extra one), and within the limits.
absl::Status CheckRowFits(std::string_view line, int64_t line_number,
                          int32_t rows, int32_t width,
                          const MazeLimits& limits) {
  if (line.size() != static_cast<size_t>(width)) {
    const size_t column = std::min(line.size(), static_cast<size_t>(width)) + 1;
    return absl::InvalidArgumentError(absl::StrCat(
        "maze line ", line_number, ", column ", column, ": row has ",
        line.size(), " cells, but row 1 has ", width));
  }
  if (rows >= limits.max_side) {
    return absl::ResourceExhaustedError(
        absl::StrCat("maze line ", line_number, ": more than ", limits.max_side,
                     " rows, the limit per side"));
  }
  if (int64_t{width} * (rows + 1) > limits.max_cells) {
    return absl::ResourceExhaustedError(
        absl::StrCat("maze line ", line_number, ": more than ",
                     limits.max_cells, " cells, the limit"));
  }
  return absl::OkStatus();
}

}  // namespace

Heading TurnLeft(Heading h) {
  return static_cast<Heading>((static_cast<uint8_t>(h) + 3) & 3);
}

Heading TurnRight(Heading h) {
  return static_cast<Heading>((static_cast<uint8_t>(h) + 1) & 3);
}

const char* HeadingName(Heading h) {
  switch (h) {
    case Heading::kNorth:
      return "N";
    case Heading::kEast:
      return "E";
    case Heading::kSouth:
      return "S";
    case Heading::kWest:
      return "W";
  }
  return "?";
}

Cell Ahead(Cell c, Heading h) {
  switch (h) {
    case Heading::kNorth:
      return Cell{c.x, c.y - 1};
    case Heading::kEast:
      return Cell{c.x + 1, c.y};
    case Heading::kSouth:
      return Cell{c.x, c.y + 1};
    case Heading::kWest:
      return Cell{c.x - 1, c.y};
  }
  return c;
}

uint64_t Fnv1a64(std::string_view bytes, uint64_t h) {
  for (unsigned char b : bytes) {
    h ^= b;
    h *= 0x100000001b3ULL;
  }
  return h;
}

absl::StatusOr<std::shared_ptr<const Maze>> Maze::Parse(
    std::string_view text, std::string name, const MazeLimits& limits) {
  auto maze = std::shared_ptr<Maze>(new Maze());
  maze->name_ = std::move(name);

  int64_t line_number = 0;
  int64_t first_empty_line = 0;  // an empty line not yet known to trail
  size_t pos = 0;
  while (pos < text.size()) {
    const std::string_view line = NextLine(text, &pos);
    ++line_number;
    if (!line.empty() && line.front() == ';') continue;
    if (line.empty()) {
      if (first_empty_line == 0) first_empty_line = line_number;
      continue;
    }
    if (first_empty_line != 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("maze line ", first_empty_line,
                       ": empty row (only trailing empty lines are ignored)"));
    }
    const int32_t rows = maze->height_;
    if (rows == 0) {
      if (auto s = CheckFirstRowSide(line, line_number, limits); !s.ok()) {
        return s;
      }
    }
    if (auto s = CheckCharacters(line, line_number); !s.ok()) return s;
    if (rows == 0) maze->width_ = static_cast<int32_t>(line.size());
    if (auto s = CheckRowFits(line, line_number, rows, maze->width_, limits);
        !s.ok()) {
      return s;
    }
    maze->AppendRow(line);
  }
  return Finish(std::move(maze));
}

void Maze::AppendRow(std::string_view line) {
  const int32_t y = height_++;
  for (int32_t x = 0; x < width_; ++x) {
    const char c = line[static_cast<size_t>(x)];
    walls_.push_back(c == '#' ? 1 : 0);
    if (c == '#') continue;
    const Cell cell{x, y};
    free_cells_.push_back(cell);
    switch (c) {
      case 'f':
        initial_food_.push_back(cell);
        break;
      case 'S':
      case '>':
        starts_.push_back({cell, Heading::kEast});
        break;
      case '^':
        starts_.push_back({cell, Heading::kNorth});
        break;
      case 'v':
        starts_.push_back({cell, Heading::kSouth});
        break;
      case '<':
        starts_.push_back({cell, Heading::kWest});
        break;
      default:
        break;
    }
  }
}

absl::StatusOr<std::shared_ptr<const Maze>> Maze::Finish(
    std::shared_ptr<Maze> maze) {
  if (maze->height_ == 0) return absl::InvalidArgumentError("maze has no rows");
  if (maze->free_cells_.empty()) {
    return absl::InvalidArgumentError("maze has no free cell");
  }
  if (maze->starts_.empty()) {
    maze->starts_.push_back({maze->free_cells_.front(), Heading::kEast});
  }
  maze->fingerprint_ = Fnv1a64(maze->ToText());
  return std::shared_ptr<const Maze>(std::move(maze));
}

absl::StatusOr<std::shared_ptr<const Maze>> Maze::Builtin(
    std::string_view name) {
  for (const BuiltinMaze& builtin : kBuiltins) {
    if (name == builtin.name) return Parse(builtin.text, builtin.name);
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown built-in maze '", std::string(name),
                   "' (known: ", absl::StrJoin(BuiltinNames(), ", "), ")"));
}

std::vector<std::string> Maze::BuiltinNames() {
  std::vector<std::string> names;
  for (const BuiltinMaze& builtin : kBuiltins) names.push_back(builtin.name);
  return names;
}

namespace {

// Grows the walls of a `width` x `height` grid whose free cells are
// connected, one rectangular block at a time, rejecting every block that
// would disconnect them. Returns the number of walls placed.
class WallGrower {
 public:
  WallGrower(int32_t width, int32_t height)
      : width_(width),
        height_(height),
        walls_(static_cast<size_t>(width) * height, 0),
        stamp_(walls_.size(), 0),
        free_count_(static_cast<int64_t>(walls_.size())) {}

  std::vector<uint8_t>& walls() { return walls_; }

  // Tries to turn the block [x, x+w) x [y, y+h) into walls. Returns the
  // number of new walls (0 when the block was already walls or rejected).
  int64_t TryBlock(int32_t x, int32_t y, int32_t w, int32_t h) {
    block_.clear();
    for (int32_t yy = y; yy < y + h; ++yy) {
      for (int32_t xx = x; xx < x + w; ++xx) {
        const int64_t i = Index(xx, yy);
        if (walls_[i] == 0) block_.push_back(i);
      }
    }
    const int64_t added = static_cast<int64_t>(block_.size());
    if (added == 0 || added >= free_count_) return 0;
    for (int64_t i : block_) walls_[i] = 1;
    if (!StaysConnected(x, y, w, h)) {
      for (int64_t i : block_) walls_[i] = 0;
      return 0;
    }
    free_count_ -= added;
    return added;
  }

 private:
  int64_t Index(int32_t x, int32_t y) const { return int64_t{y} * width_ + x; }
  bool Free(int32_t x, int32_t y) const {
    return x >= 0 && y >= 0 && x < width_ && y < height_ &&
           walls_[Index(x, y)] == 0;
  }

  // The free cells were connected before the block was walled. They still
  // are exactly when the free cells bordering the block are all in one
  // component: a path between two cells that crossed the block can go
  // around it from where it entered to where it left. So a search from
  // one border cell stops as soon as it has reached all of them, which is
  // usually long before it has visited the whole maze.
  bool StaysConnected(int32_t x, int32_t y, int32_t w, int32_t h) {
    const uint32_t border_mark = NextEpoch();
    const uint32_t seen_mark = NextEpoch();
    border_.clear();
    auto add_border = [&](int32_t bx, int32_t by) {
      if (!Free(bx, by)) return;
      const int64_t i = Index(bx, by);
      if (stamp_[i] == border_mark) return;
      stamp_[i] = border_mark;
      border_.push_back(i);
    };
    for (int32_t xx = x; xx < x + w; ++xx) {
      add_border(xx, y - 1);
      add_border(xx, y + h);
    }
    for (int32_t yy = y; yy < y + h; ++yy) {
      add_border(x - 1, yy);
      add_border(x + w, yy);
    }
    if (border_.empty()) return true;
    int64_t border_left = static_cast<int64_t>(border_.size()) - 1;
    if (border_left == 0) return true;
    queue_.clear();
    queue_.push_back(border_.front());
    stamp_[border_.front()] = seen_mark;
    for (size_t head = 0; head < queue_.size(); ++head) {
      const int64_t i = queue_[head];
      const int32_t cx = static_cast<int32_t>(i % width_);
      const int32_t cy = static_cast<int32_t>(i / width_);
      const int32_t nx[4] = {cx, cx + 1, cx, cx - 1};
      const int32_t ny[4] = {cy - 1, cy, cy + 1, cy};
      for (int k = 0; k < 4; ++k) {
        if (!Free(nx[k], ny[k])) continue;
        const int64_t n = Index(nx[k], ny[k]);
        if (stamp_[n] == seen_mark) continue;
        if (stamp_[n] == border_mark && --border_left == 0) return true;
        stamp_[n] = seen_mark;
        queue_.push_back(n);
      }
    }
    return false;
  }

  uint32_t NextEpoch() {
    if (++epoch_ == 0) {
      std::fill(stamp_.begin(), stamp_.end(), 0);
      epoch_ = 1;
    }
    return epoch_;
  }

  int32_t width_;
  int32_t height_;
  std::vector<uint8_t> walls_;
  std::vector<uint32_t> stamp_;
  uint32_t epoch_ = 0;
  int64_t free_count_;
  std::vector<int64_t> block_;
  std::vector<int64_t> border_;
  std::vector<int64_t> queue_;
};

}  // namespace

absl::StatusOr<std::shared_ptr<const Maze>> Maze::Generate(
    int32_t width, int32_t height, uint64_t seed, double wall_density,
    const MazeLimits& limits) {
  if (width < 2 || height < 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("maze generator: width and height must be at least 2, "
                     "got ",
                     width, "x", height));
  }
  if (!(wall_density >= 0.0 && wall_density < 0.6)) {
    return absl::InvalidArgumentError(
        absl::StrCat("maze generator: wall_density must be in [0, 0.6), got ",
                     wall_density));
  }
  if (width > limits.max_side || height > limits.max_side) {
    return absl::ResourceExhaustedError(
        absl::StrCat("maze generator: ", width, "x", height,
                     " exceeds the limit of ", limits.max_side, " per side"));
  }
  const int64_t cells = int64_t{width} * height;
  if (cells > limits.max_cells) {
    return absl::ResourceExhaustedError(
        absl::StrCat("maze generator: ", width, "x", height, " has ", cells,
                     " cells, more than the limit of ", limits.max_cells));
  }

  // The schedule of draws is part of the generator's determinism: per
  // attempt, block width, block height, column, row (docs/determinism.md).
  Rng rng(seed);
  const int64_t target = static_cast<int64_t>(
      std::llround(wall_density * static_cast<double>(cells)));
  const int32_t max_block = std::max(1, std::min(width, height) / 8);
  const int64_t max_attempts = 256 + 4 * target;
  WallGrower grower(width, height);
  int64_t wall_count = 0;
  for (int64_t attempt = 0; attempt < max_attempts && wall_count < target;
       ++attempt) {
    const int64_t remaining = target - wall_count;
    int32_t w = 1 + static_cast<int32_t>(rng.Uniform(max_block));
    int32_t h = 1 + static_cast<int32_t>(rng.Uniform(max_block));
    w = static_cast<int32_t>(std::min<int64_t>(w, remaining));
    h = static_cast<int32_t>(
        std::min<int64_t>(h, std::max<int64_t>(1, remaining / w)));
    const int32_t x = static_cast<int32_t>(rng.Uniform(width - w + 1));
    const int32_t y = static_cast<int32_t>(rng.Uniform(height - h + 1));
    wall_count += grower.TryBlock(x, y, w, h);
  }

  auto maze = std::shared_ptr<Maze>(new Maze());
  maze->name_ = absl::StrCat("generated-", width, "x", height, "-seed", seed,
                             "-density", wall_density);
  maze->width_ = width;
  maze->height_ = height;
  maze->walls_ = std::move(grower.walls());
  for (int64_t i = 0; i < cells; ++i) {
    if (maze->walls_[i] == 0) maze->free_cells_.push_back(maze->CellAt(i));
  }
  maze->starts_.push_back({maze->free_cells_.front(), Heading::kEast});
  maze->fingerprint_ = Fnv1a64(maze->ToText());
  return std::shared_ptr<const Maze>(std::move(maze));
}

std::string Maze::ToText() const {
  const size_t stride = static_cast<size_t>(width_) + 1;
  std::string text(stride * height_, '.');
  for (int32_t y = 0; y < height_; ++y) {
    for (int32_t x = 0; x < width_; ++x) {
      if (walls_[Index(Cell{x, y})] != 0) text[y * stride + x] = '#';
    }
    text[y * stride + width_] = '\n';
  }
  for (const Cell& c : initial_food_) text[c.y * stride + c.x] = 'f';
  for (const StartCell& s : starts_) {
    text[s.cell.y * stride + s.cell.x] = StartChar(s.heading);
  }
  return text;
}

}  // namespace umwelt::world
