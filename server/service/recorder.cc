#include "server/service/recorder.h"

#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <deque>
#include <utility>
#include <variant>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "server/record/recording.h"
#include "spdlog/spdlog.h"

namespace umwelt::service {
namespace {

using Item =
    std::variant<std::shared_ptr<const v1::RecordingHeader>, RecordedEvent>;

// One session's file.
struct FileState {
  std::string session_id;
  // Guarded by Recorder::State::mu.
  std::deque<Item> queue;
  std::vector<RecordedEvent> before_header;
  bool begun = false;
  bool stopped = false;  // accepts nothing more
  uint64_t last_tick = 0;
  v1::RecordingStatus status;
  // The writer thread's alone.
  std::unique_ptr<record::RecordingWriter> writer;
  bool ended_written = false;
  uint64_t unsynced_ticks = 0;  // written since the last fdatasync
};

absl::Status MakeDirs(const std::string& dir) {
  std::string path;
  size_t start = 0;
  while (start <= dir.size()) {
    size_t slash = dir.find('/', start);
    if (slash == std::string::npos) slash = dir.size();
    path = dir.substr(0, slash);
    start = slash + 1;
    if (path.empty()) continue;
    if (mkdir(path.c_str(), 0755) != 0 && errno != EEXIST) {
      return absl::PermissionDeniedError(
          absl::StrCat("cannot create the record directory ", dir, " (at ",
                       path, "): ", std::strerror(errno)));
    }
  }
  struct stat st {};
  if (stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    return absl::FailedPreconditionError(
        absl::StrCat("the record directory ", dir, " is not a directory"));
  }
  return absl::OkStatus();
}

}  // namespace

struct Recorder::State {
  RecorderOptions options;
  absl::Mutex mu;
  absl::CondVar work;
  std::vector<std::shared_ptr<FileState>> files ABSL_GUARDED_BY(mu);
  bool stopping ABSL_GUARDED_BY(mu) = false;
  // The writer waits for work: only then is it woken.
  bool writer_idle ABSL_GUARDED_BY(mu) = false;
  // Entries in all the files' queues.
  uint64_t queued ABSL_GUARDED_BY(mu) = 0;

  // Queues an item; over capacity the recording stops (see the header).
  void Push(FileState& f, Item item) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) {
    if (f.queue.size() >= options.queue_entries ||
        queued >= options.total_queue_entries) {
      FellBehind(f);
      return;
    }
    f.queue.push_back(std::move(item));
    ++queued;
    Wake(f);
  }
  void Wake(FileState&) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) {
    if (writer_idle) {
      writer_idle = false;
      work.Signal();
    }
  }
  void FellBehind(FileState& f) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) {
    f.stopped = true;
    f.status.set_state(v1::RecordingStatus::STATE_FELL_BEHIND);
    f.status.set_message(absl::StrCat(
        "the disk did not keep up: ", f.queue.size(),
        " entries of this session (", queued,
        " of all sessions) were waiting at tick ", f.last_tick,
        "; the recording stopped there and keeps what came before"));
    spdlog::warn("session {}: recording {} fell behind: {}", f.session_id,
                 f.status.name(), f.status.message());
    auto end = std::make_shared<v1::RecordingEntry>();
    end->mutable_end()->set_status(v1::EPISODE_STATUS_RUNNING);
    end->mutable_end()->set_tick(f.last_tick);
    end->mutable_end()->set_message(f.status.message());
    f.queue.push_back(RecordedEvent(std::move(end)));
    ++queued;
    Wake(f);
  }
  // Takes a file's queue for the writer.
  std::deque<Item> Take(FileState& f) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) {
    queued -= f.queue.size();
    std::deque<Item> items;
    items.swap(f.queue);
    return items;
  }
};

namespace {

class SessionRecorderImpl final : public SessionRecorder {
 public:
  SessionRecorderImpl(std::shared_ptr<Recorder::State> state,
                      std::shared_ptr<FileState> file)
      : state_(std::move(state)), file_(std::move(file)) {}
  // A session that never began its recording (its creation failed) leaves
  // nothing to write: the writer forgets the file.
  ~SessionRecorderImpl() override {
    absl::MutexLock lock(&state_->mu);
    if (!file_->begun) {
      file_->stopped = true;
      file_->ended_written = true;
    }
  }

