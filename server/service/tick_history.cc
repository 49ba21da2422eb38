#include "server/service/tick_history.h"

#include <algorithm>
#include <cstring>
#include <utility>

#include "world/check.h"
#include "world/state_hash.h"

namespace umwelt::service {
namespace {

// An entry: a Header, then `agents` PackedOutcomes, the food cells eaten
// and added, when scores_held `agents` Scores, when rng_held the RNG's
// state, and when annotated the annotations: a uint64_t count of the bytes
// that follow it, then for each agent whose outcome is kAnnotated, in
// order, a uint64_t length and that many bytes of its serialized
// annotation, padded to a multiple of 8. Every part is a multiple of 8
// bytes, and is read and written with memcpy. A tick without annotations
// costs nothing for them.
struct Header {
  uint32_t agents;
  uint32_t food_eaten;
  uint32_t food_added;
  uint8_t status;
  uint8_t ended;
  uint8_t scores_held;
  uint8_t rng_held;
};
// The spare bits of Header::ended.
enum : uint8_t { kEnded = 1, kAnnotatedEntry = 2 };
struct PackedOutcome {
  double reward;
  int32_t x, y;
  uint32_t order;
  uint8_t flags;
  uint8_t experiment;
  uint8_t heading;
};
static_assert(sizeof(Header) % 8 == 0 && sizeof(PackedOutcome) % 8 == 0 &&
              sizeof(world::Cell) % 8 == 0 && sizeof(world::Score) % 8 == 0);
static_assert(sizeof(Header) == 16 && sizeof(PackedOutcome) == 24);
static_assert(sizeof(world::Rng::State) % 8 == 0);

enum : uint8_t {
  kIdle = 1,
  kSuccess = 2,
  kAteFood = 4,
  kActive = 8,
  kAnnotated = 16
};

// A block holds this many bytes, or four entries when they are larger
// (many agents): small enough that the partly used blocks at both ends of
// the ring add little to a small session's memory.
constexpr size_t kBlockBytes = size_t{16} << 10;

// Where the food cells of an entry begin, after its outcomes.
size_t FoodOffset(const Header& h) {
  return sizeof(Header) + h.agents * sizeof(PackedOutcome);
}
// Where its held scores begin, after the food cells.
size_t ScoresOffset(const Header& h) {
  return FoodOffset(h) +
         (size_t{h.food_eaten} + h.food_added) * sizeof(world::Cell);
}
size_t RngOffset(const Header& h) {
  return ScoresOffset(h) +
         (h.scores_held ? h.agents * sizeof(world::Score) : 0);
}
size_t AnnotationsOffset(const Header& h) {
  return RngOffset(h) + (h.rng_held ? sizeof(world::Rng::State) : 0);
}
constexpr size_t Padded(size_t bytes) { return (bytes + 7) / 8 * 8; }

template <typename T>
std::byte* Put(std::byte* p, const T& v) {
  std::memcpy(p, &v, sizeof(T));
  return p + sizeof(T);
}
template <typename T>
const std::byte* Get(const std::byte* p, T* v) {
  std::memcpy(v, p, sizeof(T));
  return p + sizeof(T);
}

// The size of the entry at `entry`, whose header is `h`.
size_t EntryBytes(const std::byte* entry, const Header& h) {
  const size_t annotations = AnnotationsOffset(h);
  if (!(h.ended & kAnnotatedEntry)) return annotations;
  uint64_t section = 0;
  Get(entry + annotations, &section);
  return annotations + sizeof(uint64_t) + section;
}

bool Annotated(const ResolvedTick& record, size_t i) {
  return i < record.annotations.size() && !record.annotations[i].empty();
}

// The bytes the annotations of `record`'s first `agents` agents take in its
// entry (0: none).
size_t AnnotationBytes(const ResolvedTick& record, size_t agents) {
  size_t bytes = 0;
  for (size_t i = 0; i < agents; ++i) {
    if (Annotated(record, i)) {
      bytes += sizeof(uint64_t) + Padded(record.annotations[i].size());
    }
  }
  return bytes == 0 ? 0 : sizeof(uint64_t) + bytes;
}

// Writes those annotations, `bytes` of them (AnnotationBytes), at `p`.
void PutAnnotations(const ResolvedTick& record, size_t agents, size_t bytes,
                    std::byte* p) {
  p = Put(p, uint64_t{bytes - sizeof(uint64_t)});
  for (size_t i = 0; i < agents; ++i) {
    if (!Annotated(record, i)) continue;
    const std::string& a = record.annotations[i];
    p = Put(p, uint64_t{a.size()});
    std::memcpy(p, a.data(), a.size());
    std::memset(p + a.size(), 0, Padded(a.size()) - a.size());
    p += Padded(a.size());
  }
}

// Reads the annotations of `entry`, whose header is `h`, into `out`.
void ReadAnnotations(const std::byte* entry, const Header& h,
                     ResolvedTick* out) {
  out->annotations.clear();
  if (!(h.ended & kAnnotatedEntry)) return;
  out->annotations.resize(h.agents);
  const std::byte* p = entry + AnnotationsOffset(h) + sizeof(uint64_t);
  for (uint32_t i = 0; i < h.agents; ++i) {
    PackedOutcome packed;
    Get(entry + sizeof(Header) + i * sizeof(PackedOutcome), &packed);
    if (!(packed.flags & kAnnotated)) continue;
    uint64_t size = 0;
    p = Get(p, &size);
    out->annotations[i].assign(reinterpret_cast<const char*>(p), size);
    p += Padded(size);
  }
}

world::Outcome Unpack(const PackedOutcome& packed) {
  world::Outcome o;
  o.idle = packed.flags & kIdle;
  o.success = packed.flags & kSuccess;
  o.ate_food = packed.flags & kAteFood;
  o.experiment = static_cast<world::Experiment>(packed.experiment);
  o.heading = static_cast<world::Heading>(packed.heading);
  o.reward = packed.reward;
  o.cell = {packed.x, packed.y};
  o.order = packed.order;
  return o;
}

}  // namespace

void TickHistory::Push(const ResolvedTick& record, const AfterTick& after) {
  if (capacity_ == 0) return;
  const world::TickReport& report = record.report;
  const auto& outcomes = report.outcomes;
  const size_t n = outcomes.size();
  UMWELT_DCHECK(record.scores.size() == n && record.active.size() == n);
  if (size_ > 0 && report.tick != first_tick_ + size_) {
    blocks_.clear();  // not the next tick: start over
    size_ = 0;
  }
  // Whether the world's rule gives this tick's scores from the last ones.
  bool carried = size_ > 0 && newest_.size() == n &&
                 record.scores.size() == n && record.active.size() == n;
  for (size_t i = 0; carried && i < n; ++i) {
    world::Score s = newest_[i];
    if (record.active[i]) s.Add(outcomes[i]);
    carried = s == record.scores[i];
  }
  const bool scores_held = size_ > 0 && !carried;
  const bool rng_held = size_ > 0 && after.rng != newest_rng_;
  Header h{};
  h.agents = static_cast<uint32_t>(n);
  h.food_eaten = static_cast<uint32_t>(report.food_eaten.size());
  h.food_added = static_cast<uint32_t>(report.food_added.size());
  h.status = static_cast<uint8_t>(record.status);
  const size_t annotation_bytes = AnnotationBytes(record, n);
  h.ended = (report.ended ? kEnded : 0) |
            (annotation_bytes > 0 ? kAnnotatedEntry : 0);
  h.scores_held = scores_held;
  h.rng_held = rng_held;
  std::byte* p = Put(Append(AnnotationsOffset(h) + annotation_bytes), h);
  for (size_t i = 0; i < n; ++i) {
    const world::Outcome& o = outcomes[i];
    PackedOutcome packed{};
    packed.reward = o.reward;
    packed.x = o.cell.x;
    packed.y = o.cell.y;
    packed.order = o.order;
    packed.flags =
        (o.idle ? kIdle : 0) | (o.success ? kSuccess : 0) |
        (o.ate_food ? kAteFood : 0) |
        (i < record.active.size() && record.active[i] ? kActive : 0) |
        (Annotated(record, i) ? kAnnotated : 0);
    packed.experiment = static_cast<uint8_t>(o.experiment);
    packed.heading = static_cast<uint8_t>(o.heading);
    p = Put(p, packed);
  }
  for (const world::Cell& c : report.food_eaten) p = Put(p, c);
  for (const world::Cell& c : report.food_added) p = Put(p, c);
  if (scores_held) {  // as many as EntryBytes counts
    for (size_t i = 0; i < n; ++i) {
      p = Put(p, i < record.scores.size() ? record.scores[i] : world::Score{});
    }
  }
  if (rng_held) p = Put(p, after.rng);
  if (annotation_bytes > 0) PutAnnotations(record, n, annotation_bytes, p);
  newest_.assign(record.scores.begin(), record.scores.end());
  newest_rng_ = after.rng;
  if (size_ == 0) Start(report.tick, after);
  if (++size_ > capacity_) PopOldest();
}

void TickHistory::Start(uint64_t tick, const AfterTick& after) {
  first_tick_ = tick;
  base_ = newest_;
  maze_fingerprint_ = after.maze_fingerprint;
  width_ = std::max(after.width, 0);
  cells_ = int64_t{width_} * std::max(after.height, 0);
  base_rest_.food.assign(static_cast<size_t>(cells_ + 63) / 64, 0);
  base_rest_.food_count = 0;
  for (const world::Cell& c : after.food()) SetFood(c, true, base_rest_);
  base_rest_.rng = after.rng;
}

void TickHistory::SetFood(const world::Cell& c, bool food, Rest& rest) const {
  if (c.x < 0 || c.x >= width_ || c.y < 0) return;
  const int64_t i = int64_t{c.y} * width_ + c.x;
  if (i >= cells_) return;
  uint64_t& word = rest.food[static_cast<size_t>(i / 64)];
  const uint64_t bit = uint64_t{1} << (i % 64);
  if (((word & bit) != 0) == food) return;
  word ^= bit;
  if (food) {
    ++rest.food_count;
  } else {
    --rest.food_count;
  }
}

std::byte* TickHistory::Append(size_t bytes) {
  if (blocks_.empty() || blocks_.back().size - blocks_.back().end < bytes) {
    Block block;
    if (spare_.data && spare_.size >= bytes) {
      block = std::move(spare_);
      spare_ = Block{};
    } else {
      block.size = std::max(kBlockBytes, 4 * bytes);
      // Not value-initialized: a page is touched only once written.
      block.data.reset(new std::byte[block.size]);
    }
    block.begin = block.end = 0;
    blocks_.push_back(std::move(block));
  }
  Block& b = blocks_.back();
  std::byte* p = b.data.get() + b.end;
  b.end += bytes;
  // The next entry goes here, a tick from now: fetching its line now keeps
  // that cache miss off the next tick's path.
  if (b.end < b.size) __builtin_prefetch(b.data.get() + b.end, 1);
  return p;
}

void TickHistory::PopOldest() {
  Block& front = blocks_.front();
  Header h;
  Get(front.data.get() + front.begin, &h);
  front.begin += EntryBytes(front.data.get() + front.begin, h);
  if (front.begin == front.end) {
    if (!spare_.data || front.size > spare_.size) spare_ = std::move(front);
    blocks_.pop_front();
  }
  --size_;
  ++first_tick_;
  if (size_ == 0) return;
  const Block& next = blocks_.front();
  Carry(next.data.get() + next.begin, base_, base_rest_);
}

void TickHistory::Carry(const std::byte* entry, Scores& scores,
                        Rest& rest) const {
  Header h;
  Get(entry, &h);
  if (h.scores_held) {
    const std::byte* p = entry + ScoresOffset(h);
    scores.resize(h.agents);
    for (world::Score& s : scores) p = Get(p, &s);
  } else {
    for (uint32_t i = 0; i < h.agents; ++i) {
      PackedOutcome packed;
      Get(entry + sizeof(Header) + i * sizeof(PackedOutcome), &packed);
      if (packed.flags & kActive) scores[i].Add(Unpack(packed));
    }
  }
  // Food is eaten as the bodies move, and placed after.
  const std::byte* p = entry + FoodOffset(h);
  for (uint32_t k = 0; k < h.food_eaten + h.food_added; ++k) {
    world::Cell c;
    p = Get(p, &c);
    SetFood(c, k >= h.food_eaten, rest);
  }
  if (h.rng_held) Get(entry + RngOffset(h), &rest.rng);
}

size_t TickHistory::Read(const std::byte* entry, bool oldest, Scores& scores,
                         Rest& rest, ResolvedTick* out) const {
  Header h;
  const std::byte* p = Get(entry, &h);
  world::TickReport& report = out->report;
  report.ended = (h.ended & kEnded) != 0;
  out->status = static_cast<v1::EpisodeStatus>(h.status);
  report.outcomes.resize(h.agents);
  out->active.resize(h.agents);
  for (uint32_t i = 0; i < h.agents; ++i) {
    PackedOutcome packed;
    p = Get(p, &packed);
    report.outcomes[i] = Unpack(packed);
    out->active[i] = packed.flags & kActive;
  }
  report.food_eaten.resize(h.food_eaten);
  for (world::Cell& c : report.food_eaten) p = Get(p, &c);
  report.food_added.resize(h.food_added);
  for (world::Cell& c : report.food_added) p = Get(p, &c);
  if (!oldest) Carry(entry, scores, rest);
  out->scores.assign(scores.begin(), scores.end());
  ReadAnnotations(entry, h, out);
  return EntryBytes(entry, h);
}

uint64_t TickHistory::StateHash(const ResolvedTick& record,
                                const Rest& rest) const {
  const auto& outcomes = record.report.outcomes;
  world::StateHasher hasher(maze_fingerprint_, record.report.tick + 1,
                            outcomes.size());
  for (size_t i = 0; i < outcomes.size(); ++i) {
    world::Body body;
    body.cell = outcomes[i].cell;
    body.heading = outcomes[i].heading;
    body.active = i < record.active.size() && record.active[i];
    if (i < record.scores.size()) body.score = record.scores[i];
    hasher.AddBody(body);
  }
  hasher.AddFood(rest.food, rest.food_count);
  return hasher.Finish(rest.rng);
}

void TickHistory::ForEach(
    absl::FunctionRef<void(const ResolvedTick&)> f) const {
  ResolvedTick record;
  Scores scores = base_;
  Rest rest = base_rest_;
  uint64_t tick = first_tick_;
  for (const Block& b : blocks_) {
    for (size_t at = b.begin; at < b.end; ++tick) {
      at += Read(b.data.get() + at, tick == first_tick_, scores, rest, &record);
      record.report.tick = tick;
      record.report.state_hash = StateHash(record, rest);
      f(record);
    }
  }
}

size_t TickHistory::bytes_allocated() const {
  size_t bytes = spare_.size;
  for (const Block& b : blocks_) bytes += b.size;
  return bytes;
}

}  // namespace umwelt::service
