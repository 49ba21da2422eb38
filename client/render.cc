#include "client/render.h"

#include <algorithm>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "wire/body_kind.h"
#include "wire/convert.h"

namespace umwelt::client {
namespace {

std::string CellText(world::Cell c) {
  return absl::StrCat("(", c.x, ",", c.y, ")");
}

// The first index of a window of `size` cells out of `total` that keeps
// `focus` near its middle.
int32_t WindowStart(int32_t total, int32_t size, int32_t focus) {
  if (size <= 0 || size >= total) return 0;
  return std::clamp(focus - size / 2, 0, total - size);
}

std::string EventText(const v1::AgentEvent& ev) {
  if (ev.idle()) return "idle";
  return absl::StrCat(ExperimentName(ev.experiment()),
                      ev.success() ? " ok" : " fail");
}

std::string ScoreText(const v1::AgentScore& s, const char* sep,
                      const char* eq) {
  return absl::StrCat("food", eq, s.food(), sep, "bumps", eq, s.bumps(), sep,
                      "steps", eq, s.steps(), sep, "idles", eq, s.idles());
}

const char* HeadingWord(v1::Heading heading) {
  switch (heading) {
    case v1::HEADING_NORTH:
      return "north";
    case v1::HEADING_EAST:
      return "east";
    case v1::HEADING_SOUTH:
      return "south";
    case v1::HEADING_WEST:
      return "west";
    default:
      return "?";
  }
}

}  // namespace

const char* HeadingLetter(v1::Heading heading) {
  const auto h = wire::FromProto(heading);
  return h.ok() ? world::HeadingName(*h) : "?";
}

char BodySymbol(size_t index, v1::Heading heading) {
  if (index == 0) {
    switch (heading) {
      case v1::HEADING_NORTH:
        return '^';
      case v1::HEADING_EAST:
        return '>';
      case v1::HEADING_SOUTH:
        return 'v';
      case v1::HEADING_WEST:
        return '<';
      default:
        return '?';
    }
  }
  constexpr char kDigits[] = "0123456789abcdefghijklmnopqrstuvwxyz";
  const size_t n = index + 1;
  return n < 36 ? kDigits[n] : '@';
}

std::string ExperimentName(v1::ExperimentType experiment) {
  switch (experiment) {
    case v1::EXPERIMENT_TYPE_STEP:
      return "step";
    case v1::EXPERIMENT_TYPE_TURN_LEFT:
      return "turn_left";
    case v1::EXPERIMENT_TYPE_TURN_RIGHT:
      return "turn_right";
    case v1::EXPERIMENT_TYPE_UNSPECIFIED:
      return "none";
    default:
      return absl::StrCat("experiment ", static_cast<int>(experiment));
  }
}

namespace {

// The part of the maze a frame draws: `cols` x `rows` cells from (x0, y0).
struct FrameWindow {
  int32_t x0 = 0;
  int32_t y0 = 0;
  int32_t cols = 0;
  int32_t rows = 0;
};

// The whole maze, or a part centred on the first active body.
FrameWindow WindowOf(const WorldView& view, const RenderOptions& options) {
  world::Cell focus{0, 0};
  for (const BodyView& b : view.bodies()) {
    if (b.active) {
      focus = b.cell;
      break;
    }
  }
  FrameWindow w;
  w.cols = options.max_columns > 0 ? std::min(view.width(), options.max_columns)
                                   : view.width();
  w.rows = options.max_rows > 0 ? std::min(view.height(), options.max_rows)
                                : view.height();
  w.x0 = WindowStart(view.width(), w.cols, focus.x);
  w.y0 = WindowStart(view.height(), w.rows, focus.y);
  return w;
}

// "session s-1  tick 3/10  RUNNING  food 4", and the window when it is not
// the whole maze.
void AppendStatusLine(const WorldView& view, const RenderOptions& options,
                      const FrameWindow& w, std::string* out) {
  absl::StrAppend(out, "session ", view.session_id(), "  tick ", view.tick());
  if (options.tick_limit) absl::StrAppend(out, "/", *options.tick_limit);
  absl::StrAppend(out, "  ", wire::EpisodeStatusName(view.status()), "  food ",
                  view.food_count());
  if (w.cols < view.width() || w.rows < view.height()) {
    absl::StrAppend(out, "  (columns ", w.x0, "-", w.x0 + w.cols - 1, " of ",
                    view.width(), ", rows ", w.y0, "-", w.y0 + w.rows - 1,
                    " of ", view.height(), ")");
  }
  out->push_back('\n');
}

// The window's cells inside a border of '#'.
void AppendMaze(const WorldView& view, const FrameWindow& w, std::string* out) {
  const auto& bodies = view.bodies();
  const std::string border(static_cast<size_t>(w.cols) + 2, '#');
  absl::StrAppend(out, border, "\n");
  // Bodies by cell, so that a row costs its width, not width x bodies.
  std::vector<int> body_at(static_cast<size_t>(w.cols) * w.rows, -1);
  for (size_t i = 0; i < bodies.size(); ++i) {
    const BodyView& b = bodies[i];
    if (!b.active) continue;
    const int32_t x = b.cell.x - w.x0;
    const int32_t y = b.cell.y - w.y0;
    if (x < 0 || y < 0 || x >= w.cols || y >= w.rows) continue;
    int& slot = body_at[static_cast<size_t>(y) * w.cols + x];
    if (slot < 0) slot = static_cast<int>(i);
  }
  for (int32_t y = 0; y < w.rows; ++y) {
    out->push_back('#');
    for (int32_t x = 0; x < w.cols; ++x) {
      const world::Cell c{w.x0 + x, w.y0 + y};
      const int body = body_at[static_cast<size_t>(y) * w.cols + x];
      if (body >= 0) {
        out->push_back(
            BodySymbol(static_cast<size_t>(body), bodies[body].heading));
      } else if (view.IsWall(c)) {
        out->push_back('#');
      } else if (view.HasFood(c)) {
        out->push_back('*');
      } else {
        out->push_back('.');
      }
    }
    absl::StrAppend(out, "#\n");
  }
  absl::StrAppend(out, border, "\n");
}

// A line per body: where it is, its score and its last event.
void AppendBodyLines(const std::vector<BodyView>& bodies, std::string* out) {
  for (size_t i = 0; i < bodies.size(); ++i) {
    const BodyView& b = bodies[i];
    if (!b.active) {
      absl::StrAppend(out, "- ", b.agent_id, "  left  ",
                      ScoreText(b.score, "  ", " "), "\n");
      continue;
    }
    absl::StrAppend(out, std::string(1, BodySymbol(i, b.heading)), " ",
                    b.agent_id, "  ", CellText(b.cell), " ",
                    HeadingLetter(b.heading), "  ",
                    ScoreText(b.score, "  ", " "));
    if (wire::ReceivesReward(b.spec) || (b.has_event && b.event.has_reward())) {
      absl::StrAppend(out, "  reward ", b.score.reward());
    }
    if (b.has_event) {
      absl::StrAppend(out, "  ", EventText(b.event));
      if (b.event.idle()) absl::StrAppend(out, " (lagging)");
      if (b.event.ate_food()) absl::StrAppend(out, " ate");
    }
    out->push_back('\n');
  }
}

void AppendLegend(const std::vector<BodyView>& bodies, std::string* out) {
  absl::StrAppend(
      out, "# wall  . free  * food  ^ > v < ",
      bodies.empty() ? std::string("the first agent") : bodies[0].agent_id,
      " facing N E S W");
  if (bodies.size() > 1) absl::StrAppend(out, "  2-9 a-z agents 2-35");
  out->push_back('\n');
}

}  // namespace

std::string RenderFrame(const WorldView& view, const RenderOptions& options) {
  if (!view.synced()) return "waiting for the first keyframe\n";
  const FrameWindow window = WindowOf(view, options);
  std::string out;
  AppendStatusLine(view, options, window, &out);
  AppendMaze(view, window, &out);
  AppendBodyLines(view.bodies(), &out);
  if (options.legend) AppendLegend(view.bodies(), &out);
  return out;
}

std::string DrawMaze(const v1::Keyframe& keyframe) {
  std::vector<std::string> rows;
  for (absl::string_view line : absl::StrSplit(keyframe.maze_text(), '\n')) {
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty() || line.front() == ';') continue;
    std::string row;
    for (char c : line) row.push_back(c == '#' ? '#' : '.');
    rows.push_back(std::move(row));
  }
  auto at = [&rows](const v1::Position& p) -> char* {
    if (p.y() < 0 || p.y() >= static_cast<int>(rows.size())) return nullptr;
    std::string& row = rows[static_cast<size_t>(p.y())];
    if (p.x() < 0 || p.x() >= static_cast<int>(row.size())) return nullptr;
    return &row[static_cast<size_t>(p.x())];
  };
  for (const auto& food : keyframe.food()) {
    if (char* c = at(food)) *c = '*';
  }
  int active = 0;
  for (const auto& body : keyframe.bodies()) {
    if (!body.active()) continue;
    ++active;
    if (char* c = at(body.position())) *c = BodySymbol(0, body.heading());
  }
  std::string out;
  for (const auto& row : rows) absl::StrAppend(&out, row, "\n");
  absl::StrAppend(&out, "# wall  . free  * food (", keyframe.food_size(),
                  keyframe.food_size() == 1 ? " unit" : " units", ")  ^ > v < ",
                  active == 1 ? "the agent" : "agents", ", by heading\n");
  if (keyframe.bodies_size() > 1) {
    for (const auto& body : keyframe.bodies()) {
      absl::StrAppend(&out, "  ", body.agent_id(), " at (", body.position().x(),
                      ",", body.position().y(), ") facing ",
                      HeadingWord(body.heading()),
                      body.active() ? "" : " (left)", "\n");
    }
  }
  return out;
}

