#include "world/maze.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "gtest/gtest.h"

namespace umwelt::world {
namespace {

std::shared_ptr<const Maze> MustParse(std::string_view text) {
  auto maze = Maze::Parse(text);
  EXPECT_TRUE(maze.ok()) << maze.status();
  return maze.ok() ? *maze : nullptr;
}

// The number of free cells reachable from the first one (4-neighbourhood).
size_t Reachable(const Maze& maze) {
  std::vector<bool> seen(static_cast<size_t>(maze.cell_count()), false);
  std::vector<Cell> stack = {maze.free_cells().front()};
  seen[maze.Index(stack.back())] = true;
  size_t count = 0;
  while (!stack.empty()) {
    const Cell c = stack.back();
    stack.pop_back();
    ++count;
    for (Heading h :
         {Heading::kNorth, Heading::kEast, Heading::kSouth, Heading::kWest}) {
      const Cell n = Ahead(c, h);
      if (maze.IsWall(n) || seen[maze.Index(n)]) continue;
      seen[maze.Index(n)] = true;
      stack.push_back(n);
    }
  }
  return count;
}

int64_t WallCount(const Maze& maze) {
  return maze.cell_count() - static_cast<int64_t>(maze.free_cells().size());
}

void ExpectError(std::string_view text, absl::StatusCode code,
                 const std::string& message, const MazeLimits& limits = {}) {
  auto maze = Maze::Parse(text, "inline", limits);
  ASSERT_FALSE(maze.ok()) << "parsed: " << text;
  EXPECT_EQ(maze.status().code(), code) << maze.status();
  EXPECT_EQ(std::string(maze.status().message()), message);
}

TEST(Headings, TurnsAndAhead) {
  EXPECT_EQ(TurnLeft(Heading::kNorth), Heading::kWest);
  EXPECT_EQ(TurnLeft(Heading::kWest), Heading::kSouth);
  EXPECT_EQ(TurnLeft(Heading::kSouth), Heading::kEast);
  EXPECT_EQ(TurnLeft(Heading::kEast), Heading::kNorth);
  EXPECT_EQ(TurnRight(Heading::kNorth), Heading::kEast);
  EXPECT_EQ(TurnRight(Heading::kEast), Heading::kSouth);
  EXPECT_EQ(TurnRight(Heading::kSouth), Heading::kWest);
  EXPECT_EQ(TurnRight(Heading::kWest), Heading::kNorth);
  EXPECT_EQ(Ahead({3, 3}, Heading::kNorth), (Cell{3, 2}));
  EXPECT_EQ(Ahead({3, 3}, Heading::kEast), (Cell{4, 3}));
  EXPECT_EQ(Ahead({3, 3}, Heading::kSouth), (Cell{3, 4}));
  EXPECT_EQ(Ahead({3, 3}, Heading::kWest), (Cell{2, 3}));
  EXPECT_STREQ(HeadingName(Heading::kNorth), "N");
  EXPECT_STREQ(HeadingName(Heading::kEast), "E");
  EXPECT_STREQ(HeadingName(Heading::kSouth), "S");
  EXPECT_STREQ(HeadingName(Heading::kWest), "W");
}

TEST(Fnv1a64, KnownValues) {
  EXPECT_EQ(Fnv1a64(""), 0xcbf29ce484222325ULL);
  EXPECT_EQ(Fnv1a64("a"), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(Fnv1a64("foobar"), 0x85944171f73967e8ULL);
  EXPECT_EQ(Fnv1a64("bar", Fnv1a64("foo")), Fnv1a64("foobar"));
}

TEST(MazeParse, EveryCharacter) {
  auto maze = Maze::Parse(
      "#.f\n"
      "S^>\n"
      "v<.\n",
      "every");
  ASSERT_TRUE(maze.ok()) << maze.status();
  const Maze& m = **maze;
  EXPECT_EQ(m.name(), "every");
  EXPECT_EQ(m.width(), 3);
  EXPECT_EQ(m.height(), 3);
  EXPECT_EQ(m.cell_count(), 9);
  EXPECT_TRUE(m.IsWall({0, 0}));
  EXPECT_FALSE(m.IsWall({1, 0}));
  EXPECT_TRUE(m.IsWall({-1, 1}));
  EXPECT_TRUE(m.IsWall({3, 1}));
  EXPECT_TRUE(m.IsWall({1, -1}));
  EXPECT_TRUE(m.IsWall({1, 3}));
  EXPECT_EQ(m.initial_food(), (std::vector<Cell>{Cell{2, 0}}));
  const std::vector<StartCell> starts = {
      {{0, 1}, Heading::kEast}, {{1, 1}, Heading::kNorth},
      {{2, 1}, Heading::kEast}, {{0, 2}, Heading::kSouth},
      {{1, 2}, Heading::kWest},
  };
  EXPECT_EQ(m.starts(), starts);
  ASSERT_EQ(m.free_cells().size(), 8u);
  EXPECT_EQ(m.free_cells().front(), (Cell{1, 0}));
  EXPECT_EQ(m.free_cells().back(), (Cell{2, 2}));
  EXPECT_EQ(m.Index({2, 1}), 5);
  EXPECT_EQ(m.CellAt(5), (Cell{2, 1}));
}

TEST(MazeParse, WithoutStartUsesFirstFreeCellFacingEast) {
  auto m = MustParse("##.\n...\n");
  ASSERT_NE(m, nullptr);
  ASSERT_EQ(m->starts().size(), 1u);
  EXPECT_EQ(m->starts()[0].cell, (Cell{2, 0}));
  EXPECT_EQ(m->starts()[0].heading, Heading::kEast);
}

TEST(MazeParse, CommentsAndTrailingEmptyLines) {
  auto plain = MustParse("S.#\n..f\n");
  auto commented = MustParse(
      "; a comment first\n"
      "S.#\n"
      ";; and one between rows, with odd characters: x y z\n"
      "..f\n"
      "; and one last\n"
      "\n"
      "\n");
  ASSERT_NE(plain, nullptr);
  ASSERT_NE(commented, nullptr);
  EXPECT_EQ(commented->ToText(), plain->ToText());
  EXPECT_EQ(commented->height(), 2);
  // Without a final newline too.
  auto unterminated = MustParse("S.#\n..f");
  ASSERT_NE(unterminated, nullptr);
  EXPECT_EQ(unterminated->ToText(), plain->ToText());
}

TEST(MazeParse, CrLfLineEndings) {
  auto lf = MustParse("; c\nS.#\n..f\n\n");
  auto crlf = MustParse("; c\r\nS.#\r\n..f\r\n\r\n");
  ASSERT_NE(lf, nullptr);
  ASSERT_NE(crlf, nullptr);
  EXPECT_EQ(crlf->width(), 3);
  EXPECT_EQ(crlf->ToText(), lf->ToText());
  EXPECT_EQ(crlf->Fingerprint(), lf->Fingerprint());
}

TEST(MazeParse, UnexpectedCharacterNamesLineAndColumn) {
  // Comment lines count in the numbering.
  ExpectError(
      "; header\n"
      "..........\n"
      "......x...\n",
      absl::StatusCode::kInvalidArgument,
      "maze line 3, column 7: unexpected character 'x' (expected one of "
      "# . f S ^ > v <)");
  ExpectError("S.\n.\t\n", absl::StatusCode::kInvalidArgument,
              "maze line 2, column 2: unexpected character '\\x09' (expected "
              "one of # . f S ^ > v <)");
  // A comment marker is only one in the first column.
  ExpectError("S;\n", absl::StatusCode::kInvalidArgument,
              "maze line 1, column 2: unexpected character ';' (expected one "
              "of # . f S ^ > v <)");
  // A lone '\r' inside a line is a character like any other.
  ExpectError("S\r.\n", absl::StatusCode::kInvalidArgument,
              "maze line 1, column 2: unexpected character '\\x0d' (expected "
              "one of # . f S ^ > v <)");
}

TEST(MazeParse, RowWidthMismatch) {
  ExpectError(
      "..........\n"
      "..........\n"
      "; comment\n"
      ".........\n",
      absl::StatusCode::kInvalidArgument,
      "maze line 4, column 10: row has 9 cells, but row 1 has 10");
  ExpectError(
      "; the first row is on line 2\n"
      "...\n"
      "....\n",
      absl::StatusCode::kInvalidArgument,
      "maze line 3, column 4: row has 4 cells, but row 1 has 3");
  // The column is where the rows part: a missing cell, or the first extra.
  ExpectError("##\n#\n", absl::StatusCode::kInvalidArgument,
              "maze line 2, column 2: row has 1 cells, but row 1 has 2");
  ExpectError("..\n.....\n", absl::StatusCode::kInvalidArgument,
              "maze line 2, column 3: row has 5 cells, but row 1 has 2");
}

TEST(MazeParse, EmptyRowBetweenRows) {
  ExpectError("...\n...\n\n; c\n...\n", absl::StatusCode::kInvalidArgument,
              "maze line 3: empty row (only trailing empty lines are "
              "ignored)");
  ExpectError("\n...\n", absl::StatusCode::kInvalidArgument,
              "maze line 1: empty row (only trailing empty lines are "
              "ignored)");
}

TEST(MazeParse, NoRowsOrNoFreeCell) {
  ExpectError("", absl::StatusCode::kInvalidArgument, "maze has no rows");
  ExpectError("; only a comment\n\n", absl::StatusCode::kInvalidArgument,
              "maze has no rows");
  ExpectError("###\n###\n", absl::StatusCode::kInvalidArgument,
              "maze has no free cell");
}

TEST(MazeParse, LimitsAreResourceExhausted) {
  MazeLimits limits;
  limits.max_side = 4;
  limits.max_cells = 12;
  // Exactly at the limits parses.
  auto ok = Maze::Parse("....\n....\n....\n", "ok", limits);
  EXPECT_TRUE(ok.ok()) << ok.status();
  ExpectError("; c\n.....\n", absl::StatusCode::kResourceExhausted,
              "maze line 2: row has 5 cells, more than the limit of 4 per "
              "side",
              limits);
  ExpectError(".\n.\n.\n.\n.\n", absl::StatusCode::kResourceExhausted,
              "maze line 5: more than 4 rows, the limit per side", limits);
  ExpectError("....\n....\n....\n....\n", absl::StatusCode::kResourceExhausted,
              "maze line 4: more than 12 cells, the limit", limits);
  // The default limits stop a 1025-wide row.
  ExpectError(std::string(1025, '.'), absl::StatusCode::kResourceExhausted,
              "maze line 1: row has 1025 cells, more than the limit of 1024 "
              "per side");
}

TEST(MazeBuiltin, NamesPaperFirst) {
  const std::vector<std::string> names = Maze::BuiltinNames();
  ASSERT_GE(names.size(), 2u);
  EXPECT_EQ(names[0], "paper-8x10");
  EXPECT_EQ(names[1], "open-8x10");
  for (const std::string& name : names) {
    auto maze = Maze::Builtin(name);
    ASSERT_TRUE(maze.ok()) << name << ": " << maze.status();
    EXPECT_EQ((*maze)->name(), name);
    EXPECT_EQ(Reachable(**maze), (*maze)->free_cells().size()) << name;
  }
}

TEST(MazeBuiltin, PaperIsTenColumnsByEightRowsWithObstacles) {
  auto maze = Maze::Builtin("paper-8x10");
  ASSERT_TRUE(maze.ok()) << maze.status();
  const Maze& m = **maze;
  EXPECT_EQ(m.width(), 10);
  EXPECT_EQ(m.height(), 8);
  ASSERT_EQ(m.starts().size(), 1u);
  EXPECT_FALSE(m.IsWall(m.starts()[0].cell));
  EXPECT_TRUE(m.initial_food().empty());
  // Obstacles inside, and every free cell reachable from every other.
  EXPECT_GT(WallCount(m), 0);
  EXPECT_EQ(Reachable(m), m.free_cells().size());
  // Its fingerprint, which every state hash of a paper session covers,
  // pinned (from tests/world/rng_golden.py): a changed layout changes every
  // recorded hash, and must not pass unnoticed.
  EXPECT_EQ(m.Fingerprint(), 0x04842a95633ffe4aULL);
}

TEST(MazeBuiltin, Paper8x20IsTwentyColumnsWithPaper8x10AsItsWestHalf) {
  auto wide = Maze::Builtin("paper-8x20");
  auto narrow = Maze::Builtin("paper-8x10");
  ASSERT_TRUE(wide.ok() && narrow.ok());
  const Maze& w = **wide;
  const Maze& n = **narrow;
  EXPECT_EQ(w.width(), 20);
  EXPECT_EQ(w.height(), 8);
  for (int32_t y = 0; y < n.height(); ++y) {
    for (int32_t x = 0; x < n.width(); ++x) {
      EXPECT_EQ(w.IsWall({x, y}), n.IsWall({x, y})) << x << "," << y;
    }
  }
  EXPECT_EQ(w.starts(), n.starts());
  // The same share of obstacles as paper-8x10, and no cell cut off.
  EXPECT_EQ(WallCount(w), 2 * WallCount(n));
  EXPECT_EQ(Reachable(w), w.free_cells().size());
}

TEST(MazeBuiltin, OpenHasNoWallsAndStartsTopLeft) {
  auto maze = Maze::Builtin("open-8x10");
  ASSERT_TRUE(maze.ok()) << maze.status();
  const Maze& m = **maze;
  EXPECT_EQ(m.width(), 10);
  EXPECT_EQ(m.height(), 8);
  EXPECT_EQ(WallCount(m), 0);
  ASSERT_EQ(m.starts().size(), 1u);
  EXPECT_EQ(m.starts()[0].cell, (Cell{0, 0}));
  EXPECT_EQ(m.starts()[0].heading, Heading::kEast);
}

TEST(MazeBuiltin, UnknownNameListsKnownOnes) {
  auto maze = Maze::Builtin("paper-9x9");
  ASSERT_FALSE(maze.ok());
  EXPECT_EQ(maze.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(maze.status().message()),
            "unknown built-in maze 'paper-9x9' (known: paper-8x10, "
            "open-8x10, paper-8x20)");
}

void ExpectSameLayout(const Maze& a, const Maze& b) {
  EXPECT_EQ(a.width(), b.width());
  EXPECT_EQ(a.height(), b.height());
  EXPECT_EQ(a.free_cells(), b.free_cells());
  EXPECT_EQ(a.starts(), b.starts());
  EXPECT_EQ(a.initial_food(), b.initial_food());
  EXPECT_EQ(a.ToText(), b.ToText());
  EXPECT_EQ(a.Fingerprint(), b.Fingerprint());
}

TEST(MazeText, RoundTrip) {
  std::vector<std::shared_ptr<const Maze>> mazes;
  for (const std::string& name : Maze::BuiltinNames()) {
    mazes.push_back(*Maze::Builtin(name));
  }
  mazes.push_back(MustParse("; c\r\n#.f.\r\n>^v<\r\n.S.#\r\n"));
  mazes.push_back(MustParse("##.\n...\n"));  // implicit start
  mazes.push_back(*Maze::Generate(20, 12, 3));
  for (const auto& maze : mazes) {
    ASSERT_NE(maze, nullptr);
    auto again = Maze::Parse(maze->ToText(), maze->name());
    ASSERT_TRUE(again.ok()) << again.status();
    ExpectSameLayout(*maze, **again);
    EXPECT_EQ(maze->Fingerprint(), Fnv1a64(maze->ToText()));
  }
}

TEST(MazeText, CanonicalForm) {
  auto m = MustParse("; c\r\n#.f.\r\n>^v<\r\n");
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->ToText(), "#.f.\nS^v<\n");
  auto implicit = MustParse("##.\n...\n");
  ASSERT_NE(implicit, nullptr);
  EXPECT_EQ(implicit->ToText(), "##S\n...\n");
  // The same maze written either way has the same fingerprint.
  EXPECT_EQ(implicit->Fingerprint(), MustParse("##S\n...\n")->Fingerprint());
  EXPECT_NE(implicit->Fingerprint(), MustParse("##S\n..f\n")->Fingerprint());
}

TEST(MazeGenerate, DeterministicBySeed) {
  auto a = Maze::Generate(32, 32, 99);
  auto b = Maze::Generate(32, 32, 99);
  auto c = Maze::Generate(32, 32, 100);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ((*a)->ToText(), (*b)->ToText());
  EXPECT_EQ((*a)->name(), (*b)->name());
  EXPECT_NE((*a)->ToText(), (*c)->ToText());
  EXPECT_NE((*a)->name(), (*c)->name());
}

TEST(MazeGenerate, GoldenMazes) {
  // Computed by tests/world/rng_golden.py, which follows the generator's
  // specification in docs/determinism.md with a plain flood fill.
  auto maze = Maze::Generate(16, 16, 5, 0.3);
  ASSERT_TRUE(maze.ok()) << maze.status();
  EXPECT_EQ((*maze)->ToText(),
            "S.......##.####.\n"
            "..##..##...##.#.\n"
            "#.##.#.#........\n"
            "#...##.###.##...\n"
            "##..##.....##..#\n"
            "#.........##....\n"
            ".#........###..#\n"
            ".#..#.#.#..##...\n"
            "....#.#.........\n"
            "....#...##..#..#\n"
            "...#...##.......\n"
            ".......##..###..\n"
            ".......##.####..\n"
            "...##..####.....\n"
            "#...#....#......\n"
            "................\n");
  struct Case {
    int32_t width, height;
    uint64_t seed;
    double density;
    uint64_t fingerprint;
    int64_t walls;
  };
  const Case cases[] = {
      {16, 16, 5, 0.3, 0xbed4a84c89d989abULL, 77},
      {32, 32, 11, 0.2, 0xe6f7be8966deb6b3ULL, 205},
      {100, 60, 12, 0.3, 0x10b4aafc16ffce34ULL, 1800},
      {10, 8, 3, 0.45, 0xa6deee5fb7633110ULL, 36},
  };
  for (const Case& c : cases) {
    auto m = Maze::Generate(c.width, c.height, c.seed, c.density);
    ASSERT_TRUE(m.ok()) << m.status();
    EXPECT_EQ((*m)->Fingerprint(), c.fingerprint)
        << c.width << "x" << c.height << " seed " << c.seed;
    EXPECT_EQ(WallCount(**m), c.walls);
  }
}

TEST(MazeGenerate, ConnectedWithTheRequestedDensity) {
  struct Case {
    int32_t width, height;
    double density;
  };
  const Case cases[] = {{32, 32, 0.2}, {100, 60, 0.2}, {100, 60, 0.4},
                        {10, 8, 0.3},  {2, 2, 0.5},    {64, 16, 0.55},
                        {17, 3, 0.25}};
  for (const Case& c : cases) {
    for (uint64_t seed = 1; seed <= 3; ++seed) {
      auto maze = Maze::Generate(c.width, c.height, seed, c.density);
      ASSERT_TRUE(maze.ok()) << maze.status();
      const Maze& m = **maze;
      EXPECT_EQ(m.width(), c.width);
      EXPECT_EQ(m.height(), c.height);
      EXPECT_EQ(Reachable(m), m.free_cells().size())
          << c.width << "x" << c.height << " seed " << seed;
      const double density = static_cast<double>(WallCount(m)) /
                             static_cast<double>(m.cell_count());
      EXPECT_NEAR(density, c.density, 0.03)
          << c.width << "x" << c.height << " seed " << seed;
      ASSERT_EQ(m.starts().size(), 1u);
      EXPECT_EQ(m.starts()[0].cell, m.free_cells().front());
      EXPECT_EQ(m.starts()[0].heading, Heading::kEast);
      EXPECT_TRUE(m.initial_food().empty());
    }
  }
}

TEST(MazeGenerate, ZeroDensityIsOpen) {
  auto maze = Maze::Generate(7, 5, 1, 0.0);
  ASSERT_TRUE(maze.ok()) << maze.status();
  EXPECT_EQ(WallCount(**maze), 0);
  EXPECT_EQ((*maze)->starts()[0].cell, (Cell{0, 0}));
}

TEST(MazeGenerate, BadArguments) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (auto [w, h] : {std::pair{1, 10}, std::pair{10, 1}, std::pair{0, 0},
                      std::pair{-5, 10}}) {
    auto maze = Maze::Generate(w, h, 1);
    ASSERT_FALSE(maze.ok());
    EXPECT_EQ(maze.status().code(), absl::StatusCode::kInvalidArgument);
  }
  for (double d : {-0.01, 0.6, 1.0, nan}) {
    auto maze = Maze::Generate(10, 10, 1, d);
    ASSERT_FALSE(maze.ok()) << d;
    EXPECT_EQ(maze.status().code(), absl::StatusCode::kInvalidArgument) << d;
  }
  auto bad = Maze::Generate(1, 10, 1);
  EXPECT_EQ(std::string(bad.status().message()),
            "maze generator: width and height must be at least 2, got 1x10");
  MazeLimits limits;
  limits.max_side = 50;
  limits.max_cells = 1000;
  auto wide = Maze::Generate(51, 10, 1, 0.2, limits);
  EXPECT_EQ(wide.status().code(), absl::StatusCode::kResourceExhausted);
  auto many = Maze::Generate(40, 40, 1, 0.2, limits);
  EXPECT_EQ(many.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_TRUE(Maze::Generate(50, 20, 1, 0.2, limits).ok());
}

}  // namespace
}  // namespace umwelt::world
