// What a watcher knows of a session's world, rebuilt from its tick stream:
// a Keyframe gives the full state S_t, and each Tick t moves it to S_{t+1}
// (bodies' cells and headings from the events, food eaten and added, the
// scores). The same messages come live from StreamTicks and from
// recordings, so `umwelt watch` and `umwelt replay` share this view.
//
//   WorldView view;
//   for (const auto& msg : stream) {
//     if (msg.has_keyframe()) status = view.Reset(msg.keyframe());
//     if (msg.has_tick()) status = view.Apply(msg.tick());
//   }
//   RenderFrame(view, {});
//
// A watcher has no world core: it does not check state hashes, but it does
// check that tick numbers follow one another. Not thread-safe; the owner
// serialises access.
#ifndef UMWELT_CLIENT_WORLD_VIEW_H_
#define UMWELT_CLIENT_WORLD_VIEW_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "umwelt/v1/world.pb.h"
#include "world/maze.h"

namespace umwelt::client {

// One body, in join order.
struct BodyView {
  std::string agent_id;
  world::Cell cell;
  v1::Heading heading = v1::HEADING_EAST;
  v1::AgentScore score;
  // False once the agent has left (its body is not in the maze).
  bool active = true;
  // Known from keyframes; empty for a body first seen in a Tick (an agent
  // that joined after the last keyframe).
  v1::BodySpec spec;
  // The body's event in the last tick applied. has_event is false before
  // the first tick and after a keyframe of another tick than the one the
  // last tick led to.
  bool has_event = false;
  v1::AgentEvent event;
};

class WorldView {
 public:
  // Replaces the view with the keyframe's state. INVALID_ARGUMENT (and the
  // view unchanged) when the maze text does not parse, its size is not the
  // keyframe's width and height, or food or an active body lies outside
  // the grid or on a wall.
  absl::Status Reset(const v1::Keyframe& keyframe);

  // Applies tick t. Errors:
  //  - FAILED_PRECONDITION, nothing applied: no keyframe yet, or the tick
  //    belongs to another session;
  //  - OUT_OF_RANGE, nothing applied: t is older than the view's tick (a
  //    repeat);
  //  - DATA_LOSS, applied anyway: t is newer than the view's tick (ticks
  //    are missing), so food may be wrong until the next keyframe, while
  //    cells, headings and scores are exact (they are absolute);
  //  - INVALID_ARGUMENT, applied except for the offending cells: an event
  //    or food cell outside the grid.
  // A body without an event in the tick is taken to have left (the server
  // sends one event per agent in the session); an event for an unknown
  // agent adds its body (it joined since the keyframe).
  absl::Status Apply(const v1::Tick& tick);

  // Whether a keyframe has been applied.
  bool synced() const { return maze_ != nullptr; }
  const std::string& session_id() const { return session_id_; }
  // The number of ticks resolved in the state shown (S_tick).
  uint64_t tick() const { return tick_; }
  v1::EpisodeStatus status() const { return status_; }

  // Require synced().
  const world::Maze& maze() const { return *maze_; }
  int32_t width() const { return maze_ ? maze_->width() : 0; }
  int32_t height() const { return maze_ ? maze_->height() : 0; }
  bool IsWall(world::Cell c) const { return maze_ ? maze_->IsWall(c) : true; }
  bool HasFood(world::Cell c) const;
  int64_t food_count() const { return food_count_; }
  // Food cells, row-major.
  std::vector<world::Cell> Food() const;

  const std::vector<BodyView>& bodies() const { return bodies_; }
  // The index in bodies() of the active body on `c`, or -1.
  int BodyAt(world::Cell c) const;

  // Where this view (built from ticks) disagrees with `keyframe`, which
  // should describe the same state: a different tick, food, or cell,
  // heading, score or activity of a body both know. Bodies only one side
  // knows are not differences (joins are not streamed until the next
  // tick). Empty when they agree.
  std::vector<std::string> Differences(const v1::Keyframe& keyframe) const;

 private:
  int FindBody(const std::string& agent_id) const;
  // The errors of Apply for a tick it ignores.
  absl::Status CheckFollows(const v1::Tick& tick) const;
  // The steps of Apply: the bodies by the tick's events, then the food. The
  // first event or cell outside the grid goes to `status` if it is OK.
  void ApplyEvents(const v1::Tick& tick, absl::Status* status);
  void ApplyFood(const v1::Tick& tick, absl::Status* status);

  std::string session_id_;
  uint64_t tick_ = 0;
  v1::EpisodeStatus status_ = v1::EPISODE_STATUS_UNSPECIFIED;
  std::string maze_text_;
  std::shared_ptr<const world::Maze> maze_;
  std::vector<uint8_t> food_;  // row-major, 1 = food
  int64_t food_count_ = 0;
  std::vector<BodyView> bodies_;
};

}  // namespace umwelt::client

#endif  // UMWELT_CLIENT_WORLD_VIEW_H_
