#include "wire/convert.h"

#include <algorithm>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"

namespace umwelt::wire {

v1::Heading ToProto(world::Heading h) {
  switch (h) {
    case world::Heading::kNorth:
      return v1::HEADING_NORTH;
    case world::Heading::kEast:
      return v1::HEADING_EAST;
    case world::Heading::kSouth:
      return v1::HEADING_SOUTH;
    case world::Heading::kWest:
      return v1::HEADING_WEST;
  }
  return v1::HEADING_UNSPECIFIED;
}

absl::StatusOr<world::Heading> FromProto(v1::Heading h) {
  switch (h) {
    case v1::HEADING_NORTH:
      return world::Heading::kNorth;
    case v1::HEADING_EAST:
      return world::Heading::kEast;
    case v1::HEADING_SOUTH:
      return world::Heading::kSouth;
    case v1::HEADING_WEST:
      return world::Heading::kWest;
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("heading ", static_cast<int>(h),
                       " is not one of NORTH, EAST, SOUTH, WEST"));
  }
}

v1::ExperimentType ToProto(world::Experiment e) {
  switch (e) {
    case world::Experiment::kStep:
      return v1::EXPERIMENT_TYPE_STEP;
    case world::Experiment::kTurnLeft:
      return v1::EXPERIMENT_TYPE_TURN_LEFT;
    case world::Experiment::kTurnRight:
      return v1::EXPERIMENT_TYPE_TURN_RIGHT;
  }
  return v1::EXPERIMENT_TYPE_UNSPECIFIED;
}

absl::StatusOr<world::Experiment> FromProto(v1::ExperimentType e) {
  switch (e) {
    case v1::EXPERIMENT_TYPE_STEP:
      return world::Experiment::kStep;
    case v1::EXPERIMENT_TYPE_TURN_LEFT:
      return world::Experiment::kTurnLeft;
    case v1::EXPERIMENT_TYPE_TURN_RIGHT:
      return world::Experiment::kTurnRight;
    case v1::EXPERIMENT_TYPE_UNSPECIFIED:
      return absl::InvalidArgumentError(
          "experiment is EXPERIMENT_TYPE_UNSPECIFIED; send STEP, TURN_LEFT "
          "or TURN_RIGHT");
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("experiment type ", static_cast<int>(e),
                       " is unknown; send STEP, TURN_LEFT or TURN_RIGHT"));
  }
}

v1::Position ToProto(world::Cell c) {
  v1::Position p;
  p.set_x(c.x);
  p.set_y(c.y);
  return p;
}

world::Cell FromProto(const v1::Position& p) { return {p.x(), p.y()}; }

v1::CellKind ToProto(world::CellKind k) {
  switch (k) {
    case world::CellKind::kFree:
      return v1::CELL_KIND_FREE;
    case world::CellKind::kWall:
      return v1::CELL_KIND_WALL;
    case world::CellKind::kFood:
      return v1::CELL_KIND_FOOD;
    case world::CellKind::kBody:
      return v1::CELL_KIND_BODY;
  }
  return v1::CELL_KIND_UNSPECIFIED;
}

world::CellKind FromProto(v1::CellKind k) {
  switch (k) {
    case v1::CELL_KIND_WALL:
      return world::CellKind::kWall;
    case v1::CELL_KIND_FOOD:
      return world::CellKind::kFood;
    case v1::CELL_KIND_BODY:
      return world::CellKind::kBody;
    default:
      return world::CellKind::kFree;
  }
}

