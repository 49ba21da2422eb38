#include "client/world_view.h"

#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"
#include "wire/convert.h"

namespace umwelt::client {
namespace {

// The server enforces its own limits; a viewer takes any maze it is sent.
constexpr world::MazeLimits kViewerLimits{
    .max_side = std::numeric_limits<int32_t>::max() / 2,
    .max_cells = std::numeric_limits<int64_t>::max() / 4};

std::string CellText(world::Cell c) {
  return absl::StrCat("(", c.x, ",", c.y, ")");
}

const char* HeadingLetter(v1::Heading heading) {
  const auto h = wire::FromProto(heading);
  return h.ok() ? world::HeadingName(*h) : "?";
}

bool SameScore(const v1::AgentScore& a, const v1::AgentScore& b) {
  return a.food() == b.food() && a.bumps() == b.bumps() &&
         a.steps() == b.steps() && a.idles() == b.idles() &&
         a.reward() == b.reward();
}

// The maze of `keyframe`: `current` when its text is `current_text`, else
// the text parsed. INVALID_ARGUMENT when it does not parse or is not of the
// keyframe's size.
absl::StatusOr<std::shared_ptr<const world::Maze>> KeyframeMaze(
    const v1::Keyframe& keyframe, std::shared_ptr<const world::Maze> current,
    const std::string& current_text) {
  std::shared_ptr<const world::Maze> maze = std::move(current);
  if (maze == nullptr || keyframe.maze_text() != current_text) {
    auto parsed =
        world::Maze::Parse(keyframe.maze_text(), "keyframe", kViewerLimits);
    if (!parsed.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("keyframe of tick ", keyframe.tick(),
                       ": bad maze_text: ", parsed.status().message()));
    }
    maze = *std::move(parsed);
  }
  if (maze->width() != static_cast<int64_t>(keyframe.width()) ||
      maze->height() != static_cast<int64_t>(keyframe.height())) {
    return absl::InvalidArgumentError(absl::StrCat(
        "keyframe of tick ", keyframe.tick(), " says the maze is ",
        keyframe.width(), "x", keyframe.height(), " but its maze_text is ",
        maze->width(), "x", maze->height()));
  }
  return maze;
}

// The keyframe's food, one byte a cell of `maze` (1 = food), and how many
// cells hold some. INVALID_ARGUMENT for food on a wall or off the maze.
absl::Status KeyframeFood(const v1::Keyframe& keyframe, const world::Maze& maze,
                          std::vector<uint8_t>* food, int64_t* food_count) {
  food->assign(static_cast<size_t>(maze.cell_count()), 0);
  *food_count = 0;
  for (const v1::Position& p : keyframe.food()) {
    const world::Cell c = wire::FromProto(p);
    if (maze.IsWall(c)) {
      return absl::InvalidArgumentError(
          absl::StrCat("keyframe of tick ", keyframe.tick(), ": food at ",
                       CellText(c), ", which is a wall or outside the maze"));
    }
    uint8_t& f = (*food)[static_cast<size_t>(maze.Index(c))];
    *food_count += f == 0 ? 1 : 0;
    f = 1;
  }
  return absl::OkStatus();
}

// The keyframe's bodies, without events. INVALID_ARGUMENT for an active
// body on a wall or off the maze.
absl::StatusOr<std::vector<BodyView>> KeyframeBodies(
    const v1::Keyframe& keyframe, const world::Maze& maze) {
  std::vector<BodyView> bodies;
  for (const v1::BodyState& b : keyframe.bodies()) {
    BodyView& v = bodies.emplace_back();
    v.agent_id = b.agent_id();
    v.cell = wire::FromProto(b.position());
    v.heading = b.heading();
    v.score = b.score();
    v.active = b.active();
    v.spec = b.spec();
    if (v.active && maze.IsWall(v.cell)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "keyframe of tick ", keyframe.tick(), ": ", v.agent_id, " at ",
          CellText(v.cell), ", which is a wall or outside the maze"));
    }
  }
  return bodies;
}

// Keeps the first error of a tick that is applied all the same.
void Note(absl::Status* status, std::string what) {
  if (status->ok()) *status = absl::InvalidArgumentError(std::move(what));
}

}  // namespace

