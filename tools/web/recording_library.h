// The recordings the page replays, from a directory of recording files
// (umwelt web --recordings DIR) or from the server's RecordingService.
// A recording is read once, whole, into memory (its Keyframe and Tick
// messages, serialized, indexed by tick, with the window counts at each
// keyframe), so that seeking to any tick costs a binary search and at most
// one keyframe interval of ticks, however long the recording. Loaded
// recordings are kept while they fit in `cache_bytes` (least recently used
// first out) and read again when their file changes.
//
// Thread-safety: every method may be called from any thread.
#ifndef UMWELT_TOOLS_WEB_RECORDING_LIBRARY_H_
#define UMWELT_TOOLS_WEB_RECORDING_LIBRARY_H_

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "agents/el/valences.h"
#include "client/connection.h"
#include "tools/web/meter.h"
#include "tools/web/sse.h"
#include "umwelt/v1/recording.pb.h"

namespace umwelt::web {

// One recording in memory. Immutable once loaded.
class Recording {
 public:
  // The events of one stretch of the recording:
  //  - a seek (`resume` false): the newest keyframe at or before `from`, a
  //    "meter" event of its tick and a "trace" event of the ticks before
  //    it that the trace strip shows (trace_strip.h: from kTraceTicks
  //    before `from`), then every tick from the keyframe's on
  //    (with their "meter" events and the keyframes in between) up to, not
  //    including, tick from + count;
  //  - a continuation (`resume` true): the same without the leading
  //    keyframe and without the ticks before `from`.
  // Then "chunk" {"next":"N"} (the first tick not sent) or, at the end of
  // the recording, "end" (the StreamEnd that StreamRecording sends).
  // FAILED_PRECONDITION for a tick before the first keyframe,
  // OUT_OF_RANGE for one past the end.
  absl::Status Chunk(uint64_t from, bool resume, uint64_t count,
                     std::vector<Event>* events) const;

  // {"name":…,"sessionId":…,"config":{…},"firstTick":"N","endTick":"N",
  //  "keyframes":["0","100",…],"complete":true,"endMessage":"…"}
  const std::string& summary_json() const { return summary_json_; }
  size_t bytes() const { return bytes_; }

 private:
  friend class RecordingLibrary;
  struct Entry {
    uint64_t tick = 0;  // Keyframe.tick (S_t) or Tick.tick
    bool keyframe = false;
    std::string bytes;  // a serialized StreamRecordingResponse
  };
  Recording(uint32_t window, const el::Valences& valences)
      : meter_(window, valences) {}
  void Add(const v1::StreamRecordingResponse& msg);
  // The "trace" event of the ticks from kTraceTicks before `from` up to
  // the entry `keyframe`.
  Event TraceBefore(uint64_t from, size_t keyframe) const;
  void Seal(const std::string& name, const std::string& session_id,
            const v1::SessionConfig& config, const std::string& end_message,
            bool complete);

  std::vector<Entry> entries_;
  std::vector<size_t> keyframes_;    // indices into entries_
  std::vector<WindowMeter> meters_;  // the counts at each keyframe
  WindowMeter meter_;                // while loading
  Event end_;
  uint64_t end_tick_ = 0;
  size_t bytes_ = 0;
  std::string summary_json_;
};

struct LibraryOptions {
  uint32_t window = 50;
  el::Valences valences;
  // Memory for loaded recordings; a recording larger than this is refused
  // (RESOURCE_EXHAUSTED naming --recording-cache-mb).
  size_t cache_bytes = size_t{1} << 30;
};

class RecordingLibrary {
 public:
  // Recording files in `dir`.
  RecordingLibrary(std::string dir, LibraryOptions options);
  // The recordings of the server behind `conn`.
  RecordingLibrary(std::shared_ptr<const client::Connection> conn,
                   LibraryOptions options);

  // The recordings, sorted by name (ListRecordingsResponse: name, size,
  // modification time, session id, config, or why the header is
  // unreadable).
  absl::StatusOr<v1::ListRecordingsResponse> List() const;

  // The recording `name` (a plain file name: record::ValidateRecordingName,
  // INVALID_ARGUMENT otherwise; NOT_FOUND for an unknown one). `token` is
  // the browser's, for a server's recording of a session watched by token
  // (which needs the admin token; the gateway's own when empty).
  absl::StatusOr<std::shared_ptr<const Recording>> Get(
      const std::string& name, const std::string& token);

 private:
  struct Cached {
    std::shared_ptr<const Recording> recording;
    uint64_t size = 0;
    int64_t mtime = 0;
    bool protected_session = false;
    std::vector<std::string> tokens;  // accepted by the server
    uint64_t last_used = 0;
  };
  // What tells whether a cached copy is current: the file's size and
  // modification time (the server's summary of it when there is a server),
  // and whether the session is watched by token.
  struct Stamp {
    uint64_t size = 0;
    int64_t mtime = 0;
    v1::RecordingSummary summary;
    bool protected_session = false;
  };
  // NOT_FOUND for an unknown recording.
  absl::StatusOr<Stamp> StampOf(const std::string& name) const;
  // The cached copy of `name` if it is current and `token` may read it
  // (the session is not protected, the token has been accepted before, or
  // the server accepts it now; its refusal otherwise); nullptr when the
  // recording is to be loaded.
  absl::StatusOr<std::shared_ptr<const Recording>> FromCache(
      const std::string& name, const Stamp& stamp, const std::string& token);
  absl::StatusOr<std::shared_ptr<const Recording>> LoadFile(
      const std::string& name) const;
  absl::StatusOr<std::shared_ptr<const Recording>> LoadFromServer(
      const std::string& name, const v1::RecordingSummary& summary,
      const std::string& token) const;
  absl::Status CheckServerToken(const std::string& name,
                                const std::string& token) const;
  void Keep(const std::string& name, Cached cached)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const std::string dir_;
  const std::shared_ptr<const client::Connection> conn_;
  const LibraryOptions options_;
  mutable absl::Mutex mu_;
  std::map<std::string, Cached> cache_ ABSL_GUARDED_BY(mu_);
  uint64_t uses_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace umwelt::web

#endif  // UMWELT_TOOLS_WEB_RECORDING_LIBRARY_H_