  void Begin(v1::RecordingHeader header) override {
    absl::MutexLock lock(&state_->mu);
    FileState& f = *file_;
    if (f.begun) return;
    f.begun = true;
    f.queue.push_back(
        std::make_shared<const v1::RecordingHeader>(std::move(header)));
    for (auto& ev : f.before_header) f.queue.push_back(std::move(ev));
    state_->queued += 1 + f.before_header.size();
    f.before_header.clear();
    state_->Wake(f);
  }

  void Record(RecordedEvent event) override {
    absl::MutexLock lock(&state_->mu);
    FileState& f = *file_;
    if (f.stopped) return;
    bool end = false;
    if (auto* t = std::get_if<std::shared_ptr<const v1::Tick>>(&event)) {
      f.last_tick = (*t)->tick() + 1;
    } else if (auto* e = std::get_if<std::shared_ptr<const v1::RecordingEntry>>(
                   &event)) {
      end = (*e)->has_end();
    }
    if (!f.begun) {
      f.before_header.push_back(std::move(event));
      return;
    }
    state_->Push(f, std::move(event));
    if (end) f.stopped = true;
  }

  v1::RecordingStatus Status() const override {
    absl::MutexLock lock(&state_->mu);
    return file_->status;
  }

 private:
  const std::shared_ptr<Recorder::State> state_;
  const std::shared_ptr<FileState> file_;
};

// Writes one item on the writer thread; an error stops the file.
absl::Status WriteItem(const RecorderOptions& options, FileState& f, Item& item,
                       uint64_t* ticks, std::string* name) {
  if (auto* h =
          std::get_if<std::shared_ptr<const v1::RecordingHeader>>(&item)) {
    const std::string base = f.session_id;
    absl::StatusOr<std::unique_ptr<record::Sink>> sink;
    for (int n = 1; n <= 100; ++n) {
      *name = n == 1 ? absl::StrCat(base, record::kFileSuffix)
                     : absl::StrCat(base, "-", n, record::kFileSuffix);
      const std::string path = absl::StrCat(options.dir, "/", *name);
      sink = options.create_file ? options.create_file(path)
                                 : record::CreateSinkFile(path);
      if (sink.ok() || !absl::IsAlreadyExists(sink.status())) break;
    }
    if (!sink.ok()) return sink.status();
    auto writer = record::RecordingWriter::Create(*std::move(sink), **h);
    if (!writer.ok()) return writer.status();
    f.writer = *std::move(writer);
    return absl::OkStatus();
  }
  if (!f.writer) return absl::OkStatus();
  auto& ev = std::get<RecordedEvent>(item);
  if (auto* t = std::get_if<std::shared_ptr<const v1::Tick>>(&ev)) {
    ++*ticks;
    return f.writer->AppendTick(**t);
  }
  if (auto* k = std::get_if<std::shared_ptr<const v1::Keyframe>>(&ev)) {
    return f.writer->AppendKeyframe(**k);
  }
  const auto& e = *std::get<std::shared_ptr<const v1::RecordingEntry>>(ev);
  if (e.has_end()) f.ended_written = true;
  return f.writer->Append(e);
}

void WriterLoop(std::shared_ptr<Recorder::State> state) {
  // Sessions come first when the CPU is short: the writer runs at a lower
  // priority (Linux gives each thread its own nice value). Best effort.
  (void)setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), 5);
  while (true) {
    std::vector<std::pair<std::shared_ptr<FileState>, std::deque<Item>>> batch;
    {
      absl::MutexLock lock(&state->mu);
      while (true) {
        for (auto& f : state->files) {
          if (!f->queue.empty()) batch.emplace_back(f, state->Take(*f));
        }
        if (!batch.empty() || state->stopping) break;
        state->writer_idle = true;
        state->work.Wait(&state->mu);
        state->writer_idle = false;
        if (!state->stopping) {
          // Let a few entries gather: fewer, larger writes, and fewer
          // wake-ups competing with the sessions for the CPU.
          state->mu.Unlock();
          absl::SleepFor(absl::Milliseconds(2));
          state->mu.Lock();
        }
      }
      if (batch.empty()) return;  // stopping, and nothing left
    }
    for (auto& [f, items] : batch) {
      uint64_t ticks = 0;
      std::string name;
      absl::Status status;
      for (auto& item : items) {
        status = WriteItem(state->options, *f, item, &ticks, &name);
        if (!status.ok()) break;
      }
      if (status.ok() && f->writer) {
        const uint32_t every = state->options.sync_every_ticks;
        f->unsynced_ticks += ticks;
        if (every > 0 && f->unsynced_ticks > 0 &&
            (f->unsynced_ticks >= every || f->ended_written)) {
          status = f->writer->Sync();
          f->unsynced_ticks = 0;
        } else {
          status = f->writer->Flush();
        }
      }
      const uint64_t bytes = f->writer ? f->writer->bytes_written() : 0;
      const bool complete = f->ended_written;
      if (complete || !status.ok()) f->writer.reset();  // closes the file
      absl::MutexLock lock(&state->mu);
      auto& st = f->status;
      if (!name.empty()) st.set_name(name);
      st.set_ticks_written(st.ticks_written() + ticks);
      st.set_bytes_written(bytes);
      if (!status.ok()) {
        if (st.state() != v1::RecordingStatus::STATE_FAILED) {
          spdlog::error("session {}: recording stopped: {}", f->session_id,
                        std::string(status.message()));
        }
        st.set_state(v1::RecordingStatus::STATE_FAILED);
        st.set_message(std::string(status.message()));
        f->stopped = true;
        state->Take(*f);
        f->ended_written = true;
      } else if (complete &&
                 st.state() == v1::RecordingStatus::STATE_RECORDING) {
        st.set_state(v1::RecordingStatus::STATE_COMPLETE);
      }
    }
    // Forget the files that are done.
    absl::MutexLock lock(&state->mu);
    auto& files = state->files;
    for (size_t i = 0; i < files.size();) {
      if (files[i]->ended_written && files[i]->queue.empty()) {
        files[i] = files.back();
        files.pop_back();
      } else {
        ++i;
      }
    }
  }
}

}  // namespace