absl::Status WorldView::Reset(const v1::Keyframe& keyframe) {
  auto maze = KeyframeMaze(keyframe, maze_, maze_text_);
  if (!maze.ok()) return maze.status();
  std::vector<uint8_t> food;
  int64_t food_count = 0;
  if (absl::Status s = KeyframeFood(keyframe, **maze, &food, &food_count);
      !s.ok()) {
    return s;
  }
  auto bodies = KeyframeBodies(keyframe, **maze);
  if (!bodies.ok()) return bodies.status();
  // A keyframe of the state the last tick led to keeps that tick's events
  // (what each body just did).
  if (synced() && keyframe.tick() == tick_ &&
      keyframe.session_id() == session_id_) {
    for (BodyView& b : *bodies) {
      const int i = FindBody(b.agent_id);
      if (i < 0 || !bodies_[i].has_event || !b.active) continue;
      b.has_event = true;
      b.event = bodies_[i].event;
    }
  }
  session_id_ = keyframe.session_id();
  tick_ = keyframe.tick();
  status_ = keyframe.status();
  if (*maze != maze_) maze_text_ = keyframe.maze_text();
  maze_ = *std::move(maze);
  food_ = std::move(food);
  food_count_ = food_count;
  bodies_ = *std::move(bodies);
  return absl::OkStatus();
}

absl::Status WorldView::CheckFollows(const v1::Tick& tick) const {
  if (!synced()) {
    return absl::FailedPreconditionError(absl::StrCat(
        "tick ", tick.tick(), " arrived before any keyframe; ignored"));
  }
  if (!tick.session_id().empty() && !session_id_.empty() &&
      tick.session_id() != session_id_) {
    return absl::FailedPreconditionError(
        absl::StrCat("tick ", tick.tick(), " is of session ", tick.session_id(),
                     ", not ", session_id_, "; ignored"));
  }
  if (tick.tick() < tick_) {
    return absl::OutOfRangeError(
        absl::StrCat("tick ", tick.tick(), " arrived after tick ", tick_ - 1,
                     " (ticks must follow one another); ignored"));
  }
  return absl::OkStatus();
}

void WorldView::ApplyEvents(const v1::Tick& tick, absl::Status* status) {
  std::vector<bool> seen(bodies_.size(), false);
  for (const v1::AgentEvent& ev : tick.events()) {
    int i = FindBody(ev.agent_id());
    if (i < 0) {
      i = static_cast<int>(bodies_.size());
      BodyView& added = bodies_.emplace_back();
      added.agent_id = ev.agent_id();
      added.score.set_agent_id(ev.agent_id());
      seen.push_back(false);
    }
    BodyView& b = bodies_[i];
    seen[i] = true;
    b.cell = wire::FromProto(ev.position());
    b.heading = ev.heading();
    b.active = true;
    b.has_event = true;
    b.event = ev;
    if (maze_->IsWall(b.cell)) {
      Note(status, absl::StrCat("tick ", tick.tick(), ": ", ev.agent_id(),
                                " at ", CellText(b.cell),
                                ", which is a wall or outside the maze"));
    }
  }
  for (size_t i = 0; i < bodies_.size(); ++i) {
    if (seen[i]) continue;
    bodies_[i].active = false;
    bodies_[i].has_event = false;
  }
}

void WorldView::ApplyFood(const v1::Tick& tick, absl::Status* status) {
  auto set_food = [&](const v1::Position& p, uint8_t value) {
    const world::Cell c = wire::FromProto(p);
    if (!maze_->InGrid(c)) {
      Note(status, absl::StrCat("tick ", tick.tick(), ": food ",
                                value ? "added" : "eaten", " at ", CellText(c),
                                ", outside the maze"));
      return;
    }
    uint8_t& f = food_[static_cast<size_t>(maze_->Index(c))];
    food_count_ += static_cast<int64_t>(value) - f;
    f = value;
  };
  for (const v1::Position& p : tick.food_eaten()) set_food(p, 0);
  for (const v1::Position& p : tick.food_added()) set_food(p, 1);
}