namespace {

// The percept's cells as a box of kind bytes (see PackedCells).
void Pack(const world::Percept& p, v1::PackedCells* out) {
  int32_t min_x = p.cell.x, max_x = p.cell.x, min_y = p.cell.y,
          max_y = p.cell.y;
  for (const auto& c : p.cells) {
    min_x = std::min(min_x, c.cell.x);
    max_x = std::max(max_x, c.cell.x);
    min_y = std::min(min_y, c.cell.y);
    max_y = std::max(max_y, c.cell.y);
  }
  const int64_t width = int64_t{max_x} - min_x + 1;
  const int64_t height = int64_t{max_y} - min_y + 1;
  out->set_min_x(min_x);
  out->set_min_y(min_y);
  out->set_width(static_cast<uint32_t>(width));
  out->set_height(static_cast<uint32_t>(height));
  std::string* kinds = out->mutable_kinds();
  kinds->assign(static_cast<size_t>(width * height), '\0');
  for (const auto& c : p.cells) {
    (*kinds)[static_cast<size_t>((int64_t{c.cell.y} - min_y) * width +
                                 (int64_t{c.cell.x} - min_x))] =
        static_cast<char>(ToProto(c.kind));
  }
}

absl::Status Unpack(const v1::PackedCells& packed, world::Percept* out) {
  const uint64_t cells = uint64_t{packed.width()} * packed.height();
  if (cells > (uint64_t{1} << 26) || packed.kinds().size() != cells) {
    return absl::InvalidArgumentError(
        absl::StrCat("percept.packed: kinds holds ", packed.kinds().size(),
                     " bytes for a box of ", packed.width(), " x ",
                     packed.height(), " cells"));
  }
  out->cells.clear();
  size_t i = 0;
  for (uint32_t y = 0; y < packed.height(); ++y) {
    for (uint32_t x = 0; x < packed.width(); ++x, ++i) {
      const auto kind = static_cast<unsigned char>(packed.kinds()[i]);
      if (kind == v1::CELL_KIND_UNSPECIFIED) continue;
      if (!v1::CellKind_IsValid(kind)) {
        return absl::InvalidArgumentError(absl::StrCat(
            "percept.packed: byte ", i, " is ", kind, ", not a cell kind"));
      }
      out->cells.push_back(
          {world::Cell{static_cast<int32_t>(packed.min_x() + int64_t{x}),
                       static_cast<int32_t>(packed.min_y() + int64_t{y})},
           FromProto(static_cast<v1::CellKind>(kind))});
    }
  }
  return absl::OkStatus();
}

}  // namespace

void ToProto(const world::Percept& p, v1::Percept* out, bool packed) {
  // Every field is overwritten rather than cleared first: clearing would
  // free each cell's position, and a session refills one percept per agent
  // per tick.
  out->set_scope(p.scope);
  out->mutable_position()->set_x(p.cell.x);
  out->mutable_position()->set_y(p.cell.y);
  out->set_heading(ToProto(p.heading));
  auto* cells = out->mutable_cells();
  if (packed) {
    cells->Clear();
    Pack(p, out->mutable_packed());
    return;
  }
  out->clear_packed();
  const int n = static_cast<int>(p.cells.size());
  while (cells->size() > n) cells->RemoveLast();
  cells->Reserve(n);
  for (int i = 0; i < n; ++i) {
    v1::PerceivedCell* pc =
        i < cells->size() ? cells->Mutable(i) : cells->Add();
    const world::PerceivedCell& c = p.cells[static_cast<size_t>(i)];
    pc->mutable_position()->set_x(c.cell.x);
    pc->mutable_position()->set_y(c.cell.y);
    pc->set_kind(ToProto(c.kind));
  }
}

absl::StatusOr<world::Percept> FromProto(const v1::Percept& p) {
  world::Percept out;
  out.scope = p.scope();
  out.cell = FromProto(p.position());
  out.heading = FromProto(p.heading()).value_or(world::Heading::kEast);
  if (p.has_packed()) {
    if (absl::Status s = Unpack(p.packed(), &out); !s.ok()) return s;
    return out;
  }
  out.cells.reserve(p.cells_size());
  for (const auto& c : p.cells()) {
    out.cells.push_back({FromProto(c.position()), FromProto(c.kind())});
  }
  return out;
}

void ToProto(const world::Score& s, v1::AgentScore* out) {
  out->set_food(s.food);
  out->set_bumps(s.bumps);
  out->set_steps(s.steps);
  out->set_idles(s.idles);
  out->set_reward(s.reward);
}

std::string EpisodeStatusName(v1::EpisodeStatus status) {
  absl::string_view name = v1::EpisodeStatus_Name(status);
  if (!absl::ConsumePrefix(&name, "EPISODE_STATUS_")) {
    return absl::StrCat("status ", static_cast<int>(status));
  }
  return std::string(name);
}

}  // namespace umwelt::wire
