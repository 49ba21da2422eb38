#include "tools/web/recording_library.h"

#include <dirent.h>
#include <limits.h>
#include <stdlib.h>
#include <sys/stat.h>

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "server/record/recording.h"
#include "tools/web/stream_check.h"
#include "tools/web/trace_strip.h"

namespace umwelt::web {
namespace {

// The canonical path of `path`, or empty.
std::string RealPath(const std::string& path) {
  char buf[PATH_MAX];
  if (realpath(path.c_str(), buf) == nullptr) return std::string();
  return buf;
}

Event ChunkEvent(uint64_t next) {
  return MakeEvent("chunk", absl::StrCat("{\"next\":\"", next, "\"}"));
}

Event EventOf(const std::string& bytes, bool keyframe) {
  v1::StreamRecordingResponse msg;
  // The bytes were serialized by Recording::Add from a parsed message.
  static_cast<void>(msg.ParseFromString(bytes));
  return MakeEvent(keyframe ? "keyframe" : "tick", ToJson(msg));
}

}  // namespace

// Recording ------------------------------------------------------------------

void Recording::Add(const v1::StreamRecordingResponse& msg) {
  Entry e;
  if (msg.has_keyframe()) {
    e.keyframe = true;
    e.tick = msg.keyframe().tick();
    keyframes_.push_back(entries_.size());
    meters_.push_back(meter_);
    end_tick_ = std::max(end_tick_, e.tick);
  } else if (msg.has_tick()) {
    e.tick = msg.tick().tick();
    meter_.Add(msg.tick());
    end_tick_ = std::max(end_tick_, e.tick + 1);
  } else {
    return;
  }
  e.bytes = msg.SerializeAsString();
  bytes_ += e.bytes.size() + sizeof(Entry);
  entries_.push_back(std::move(e));
}

void Recording::Seal(const std::string& name, const std::string& session_id,
                     const v1::SessionConfig& config,
                     const std::string& end_message, bool complete) {
  v1::StreamRecordingResponse end;
  end.mutable_end()->set_reason(v1::StreamEnd::REASON_SESSION_ENDED);
  end.mutable_end()->set_message(end_message);
  end_ = MakeEvent("end", ToJson(end));
  std::vector<std::string> ticks;
  for (size_t k : keyframes_) {
    ticks.push_back(absl::StrCat("\"", entries_[k].tick, "\""));
  }
  const uint64_t first = keyframes_.empty() ? 0 : entries_[keyframes_[0]].tick;
  summary_json_ = absl::StrCat(
      "{\"name\":", JsonQuote(name), ",\"sessionId\":", JsonQuote(session_id),
      ",\"config\":", ToJson(config), ",\"firstTick\":\"", first,
      "\",\"endTick\":\"", end_tick_, "\",\"keyframes\":[",
      absl::StrJoin(ticks, ","), "],\"complete\":", complete ? "true" : "false",
      ",\"endMessage\":", JsonQuote(end_message), "}");
  meter_ = WindowMeter(1, {});  // only the copies at keyframes are used
}

Event Recording::TraceBefore(uint64_t from, size_t keyframe) const {
  const uint64_t first = from > kTraceTicks ? from - kTraceTicks : 0;
  // The entries are in tick order: the ticks from `first` on, back from
  // the keyframe (a keyframe interval holds up to one entry per tick).
  size_t i = keyframe;
  while (i > 0 && entries_[i - 1].tick >= first) --i;
  std::vector<v1::Tick> ticks;
  for (; i < keyframe; ++i) {
    if (entries_[i].keyframe) continue;
    v1::StreamRecordingResponse msg;
    static_cast<void>(msg.ParseFromString(entries_[i].bytes));
    ticks.push_back(TraceTickOf(msg.tick()));
  }
  return MakeEvent("trace", TraceJson(ticks));
}

absl::Status Recording::Chunk(uint64_t from, bool resume, uint64_t count,
                              std::vector<Event>* events) const {
  if (from > end_tick_) {
    return absl::OutOfRangeError(absl::StrCat(
        "tick ", from, " lies past the end of the recording (tick ", end_tick_,
        ")"));
  }
  // The newest keyframe at or before `from`.
  auto it = std::upper_bound(
      keyframes_.begin(), keyframes_.end(), from,
      [this](uint64_t t, size_t k) { return t < entries_[k].tick; });
  if (it == keyframes_.begin()) {
    return absl::FailedPreconditionError(
        keyframes_.empty() ? std::string("the recording holds no keyframe")
                           : absl::StrCat("the recording starts at tick ",
                                          entries_[keyframes_[0]].tick,
                                          ", after tick ", from));
  }
  const size_t k = static_cast<size_t>(it - keyframes_.begin()) - 1;
  WindowMeter meter = meters_[k];
  if (!resume) {
    events->push_back(EventOf(entries_[keyframes_[k]].bytes, true));
    events->push_back(MakeEvent("meter", meter.Full()));
    events->push_back(TraceBefore(from, keyframes_[k]));
  }
  const uint64_t limit = from + count;
  for (size_t i = keyframes_[k] + 1; i < entries_.size(); ++i) {
    const Entry& e = entries_[i];
    if (e.keyframe) {
      if (!resume || e.tick >= from) events->push_back(EventOf(e.bytes, true));
      continue;
    }
    if (e.tick >= limit) {
      events->push_back(ChunkEvent(e.tick));
      return absl::OkStatus();
    }
    v1::StreamRecordingResponse msg;
    static_cast<void>(msg.ParseFromString(e.bytes));
    meter.Add(msg.tick());
    if (resume && e.tick < from) continue;
    events->push_back(MakeEvent("tick", ToJson(msg)));
    events->push_back(MakeEvent("meter", meter.Update()));
  }
  events->push_back(end_);
  return absl::OkStatus();
}

// RecordingLibrary -----------------------------------------------------------

RecordingLibrary::RecordingLibrary(std::string dir, LibraryOptions options)
    : dir_(std::move(dir)), options_(options) {}

RecordingLibrary::RecordingLibrary(
    std::shared_ptr<const client::Connection> conn, LibraryOptions options)
    : conn_(std::move(conn)), options_(options) {}

absl::StatusOr<v1::ListRecordingsResponse> RecordingLibrary::List() const {
  if (conn_ != nullptr) return conn_->ListRecordings();
  v1::ListRecordingsResponse resp;
  DIR* dir = opendir(dir_.c_str());
  if (dir == nullptr) {
    return absl::UnavailableError(
        absl::StrCat("cannot read the recordings directory ", dir_));
  }
  std::vector<std::string> names;
  while (dirent* e = readdir(dir)) {
    if (record::ValidateRecordingName(e->d_name).ok()) {
      names.emplace_back(e->d_name);
    }
  }
  closedir(dir);
  std::sort(names.begin(), names.end());
  for (const std::string& name : names) {
    const std::string path = absl::StrCat(dir_, "/", name);
    struct stat st {};
    if (stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) continue;
    v1::RecordingSummary* r = resp.add_recordings();
    r->set_name(name);
    r->set_size_bytes(static_cast<uint64_t>(st.st_size));
    r->set_modified_unix_s(st.st_mtime);
    auto reader = record::RecordingReader::OpenFile(path);
    if (!reader.ok()) {
      r->set_error(std::string(reader.status().message()));
      continue;
    }
    r->set_session_id((*reader)->header().session_id());
    *r->mutable_config() = (*reader)->header().config();
  }
  return resp;
}

absl::StatusOr<std::shared_ptr<const Recording>> RecordingLibrary::LoadFile(
    const std::string& name) const {
  const std::string path = absl::StrCat(dir_, "/", name);
  // Inside the directory, whatever symbolic links lie on the way.
  const std::string real = RealPath(path);
  const std::string root = RealPath(dir_);
  if (real.empty() || root.empty() || real.rfind(root + "/", 0) != 0) {
    return absl::NotFoundError(
        absl::StrCat("no recording ", name, " in ", dir_));
  }
  auto reader = record::RecordingReader::OpenFile(real);
  if (!reader.ok()) {
    return absl::FailedPreconditionError(absl::StrCat(
        "recording ", name, " cannot be read: ", reader.status().message()));
  }
  auto recording = std::shared_ptr<Recording>(
      new Recording(options_.window, options_.valences));
  v1::RecordingEntry entry;
  std::optional<v1::RecordingEnd> end;
  while ((*reader)->Next(&entry)) {
    v1::StreamRecordingResponse msg;
    if (entry.has_tick()) {
      *msg.mutable_tick() = std::move(*entry.mutable_tick());
    } else if (entry.has_keyframe()) {
      *msg.mutable_keyframe() = std::move(*entry.mutable_keyframe());
    } else {
      if (entry.has_end()) end = entry.end();
      continue;
    }
    recording->Add(msg);
    if (recording->bytes() > options_.cache_bytes) {
      return absl::ResourceExhaustedError(absl::StrCat(
          "recording ", name, " needs more memory than --recording-cache-mb ",
          options_.cache_bytes >> 20, " allows"));
    }
  }
  // As StreamRecording says it (server/service/recording_service.cc).
  std::string how;
  if (!(*reader)->status().ok()) {
    how = absl::StrCat("damaged: ", (*reader)->status().message());
  } else if (end) {
    how = absl::StrCat("complete: ", end->message());
  } else if (auto w = (*reader)->warning()) {
    how = absl::StrCat("incomplete: ", *w);
  } else {
    how = "incomplete: it ends without the session's end";
  }
  const v1::RecordingHeader& h = (*reader)->header();
  recording->Seal(
      name, h.session_id(), h.config(),
      absl::StrCat("recording ", name, " of session ", h.session_id(),
                   " ends at tick ", recording->end_tick_, " (", how, ")"),
      end.has_value() && (*reader)->status().ok());
  return recording;
}

absl::StatusOr<std::shared_ptr<const Recording>>
RecordingLibrary::LoadFromServer(const std::string& name,
                                 const v1::RecordingSummary& summary,
                                 const std::string& token) const {
  v1::StreamRecordingRequest request;
  request.set_name(name);
  auto stub = v1::RecordingService::NewStub(conn_->channel());
  grpc::ClientContext ctx;
  client::SetDeadline(&ctx, absl::Minutes(5));
  AddStreamToken(&ctx, token, conn_->options());
  auto reader = stub->StreamRecording(&ctx, request);
  auto recording = std::shared_ptr<Recording>(
      new Recording(options_.window, options_.valences));
  v1::StreamRecordingResponse msg;
  std::string end_message;
  bool too_big = false;
  while (reader->Read(&msg)) {
    if (msg.has_end()) {
      end_message = msg.end().message();
      continue;
    }
    recording->Add(msg);
    if (recording->bytes() > options_.cache_bytes) {
      too_big = true;
      ctx.TryCancel();
      while (reader->Read(&msg)) {
      }
      break;
    }
  }
  const grpc::Status status = reader->Finish();
  if (too_big) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "recording ", name, " needs more memory than --recording-cache-mb ",
        options_.cache_bytes >> 20, " allows"));
  }
  if (!status.ok()) return conn_->Error(status);
  recording->Seal(name, summary.session_id(), summary.config(), end_message,
                  end_message.find("(complete") != std::string::npos);
  return recording;
}