absl::StatusOr<uint32_t> ParseRecordSync(const std::string& text) {
  if (text == "none") return 0;
  if (text == "tick") return 1;
  uint32_t n = 0;
  if (absl::SimpleAtoi(text, &n) && n >= 1 && n <= 1000000000) return n;
  return absl::InvalidArgumentError(absl::StrCat(
      "--record-sync '", text,
      "': expected none, tick, or a number of ticks from 1 to 1000000000"));
}

std::string RecordSyncName(uint32_t sync_every_ticks) {
  if (sync_every_ticks == 0) return "none";
  if (sync_every_ticks == 1) return "tick";
  return absl::StrCat(sync_every_ticks);
}

absl::StatusOr<std::shared_ptr<Recorder>> Recorder::Open(
    RecorderOptions options) {
  if (options.dir.empty()) {
    return absl::InvalidArgumentError("the record directory is empty");
  }
  if (auto s = MakeDirs(options.dir); !s.ok()) return s;
  auto state = std::make_shared<State>();
  state->options = std::move(options);
  return std::shared_ptr<Recorder>(new Recorder(std::move(state)));
}

Recorder::Recorder(std::shared_ptr<State> state)
    : state_(std::move(state)), writer_(WriterLoop, state_) {}

Recorder::~Recorder() {
  {
    absl::MutexLock lock(&state_->mu);
    state_->stopping = true;
    state_->writer_idle = false;
    state_->work.SignalAll();
  }
  writer_.join();
}

const std::string& Recorder::dir() const { return state_->options.dir; }

std::unique_ptr<SessionRecorder> Recorder::ForSession(
    const std::string& session_id) {
  auto file = std::make_shared<FileState>();
  file->session_id = session_id;
  file->status.set_state(v1::RecordingStatus::STATE_RECORDING);
  file->status.set_name(absl::StrCat(session_id, record::kFileSuffix));
  {
    absl::MutexLock lock(&state_->mu);
    state_->files.push_back(file);
  }
  return std::make_unique<SessionRecorderImpl>(state_, std::move(file));
}

}  // namespace umwelt::service