std::string FormatTickLine(const v1::Tick& tick) {
  std::string out = absl::StrCat("tick ", tick.tick());
  for (int i = 0; i < tick.events_size(); ++i) {
    const v1::AgentEvent& ev = tick.events(i);
    const world::Cell c{ev.position().x(), ev.position().y()};
    absl::StrAppend(&out, i == 0 ? " " : " | ", ev.agent_id(), " ",
                    EventText(ev), " ", CellText(c), " ",
                    HeadingLetter(ev.heading()));
    // Scores are in join order, like the events; match them by id anyway.
    const v1::AgentScore* score = nullptr;
    if (i < tick.scores_size() && tick.scores(i).agent_id() == ev.agent_id()) {
      score = &tick.scores(i);
    } else {
      for (const auto& s : tick.scores()) {
        if (s.agent_id() == ev.agent_id()) score = &s;
      }
    }
    if (score != nullptr) {
      absl::StrAppend(&out, " ", ScoreText(*score, " ", "="));
      if (ev.has_reward()) absl::StrAppend(&out, " reward=", score->reward());
    }
    if (ev.ate_food()) absl::StrAppend(&out, " ate");
  }
  if (tick.food_added_size() > 0) {
    absl::StrAppend(&out, " food_added=", tick.food_added_size());
  }
  if (tick.status() != v1::EPISODE_STATUS_RUNNING) {
    absl::StrAppend(&out, " ", wire::EpisodeStatusName(tick.status()));
  }
  return out;
}

std::string FormatKeyframeLine(const v1::Keyframe& keyframe) {
  int active = 0;
  for (const auto& b : keyframe.bodies()) active += b.active() ? 1 : 0;
  std::string out = absl::StrCat(
      "keyframe ", keyframe.tick(), " ",
      wire::EpisodeStatusName(keyframe.status()), " ", keyframe.width(), "x",
      keyframe.height(), " food=", keyframe.food_size(), " agents=", active);
  if (active != keyframe.bodies_size()) {
    absl::StrAppend(&out, " left=", keyframe.bodies_size() - active);
  }
  return out;
}

}  // namespace umwelt::client