absl::Status RecordingLibrary::CheckServerToken(
    const std::string& name, const std::string& token) const {
  v1::StreamRecordingRequest request;
  request.set_name(name);
  auto stub = v1::RecordingService::NewStub(conn_->channel());
  grpc::ClientContext ctx;
  client::SetDeadline(&ctx, absl::Seconds(10));
  AddStreamToken(&ctx, token, conn_->options());
  auto reader = stub->StreamRecording(&ctx, request);
  return FirstMessageOrError<v1::StreamRecordingResponse>(ctx, *reader, *conn_);
}

void RecordingLibrary::Keep(const std::string& name, Cached cached) {
  cached.last_used = ++uses_;
  cache_[name] = std::move(cached);
  size_t total = 0;
  for (const auto& [n, c] : cache_) total += c.recording->bytes();
  while (total > options_.cache_bytes && cache_.size() > 1) {
    auto oldest = cache_.end();
    for (auto it = cache_.begin(); it != cache_.end(); ++it) {
      if (it->first == name) continue;
      if (oldest == cache_.end() ||
          it->second.last_used < oldest->second.last_used) {
        oldest = it;
      }
    }
    if (oldest == cache_.end()) break;
    total -= oldest->second.recording->bytes();
    cache_.erase(oldest);
  }
}