absl::Status WorldView::Apply(const v1::Tick& tick) {
  if (absl::Status s = CheckFollows(tick); !s.ok()) return s;
  absl::Status status;
  if (tick.tick() > tick_) {
    status = absl::DataLossError(absl::StrCat(
        "tick ", tick.tick(), " arrived when tick ", tick_,
        " was expected: ", tick.tick() - tick_,
        " tick(s) missing; food may be wrong until the next keyframe"));
  }
  ApplyEvents(tick, &status);
  ApplyFood(tick, &status);
  for (const v1::AgentScore& s : tick.scores()) {
    const int i = FindBody(s.agent_id());
    if (i >= 0) bodies_[i].score = s;
  }
  tick_ = tick.tick() + 1;
  status_ = tick.status();
  return status;
}

bool WorldView::HasFood(world::Cell c) const {
  return maze_ != nullptr && maze_->InGrid(c) &&
         food_[static_cast<size_t>(maze_->Index(c))] != 0;
}

std::vector<world::Cell> WorldView::Food() const {
  std::vector<world::Cell> out;
  out.reserve(static_cast<size_t>(food_count_));
  for (size_t i = 0; i < food_.size(); ++i) {
    if (food_[i] != 0) out.push_back(maze_->CellAt(static_cast<int64_t>(i)));
  }
  return out;
}

int WorldView::BodyAt(world::Cell c) const {
  for (size_t i = 0; i < bodies_.size(); ++i) {
    if (bodies_[i].active && bodies_[i].cell == c) return static_cast<int>(i);
  }
  return -1;
}

int WorldView::FindBody(const std::string& agent_id) const {
  for (size_t i = 0; i < bodies_.size(); ++i) {
    if (bodies_[i].agent_id == agent_id) return static_cast<int>(i);
  }
  return -1;
}

std::vector<std::string> WorldView::Differences(
    const v1::Keyframe& keyframe) const {
  std::vector<std::string> out;
  if (!synced()) {
    out.push_back("the view has no state yet");
    return out;
  }
  if (keyframe.tick() != tick_) {
    out.push_back(absl::StrCat("the keyframe is of tick ", keyframe.tick(),
                               ", the view of tick ", tick_));
  }
  if (keyframe.width() != static_cast<uint32_t>(width()) ||
      keyframe.height() != static_cast<uint32_t>(height())) {
    out.push_back(absl::StrCat("the keyframe's maze is ", keyframe.width(), "x",
                               keyframe.height(), ", the view's ", width(), "x",
                               height()));
    return out;
  }
  std::vector<uint8_t> food(food_.size(), 0);
  for (const v1::Position& p : keyframe.food()) {
    const world::Cell c = wire::FromProto(p);
    if (maze_->InGrid(c)) food[static_cast<size_t>(maze_->Index(c))] = 1;
  }
  int listed = 0;
  for (size_t i = 0; i < food.size(); ++i) {
    if (food[i] == food_[i]) continue;
    if (++listed > 5) continue;
    out.push_back(absl::StrCat("food at ",
                               CellText(maze_->CellAt(static_cast<int64_t>(i))),
                               food[i] ? ": in the keyframe, not in the view"
                                       : ": in the view, not in the keyframe"));
  }
  if (listed > 5) {
    out.push_back(absl::StrCat("… and ", listed - 5, " more food cells"));
  }
  for (const v1::BodyState& b : keyframe.bodies()) {
    const int i = FindBody(b.agent_id());
    if (i < 0) continue;
    const BodyView& v = bodies_[i];
    if (!b.active() || !v.active) continue;
    const world::Cell c = wire::FromProto(b.position());
    if (c != v.cell || b.heading() != v.heading) {
      out.push_back(absl::StrCat(b.agent_id(), ": the keyframe has ",
                                 CellText(c), " ", HeadingLetter(b.heading()),
                                 ", the view ", CellText(v.cell), " ",
                                 HeadingLetter(v.heading)));
    }
    if (!SameScore(b.score(), v.score)) {
      out.push_back(absl::StrCat(b.agent_id(), ": the keyframe's score is {",
                                 b.score().ShortDebugString(),
                                 "}, the view's {", v.score.ShortDebugString(),
                                 "}"));
    }
  }
  return out;
}

}  // namespace umwelt::client