absl::StatusOr<RecordingLibrary::Stamp> RecordingLibrary::StampOf(
    const std::string& name) const {
  Stamp stamp;
  if (conn_ == nullptr) {
    struct stat st {};
    const std::string path = absl::StrCat(dir_, "/", name);
    if (stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) {
      return absl::NotFoundError(
          absl::StrCat("no recording ", name, " in ", dir_));
    }
    stamp.size = static_cast<uint64_t>(st.st_size);
    stamp.mtime = st.st_mtime;
    return stamp;
  }
  auto list = conn_->ListRecordings();
  if (!list.ok()) return list.status();
  bool found = false;
  for (const auto& r : list->recordings()) {
    if (r.name() == name) {
      stamp.summary = r;
      found = true;
    }
  }
  if (!found) {
    return absl::NotFoundError(
        absl::StrCat("the server has no recording ", name));
  }
  stamp.size = stamp.summary.size_bytes();
  stamp.mtime = stamp.summary.modified_unix_s();
  stamp.protected_session =
      stamp.summary.config().watch_access() == v1::WATCH_ACCESS_TOKEN;
  return stamp;
}

absl::StatusOr<std::shared_ptr<const Recording>> RecordingLibrary::FromCache(
    const std::string& name, const Stamp& stamp, const std::string& token) {
  // Whether the cached copy is of the file as it is now.
  const auto current = [&stamp](const Cached& c) {
    return c.size == stamp.size && c.mtime == stamp.mtime;
  };
  {
    absl::MutexLock lock(&mu_);
    auto it = cache_.find(name);
    if (it != cache_.end() && current(it->second)) {
      bool accepted = !it->second.protected_session;
      for (const auto& t : it->second.tokens) accepted |= t == token;
      if (accepted) {
        it->second.last_used = ++uses_;
        return it->second.recording;
      }
    }
  }
  if (!stamp.protected_session) return nullptr;
  bool cached = false;
  {
    absl::MutexLock lock(&mu_);
    auto it = cache_.find(name);
    cached = it != cache_.end() && current(it->second);
  }
  if (!cached) return nullptr;
  if (absl::Status s = CheckServerToken(name, token); !s.ok()) return s;
  absl::MutexLock lock(&mu_);
  auto it = cache_.find(name);
  if (it == cache_.end()) return nullptr;
  it->second.tokens.push_back(token);
  return it->second.recording;
}

absl::StatusOr<std::shared_ptr<const Recording>> RecordingLibrary::Get(
    const std::string& name, const std::string& token) {
  if (absl::Status s = record::ValidateRecordingName(name); !s.ok()) return s;
  absl::StatusOr<Stamp> stamp = StampOf(name);
  if (!stamp.ok()) return stamp.status();
  auto cached = FromCache(name, *stamp, token);
  if (!cached.ok() || *cached != nullptr) return cached;
  auto loaded = conn_ == nullptr ? LoadFile(name)
                                 : LoadFromServer(name, stamp->summary, token);
  if (!loaded.ok()) return loaded.status();
  Cached c;
  c.recording = *loaded;
  c.size = stamp->size;
  c.mtime = stamp->mtime;
  c.protected_session = stamp->protected_session;
  c.tokens.push_back(token);
  absl::MutexLock lock(&mu_);
  Keep(name, std::move(c));
  return *loaded;
}

}  // namespace umwelt::web
