// Recording files (header, schema, versions, names), the server's recorder
// and RecordingService, and the `umwelt replay / verify / fork` commands,
// end to end against real servers, agents and files.
#include "server/record/recording.h"

#include <dirent.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "client/connection.h"
#include "google/protobuf/descriptor.pb.h"
#include "google/protobuf/util/json_util.h"
#include "grpcpp/create_channel.h"
#include "gtest/gtest.h"
#include "server/record/resimulator.h"
#include "server/service/recorder.h"
#include "tests/client/test_support.h"
#include "tests/paths.h"
#include "tests/server/test_support.h"
#include "umwelt/v1/recording.grpc.pb.h"
#include "world/rng.h"

namespace umwelt::record {
namespace {

using client::testing::RunCli;
using client::testing::RunResult;
using client::testing::Subprocess;
using client::testing::TestServer;
using service::Exp;

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void WriteFile(const std::string& path, const std::string& data) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << data;
}

// A new empty directory under the test's temporary directory.
std::string MakeTempDir() {
  std::string tmpl = absl::StrCat(::testing::TempDir(), "/record_test_XXXXXX");
  char* dir = mkdtemp(tmpl.data());
  EXPECT_NE(dir, nullptr);
  return tmpl;
}

v1::RecordingHeader SmallHeader() {
  v1::RecordingHeader h;
  h.set_server_version("0.1.0");
  h.set_protocol("umwelt.v1");
  h.set_protocol_revision(1);
  h.set_session_id("s-test");
  h.mutable_config()->set_seed(3);
  h.mutable_config()->mutable_maze()->set_builtin("paper-8x10");
  return h;
}

// ---------------------------------------------------------------------------
// The file format.

TEST(RecordingFile, HeaderEntriesAndSchemaRoundTrip) {
  std::string file;
  auto w = RecordingWriter::Create(std::make_unique<StringSink>(&file),
                                   SmallHeader());
  ASSERT_TRUE(w.ok()) << w.status();
  for (int t = 0; t < 500; ++t) {
    v1::RecordingEntry e;
    e.mutable_tick()->set_tick(t);
    e.mutable_tick()->set_state_hash(0x1234567890abcdefULL * (t + 1));
    ASSERT_TRUE((*w)->Append(e).ok());
  }
  ASSERT_TRUE((*w)->Flush().ok());
  EXPECT_EQ((*w)->bytes_written(), file.size());

  auto r = RecordingReader::Open(std::make_unique<StringSource>(file));
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ((*r)->format_version(), kFormatVersion);
  EXPECT_EQ((*r)->header().magic(), "UMWELTRC");
  EXPECT_EQ((*r)->header().session_id(), "s-test");
  google::protobuf::FileDescriptorSet schema;
  ASSERT_TRUE(schema.ParseFromString((*r)->schema()));
  std::vector<std::string> files;
  for (const auto& f : schema.file()) files.push_back(f.name());
  EXPECT_EQ(files.back(), "umwelt/v1/recording.proto");
  EXPECT_NE(std::find(files.begin(), files.end(), "umwelt/v1/world.proto"),
            files.end());
  v1::RecordingEntry e;
  int n = 0;
  while ((*r)->Next(&e)) {
    ASSERT_EQ(e.tick().tick(), static_cast<uint64_t>(n));
    ++n;
  }
  EXPECT_EQ(n, 500);
  EXPECT_TRUE((*r)->status().ok());
  EXPECT_FALSE((*r)->warning());
}

TEST(RecordingFile, TicksAndKeyframesWrittenWithoutACopyAreTheSameBytes) {
  v1::Tick tick;
  tick.set_session_id("s-test");
  tick.set_tick(300);
  tick.set_state_hash(~0ULL);
  for (int i = 0; i < 40; ++i) tick.add_food_added()->set_x(i);
  v1::Keyframe keyframe;
  keyframe.set_maze_text(std::string(500, '#'));
  std::string direct, copied;
  auto a = RecordingWriter::Create(std::make_unique<StringSink>(&direct),
                                   SmallHeader());
  auto b = RecordingWriter::Create(std::make_unique<StringSink>(&copied),
                                   SmallHeader());
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_TRUE((*a)->AppendTick(tick).ok());
  ASSERT_TRUE((*a)->AppendKeyframe(keyframe).ok());
  v1::RecordingEntry e;
  *e.mutable_tick() = tick;
  ASSERT_TRUE((*b)->Append(e).ok());
  *e.mutable_keyframe() = keyframe;
  ASSERT_TRUE((*b)->Append(e).ok());
  EXPECT_EQ(direct, copied);
}

TEST(RecordingFile, ANewerFormatVersionIsAClearError) {
  std::string file;
  StringSink sink(&file);
  log::Writer w(&sink);
  ASSERT_TRUE(w.AddRecord(Preamble(kFormatVersion + 1)).ok());
  ASSERT_TRUE(w.AddRecord(SmallHeader().SerializeAsString()).ok());
  auto r = RecordingReader::Open(std::make_unique<StringSource>(file));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("format version 2, newer than the "
                                      "newest this program reads (1)"),
            std::string::npos)
      << r.status();
}

TEST(RecordingFile, WhatIsNotARecordingIsSaidSo) {
  for (const std::string& data : {std::string(), std::string("hello, world\n"),
                                  std::string(40000, '\0')}) {
    auto r = RecordingReader::Open(std::make_unique<StringSource>(data));
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.status().message().find("not an Umwelt recording"),
              std::string::npos)
        << r.status();
  }
  std::string file;
  StringSink sink(&file);
  log::Writer w(&sink);
  ASSERT_TRUE(w.AddRecord("PNG and more").ok());
  auto r = RecordingReader::Open(std::make_unique<StringSource>(file));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("magic"), std::string::npos);
}

TEST(RecordingFile, AnEntryThatDoesNotParseIsDataLossUnlessSalvaged) {
  std::string file;
  {
    auto w = RecordingWriter::Create(std::make_unique<StringSink>(&file),
                                     SmallHeader());
    ASSERT_TRUE(w.ok());
    v1::RecordingEntry e;
    e.mutable_tick()->set_tick(0);
    ASSERT_TRUE((*w)->Append(e).ok());
  }
  const uint64_t bad_offset = file.size();
  {
    StringSink sink(&file);
    log::Writer w(&sink, file.size());
    ASSERT_TRUE(w.AddRecord("\xff\xff\xff garbage").ok());
    v1::RecordingEntry e;
    e.mutable_tick()->set_tick(1);
    ASSERT_TRUE(w.AddRecord(e.SerializeAsString()).ok());
  }
  auto strict = RecordingReader::Open(std::make_unique<StringSource>(file));
  ASSERT_TRUE(strict.ok());
  v1::RecordingEntry e;
  EXPECT_TRUE((*strict)->Next(&e));
  EXPECT_FALSE((*strict)->Next(&e));
  EXPECT_EQ((*strict)->status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE((*strict)->status().message().find(
                absl::StrCat("byte offset ", bad_offset)),
            std::string::npos)
      << (*strict)->status();

  auto salvage = RecordingReader::Open(std::make_unique<StringSource>(file),
                                       {.salvage = true});
  ASSERT_TRUE(salvage.ok());
  std::vector<uint64_t> ticks;
  while ((*salvage)->Next(&e)) ticks.push_back(e.tick().tick());
  EXPECT_EQ(ticks, (std::vector<uint64_t>{0, 1}));
  EXPECT_EQ((*salvage)->skipped().size(), 1u);
}

TEST(RecordingFile, NamesArePlainFileNames) {
  EXPECT_TRUE(ValidateRecordingName("s-0001-3fa9c2.umwrec").ok());
  EXPECT_TRUE(ValidateRecordingName("s-0001-3fa9c2-2.umwrec").ok());
  for (const char* bad :
       {"", "../s-1.umwrec", "a/b.umwrec", "/etc/passwd", ".hidden.umwrec",
        "s-1.txt", "s 1.umwrec", "..", "s-1.umwrec/", "\n.umwrec"}) {
    auto s = ValidateRecordingName(bad);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << bad;
  }
  EXPECT_FALSE(ValidateRecordingName(std::string(300, 'a') + ".umwrec").ok());
}

// ---------------------------------------------------------------------------
// Sessions recorded by a server.

// Plays `ticks` ticks of a lockstep session with two agents (one enactive,
// one scoped) in-process, with experiments from a seeded RNG.
struct Played {
  std::string session_id;
  std::string file;  // the recording, once complete
};

void WaitForRecording(service::Session& s, v1::RecordingStatus::State state) {
  const absl::Time deadline = absl::Now() + absl::Seconds(20);
  while (s.Info().recording().state() != state && absl::Now() < deadline) {
    absl::SleepFor(absl::Milliseconds(5));
  }
  ASSERT_EQ(s.Info().recording().state(), state)
      << s.Info().recording().ShortDebugString();
}

void Play(service::Session& session, std::vector<v1::JoinResponse>& agents,
          uint64_t from_tick, uint64_t ticks, uint64_t seed,
          std::vector<std::vector<v1::ExperimentType>>* chosen = nullptr) {
  world::Rng rng(seed);
  for (uint64_t t = from_tick; t < from_tick + ticks; ++t) {
    std::vector<v1::ExperimentType> row;
    for (auto& a : agents) {
      const auto type = static_cast<v1::ExperimentType>(1 + rng.Uniform(3));
      row.push_back(type);
      v1::Experiment e;
      e.set_session_id(a.session_id());
      e.set_agent_id(a.agent_id());
      e.set_agent_token(a.agent_token());
      e.set_tick(t);
      e.set_seq(t + 1);
      e.set_experiment(type);
      session.Submit(e, [](absl::StatusOr<const v1::Result*> r) {
        ASSERT_TRUE(r.ok()) << r.status();
      });
    }
    if (chosen) chosen->push_back(row);
  }
}

std::vector<v1::JoinResponse> JoinTwo(service::Session& session) {
  std::vector<v1::JoinResponse> agents;
  v1::JoinRequest j;
  j.set_session_id(session.id());
  j.set_name("enactive");
  auto a = session.Join(j);
  EXPECT_TRUE(a.ok()) << a.status();
  agents.push_back(*a);
  j.set_name("scoped");
  j.mutable_body()->mutable_scoped()->set_scope(3);
  auto b = session.Join(j);
  EXPECT_TRUE(b.ok()) << b.status();
  agents.push_back(*b);
  return agents;
}

v1::SessionConfig TwoAgentConfig(uint64_t ticks) {
  v1::SessionConfig c;
  c.set_seed(11);
  c.set_tick_limit(ticks);
  c.set_agents(2);
  c.set_keyframe_interval(25);
  c.mutable_food()->set_period(40);
  return c;
}

service::ServerConfig Recording(const std::string& dir) {
  service::ServerConfig config;
  config.record.dir = dir;
  return config;
}

class RecorderTest : public ::testing::Test {
 protected:
  // Plays a two-agent session of `ticks` on `server` to its end, and waits
  // until its recording is complete.
  static std::shared_ptr<service::Session> PlayRecorded(TestServer& server,
                                                        uint64_t ticks) {
    auto info = server.Create(TwoAgentConfig(ticks));
    auto session = *server.server().registry().Get(info.session_id());
    auto agents = JoinTwo(*session);
    Play(*session, agents, 0, ticks, 5);
    WaitForRecording(*session, v1::RecordingStatus::STATE_COMPLETE);
    return session;
  }

  std::string dir_ = MakeTempDir();
};

TEST_F(RecorderTest, ASessionIsRecordedVerifiesAndStreamsAsItRanLive) {
  TestServer server(Recording(dir_));
  auto session = PlayRecorded(server, 120);
  const auto rec = session->Info().recording();
  EXPECT_EQ(rec.name(), session->id() + ".umwrec");
  EXPECT_EQ(rec.ticks_written(), 120u);
  const std::string path = dir_ + "/" + rec.name();
  struct stat st {};
  ASSERT_EQ(stat(path.c_str(), &st), 0);
  EXPECT_EQ(static_cast<uint64_t>(st.st_size), rec.bytes_written());

  // Re-simulation agrees with every hash.
  auto reader = RecordingReader::OpenFile(path);
  ASSERT_TRUE(reader.ok()) << reader.status();
  EXPECT_EQ((*reader)->header().agents_size(), 2);
  EXPECT_EQ((*reader)->header().config().seed(), 11u);
  auto sim = Resimulator::Create((*reader)->header());
  ASSERT_TRUE(sim.ok()) << sim.status();
  v1::RecordingEntry entry;
  int inputs = 0, ends = 0;
  while ((*reader)->Next(&entry)) {
    ASSERT_TRUE((*sim)->Apply(entry).ok());
    inputs += entry.has_inputs() ? 1 : 0;
    ends += entry.has_end() ? 1 : 0;
  }
  EXPECT_TRUE((*reader)->status().ok());
  EXPECT_FALSE((*sim)->divergence());
  EXPECT_EQ((*sim)->ticks_checked(), 120u);
  EXPECT_EQ(inputs, 120);
  EXPECT_EQ(ends, 1);

  // StreamRecording sends what StreamTicks sends for the same session.
  auto live = server.StreamAll(session->id(), 0);
  auto channel =
      grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials());
  auto stub = v1::RecordingService::NewStub(channel);
  grpc::ClientContext ctx;
  client::SetDeadline(&ctx, absl::Seconds(10));
  v1::StreamRecordingRequest req;
  req.set_name(rec.name());
  auto stream = stub->StreamRecording(&ctx, req);
  std::vector<std::string> recorded;
  v1::StreamRecordingResponse msg;
  std::string end_message;
  while (stream->Read(&msg)) {
    if (msg.has_end()) {
      end_message = msg.end().message();
      continue;
    }
    recorded.push_back(msg.SerializeAsString());
  }
  ASSERT_TRUE(stream->Finish().ok());
  std::vector<std::string> want;
  for (const auto& m : live) {
    if (!m.has_end()) want.push_back(m.SerializeAsString());
  }
  EXPECT_EQ(recorded.size(), 120u + 6u);  // ticks, keyframes 0,25,…,100,120
  EXPECT_EQ(recorded, want);
  EXPECT_NE(end_message.find("complete: tick limit 120 reached"),
            std::string::npos)
      << end_message;

  // From a tick: the newest keyframe at or before it, then on.
  grpc::ClientContext ctx2;
  client::SetDeadline(&ctx2, absl::Seconds(10));
  req.set_from_tick(60);
  stream = stub->StreamRecording(&ctx2, req);
  ASSERT_TRUE(stream->Read(&msg));
  EXPECT_TRUE(msg.has_keyframe());
  EXPECT_EQ(msg.keyframe().tick(), 50u);
  ASSERT_TRUE(stream->Read(&msg));
  EXPECT_EQ(msg.tick().tick(), 50u);
  while (stream->Read(&msg)) {
  }
  EXPECT_TRUE(stream->Finish().ok());
}

TEST_F(RecorderTest, ManyViewersStreamTheSameRecordingAtOnce) {
  TestServer server(Recording(dir_));
  const std::string name = PlayRecorded(server, 60)->Info().recording().name();
  auto channel =
      grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials());
  auto stub = v1::RecordingService::NewStub(channel);
  // 4 viewers, 25 streams each, every one read to its end within its deadline.
  std::vector<std::thread> viewers;
  std::atomic<int> complete{0};
  for (int v = 0; v < 4; ++v) {
    viewers.emplace_back([&] {
      for (int i = 0; i < 25; ++i) {
        grpc::ClientContext ctx;
        client::SetDeadline(&ctx, absl::Seconds(20));
        v1::StreamRecordingRequest req;
        req.set_name(name);
        auto stream = stub->StreamRecording(&ctx, req);
        v1::StreamRecordingResponse msg;
        int n = 0;
        while (stream->Read(&msg)) ++n;
        const grpc::Status s = stream->Finish();
        EXPECT_TRUE(s.ok()) << s.error_message();
        EXPECT_EQ(n, 60 + 4 + 1);  // ticks, keyframes 0,25,50,60, the end
        if (s.ok()) ++complete;
      }
    });
  }
  for (auto& t : viewers) t.join();
  EXPECT_EQ(complete.load(), 100);
}

TEST_F(RecorderTest, RecordingNamesFromClientsAreChecked) {
  TestServer server(Recording(dir_));
  WriteFile(dir_ + "/../outside.umwrec", "x");
  auto channel =
      grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials());
  auto stub = v1::RecordingService::NewStub(channel);
  for (const char* name : {"../outside.umwrec", "/etc/passwd", ""}) {
    grpc::ClientContext ctx;
    client::SetDeadline(&ctx, absl::Seconds(10));
    v1::StreamRecordingRequest req;
    req.set_name(name);
    auto stream = stub->StreamRecording(&ctx, req);
    v1::StreamRecordingResponse msg;
    EXPECT_FALSE(stream->Read(&msg));
    EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::INVALID_ARGUMENT)
        << name;
  }
  grpc::ClientContext ctx;
  client::SetDeadline(&ctx, absl::Seconds(10));
  v1::StreamRecordingRequest req;
  req.set_name("s-9999-000000.umwrec");
  auto stream = stub->StreamRecording(&ctx, req);
  v1::StreamRecordingResponse msg;
  EXPECT_FALSE(stream->Read(&msg));
  const grpc::Status missing = stream->Finish();
  EXPECT_EQ(missing.error_code(), grpc::StatusCode::NOT_FOUND);
  // The recording is named; the server's file system is not.
  EXPECT_NE(missing.error_message().find("s-9999-000000.umwrec"),
            std::string::npos)
      << missing.error_message();
  EXPECT_EQ(missing.error_message().find(dir_), std::string::npos)
      << missing.error_message();
  EXPECT_EQ(missing.error_message().find('/'), std::string::npos)
      << missing.error_message();

  // A damaged file in the directory is listed with its error, which names
  // the recording, not its path.
  WriteFile(dir_ + "/junk.umwrec", "not a recording");
  grpc::ClientContext list_ctx;
  client::SetDeadline(&list_ctx, absl::Seconds(10));
  v1::ListRecordingsResponse list;
  ASSERT_TRUE(
      stub->ListRecordings(&list_ctx, v1::ListRecordingsRequest(), &list).ok());
  ASSERT_EQ(list.recordings_size(), 1);
  EXPECT_EQ(list.recordings(0).name(), "junk.umwrec");
  EXPECT_NE(list.recordings(0).error().find("not an Umwelt recording"),
            std::string::npos);
  EXPECT_EQ(list.recordings(0).error().find(dir_), std::string::npos)
      << list.recordings(0).error();
  EXPECT_NE(list.recordings(0).error().find("recording junk.umwrec"),
            std::string::npos)
      << list.recordings(0).error();

  // So does an unreadable one streamed.
  grpc::ClientContext junk_ctx;
  client::SetDeadline(&junk_ctx, absl::Seconds(10));
  req.set_name("junk.umwrec");
  auto junk = stub->StreamRecording(&junk_ctx, req);
  EXPECT_FALSE(junk->Read(&msg));
  const grpc::Status bad = junk->Finish();
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(bad.error_message().find(dir_), std::string::npos)
      << bad.error_message();
}

TEST(RecorderOff, AServerWithoutRecordingSaysSo) {
  TestServer server;
  auto info = server.Create(TwoAgentConfig(10));
  EXPECT_EQ(info.recording().state(), v1::RecordingStatus::STATE_OFF);
  auto channel =
      grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials());
  auto stub = v1::RecordingService::NewStub(channel);
  grpc::ClientContext ctx;
  client::SetDeadline(&ctx, absl::Seconds(10));
  v1::ListRecordingsResponse list;
  EXPECT_EQ(stub->ListRecordings(&ctx, v1::ListRecordingsRequest(), &list)
                .error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);
}

// A file whose every write takes `delay`.
class SlowSink final : public Sink {
 public:
  SlowSink(std::unique_ptr<Sink> inner, absl::Duration delay)
      : inner_(std::move(inner)), delay_(delay) {}
  absl::Status Append(absl::string_view data) override {
    absl::SleepFor(delay_);
    return inner_->Append(data);
  }
  absl::Status Flush() override { return inner_->Flush(); }

 private:
  std::unique_ptr<Sink> inner_;
  absl::Duration delay_;
};

// Files whose every write takes 20 ms while *slow holds (always, without
// `slow`).
std::function<absl::StatusOr<std::unique_ptr<Sink>>(const std::string&)>
SlowFiles(std::shared_ptr<std::atomic<bool>> slow = nullptr) {
  return
      [slow](const std::string& path) -> absl::StatusOr<std::unique_ptr<Sink>> {
        auto file = CreateSinkFile(path);
        if (!file.ok()) return file.status();
        if (slow && !*slow) return file;
        return std::unique_ptr<Sink>(
            new SlowSink(*std::move(file), absl::Milliseconds(20)));
      };
}

TEST_F(RecorderTest, ADiskThatCannotKeepUpNeverSlowsTheSession) {
  service::ServerConfig config;
  service::RecorderOptions options;
  options.dir = dir_;
  options.queue_entries = 32;
  options.create_file = SlowFiles();
  auto recorder = service::Recorder::Open(options);
  ASSERT_TRUE(recorder.ok());
  config.registry.recorder = *recorder;
  TestServer server(std::move(config));
  auto info = server.Create(TwoAgentConfig(400));
  auto session = *server.server().registry().Get(info.session_id());
  auto agents = JoinTwo(*session);
  const absl::Time start = absl::Now();
  Play(*session, agents, 0, 400, 6);
  const absl::Duration played = absl::Now() - start;
  // 400 ticks write ~1200 entries; at 20 ms each a session waiting for
  // its recorder would take 24 s.
  EXPECT_LT(played, absl::Seconds(3));
  EXPECT_EQ(session->Info().tick(), 400u);
  WaitForRecording(*session, v1::RecordingStatus::STATE_FELL_BEHIND);
  // The file ends with the recorder's own end, once everything queued is
  // written.
  const std::string path = dir_ + "/" + session->Info().recording().name();
  const absl::Time deadline = absl::Now() + absl::Seconds(20);
  std::optional<v1::RecordingEnd> end;
  uint64_t checked = 0;
  while (!end && absl::Now() < deadline) {
    absl::SleepFor(absl::Milliseconds(50));
    auto reader = RecordingReader::OpenFile(path);
    if (!reader.ok()) continue;
    auto sim = Resimulator::Create((*reader)->header());
    ASSERT_TRUE(sim.ok());
    v1::RecordingEntry e;
    while ((*reader)->Next(&e)) {
      ASSERT_TRUE((*sim)->Apply(e).ok());
      if (e.has_end()) end = e.end();
    }
    ASSERT_FALSE((*sim)->divergence());
    checked = (*sim)->ticks_checked();
  }
  ASSERT_TRUE(end);
  EXPECT_EQ(end->status(), v1::EPISODE_STATUS_RUNNING);
  EXPECT_NE(end->message().find("the disk did not keep up"), std::string::npos);
  EXPECT_GT(checked, 0u);
  EXPECT_LT(checked, 400u);
  // The status catches up once the writer has counted its last batch.
  while (session->Info().recording().ticks_written() != checked &&
         absl::Now() < deadline) {
    absl::SleepFor(absl::Milliseconds(5));
  }
  EXPECT_EQ(session->Info().recording().ticks_written(), checked);
}

// Many sessions over a slow disk: each queue stays far below its own
// bound, but all of them together reach the total one, and the recordings
// that would pass it fall behind. Once the writer has caught up, a new
// session is recorded whole: what was written is no longer counted.
TEST_F(RecorderTest, AllTheQueuesTogetherAreBounded) {
  service::ServerConfig config;
  service::RecorderOptions options;
  options.dir = dir_;
  options.queue_entries = 100000;
  options.total_queue_entries = 64;
  auto slow = std::make_shared<std::atomic<bool>>(true);
  options.create_file = SlowFiles(slow);
  auto recorder = service::Recorder::Open(options);
  ASSERT_TRUE(recorder.ok());
  config.registry.recorder = *recorder;
  TestServer server(std::move(config));
  std::vector<std::shared_ptr<service::Session>> sessions;
  for (int i = 0; i < 3; ++i) {
    auto info = server.Create(TwoAgentConfig(200));
    sessions.push_back(*server.server().registry().Get(info.session_id()));
  }
  std::vector<std::vector<v1::JoinResponse>> agents;
  for (auto& s : sessions) agents.push_back(JoinTwo(*s));
  for (size_t i = 0; i < sessions.size(); ++i) {
    Play(*sessions[i], agents[i], 0, 200, 6);
  }
  for (auto& s : sessions) {
    WaitForRecording(*s, v1::RecordingStatus::STATE_FELL_BEHIND);
    EXPECT_NE(s->Info().recording().message().find("of all sessions"),
              std::string::npos)
        << s->Info().recording().message();
  }
  // The writer catches up: every file ends with the recorder's own end.
  for (auto& s : sessions) {
    const std::string path = dir_ + "/" + s->Info().recording().name();
    const absl::Time deadline = absl::Now() + absl::Seconds(30);
    bool ended = false;
    while (!ended && absl::Now() < deadline) {
      absl::SleepFor(absl::Milliseconds(50));
      auto reader = RecordingReader::OpenFile(path);
      if (!reader.ok()) continue;
      v1::RecordingEntry e;
      while ((*reader)->Next(&e)) ended = ended || e.has_end();
    }
    ASSERT_TRUE(ended) << path;
  }
  *slow = false;
  auto info = server.Create(TwoAgentConfig(100));
  auto fresh = *server.server().registry().Get(info.session_id());
  auto fresh_agents = JoinTwo(*fresh);
  // Slowly enough for a fast disk: at most a few entries wait at once.
  for (uint64_t t = 0; t < 100; t += 5) {
    Play(*fresh, fresh_agents, t, 5, 6);
    absl::SleepFor(absl::Milliseconds(5));
  }
  WaitForRecording(*fresh, v1::RecordingStatus::STATE_COMPLETE);
  EXPECT_EQ(fresh->Info().recording().ticks_written(), 100u);
}

// Rewrites a recording with `change` applied to every entry.
std::string Rewrite(const std::string& path, const std::string& out_path,
                    const std::function<void(v1::RecordingEntry&)>& change) {
  auto reader = RecordingReader::OpenFile(path);
  EXPECT_TRUE(reader.ok());
  auto sink = CreateSinkFile(out_path);
  EXPECT_TRUE(sink.ok());
  auto writer = RecordingWriter::Create(*std::move(sink), (*reader)->header());
  EXPECT_TRUE(writer.ok());
  v1::RecordingEntry e;
  while ((*reader)->Next(&e)) {
    change(e);
    EXPECT_TRUE((*writer)->Append(e).ok());
  }
  EXPECT_TRUE((*writer)->Flush().ok());
  return out_path;
}

class CommandsTest : public RecorderTest {
 protected:
  // A complete recording of a 120-tick two-agent session.
  std::string Record(uint64_t ticks = 120) {
    TestServer server(Recording(dir_));
    auto info = server.Create(TwoAgentConfig(ticks));
    auto session = *server.server().registry().Get(info.session_id());
    auto agents = JoinTwo(*session);
    Play(*session, agents, 0, ticks, 5, &chosen_);
    WaitForRecording(*session, v1::RecordingStatus::STATE_COMPLETE);
    return dir_ + "/" + session->Info().recording().name();
  }
  std::vector<std::vector<v1::ExperimentType>> chosen_;
};

TEST_F(CommandsTest, VerifyPassesAnUntouchedRecordingAndFindsAChangedInput) {
  const std::string path = Record();
  RunResult ok = RunCli({"verify", path});
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_NE(ok.out.find("120 ticks re-simulated (0 to 119), every state hash "
                        "identical"),
            std::string::npos)
      << ok.out;

  // Agent-1 turns left instead of whatever it did at tick 37: the body's
  // heading (at least) differs from then on.
  const std::string changed =
      Rewrite(path, dir_ + "/changed.umwrec", [](v1::RecordingEntry& e) {
        if (e.has_inputs() && e.inputs().tick() == 37) {
          auto* in = e.mutable_inputs()->mutable_inputs(0);
          in->set_experiment(in->experiment() == v1::EXPERIMENT_TYPE_TURN_LEFT
                                 ? v1::EXPERIMENT_TYPE_TURN_RIGHT
                                 : v1::EXPERIMENT_TYPE_TURN_LEFT);
        }
      });
  RunResult bad = RunCli({"verify", changed});
  EXPECT_EQ(bad.exit_code, 1) << bad.out << bad.err;
  EXPECT_NE(bad.out.find("diverges at tick 37"), std::string::npos) << bad.out;

  // A changed recorded hash is found the same way.
  const std::string hashed =
      Rewrite(path, dir_ + "/hashed.umwrec", [](v1::RecordingEntry& e) {
        if (e.has_tick() && e.tick().tick() == 90) {
          e.mutable_tick()->set_state_hash(e.tick().state_hash() ^ 1);
        }
      });
  bad = RunCli({"verify", hashed});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.out.find("diverges at tick 90"), std::string::npos) << bad.out;
}

TEST_F(CommandsTest, VerifyAndReplayOnDamagedFiles) {
  const std::string path = Record();
  const std::string whole = ReadFile(path);

  // Mid-file corruption: an error naming the byte offset (exit 2), and
  // replay --salvage reads on.
  std::string damaged = whole;
  damaged[whole.size() / 2] ^= 0x20;
  WriteFile(dir_ + "/damaged.umwrec", damaged);
  RunResult r = RunCli({"verify", dir_ + "/damaged.umwrec"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("byte offset "), std::string::npos) << r.err;
  r = RunCli({"replay", "--summary", dir_ + "/damaged.umwrec"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("byte offset "), std::string::npos) << r.err;
  r = RunCli({"replay", "--summary", "--salvage", dir_ + "/damaged.umwrec"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("skipped bytes"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("complete    no"), std::string::npos) << r.out;

  // A torn tail: a warning, and everything before it verifies.
  WriteFile(dir_ + "/torn.umwrec", whole.substr(0, whole.size() - 5));
  r = RunCli({"verify", dir_ + "/torn.umwrec"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("warning"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("ends inside a record at byte offset"),
            std::string::npos)
      << r.err;

  // Not a recording, a missing file, a newer format: exit 2.
  WriteFile(dir_ + "/text.umwrec", "hello\n");
  r = RunCli({"verify", dir_ + "/text.umwrec"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("not an Umwelt recording"), std::string::npos);
  r = RunCli({"verify", dir_ + "/missing.umwrec"});
  EXPECT_EQ(r.exit_code, 2);
  std::string newer;
  {
    StringSink sink(&newer);
    log::Writer w(&sink);
    ASSERT_TRUE(w.AddRecord(Preamble(7)).ok());
  }
  WriteFile(dir_ + "/newer.umwrec", newer);
  r = RunCli({"replay", "--summary", dir_ + "/newer.umwrec"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("format version 7"), std::string::npos) << r.err;
}

TEST_F(CommandsTest, ReplayShowsSummarisesAndExports) {
  const std::string path = Record();
  RunResult r = RunCli({"replay", "--summary", path});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("seed        11"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("agents      2"), std::string::npos);
  EXPECT_NE(r.out.find("ticks       120 (0 to 119)"), std::string::npos);
  EXPECT_NE(r.out.find("complete    yes: TRUNCATED at tick 120"),
            std::string::npos)
      << r.out;

  r = RunCli({"replay", "--export", "jsonl", "--from-tick", "10", "--to-tick",
              "19", path});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto lines = client::testing::Lines(r.out);
  ASSERT_EQ(lines.size(), 10u);
  for (size_t i = 0; i < lines.size(); ++i) {
    v1::Tick tick;
    ASSERT_TRUE(
        google::protobuf::util::JsonStringToMessage(lines[i], &tick).ok())
        << lines[i];
    EXPECT_EQ(tick.tick(), 10 + i);
    EXPECT_EQ(tick.events_size(), 2);
  }

  // The lines view, as watch prints them: from the keyframe at 25.
  r = RunCli({"replay", "--from-tick", "30", "--to-tick", "40", path});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  lines = client::testing::Lines(r.out);
  ASSERT_GE(lines.size(), 3u);
  EXPECT_TRUE(absl::StartsWith(lines[0], "keyframe 25")) << lines[0];
  EXPECT_TRUE(absl::StartsWith(lines[1], "tick 25 ")) << lines[1];
  EXPECT_TRUE(absl::StartsWith(lines[lines.size() - 2], "tick 40 "));
  EXPECT_EQ(lines.back(), "replay stopped after tick 40 (--to-tick)");

  // --speed paces the ticks: 5 ticks at 50 per second take ≥ 80 ms.
  const absl::Time start = absl::Now();
  r = RunCli({"replay", "--speed", "50", "--to-tick", "4", path});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_GE(absl::Now() - start, absl::Milliseconds(80));
}

TEST_F(CommandsTest, AForkFedTheRecordedInputsReproducesTheOriginal) {
  const std::string path = Record(120);
  TestServer server(Recording(dir_ + "/forks"));
  const uint64_t fork_tick = 37;
  RunResult r = RunCli({"--server", server.address(), "fork", path, "--at-tick",
                        absl::StrCat(fork_tick)});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string id = client::testing::Lines(r.out)[0];
  auto session = server.server().registry().Get(id);
  ASSERT_TRUE(session.ok()) << r.out;
  EXPECT_EQ((*session)->Info().status(), v1::EPISODE_STATUS_WAITING);
  EXPECT_EQ((*session)->Info().tick(), fork_tick);

  // A body that does not match is refused; the recorded ones are taken
  // over in order.
  v1::JoinRequest j;
  j.set_session_id(id);
  j.mutable_body()->mutable_scoped()->set_scope(99);
  auto wrong = (*session)->Join(j);
  EXPECT_EQ(wrong.status().code(), absl::StatusCode::kInvalidArgument);
  auto agents = JoinTwo(**session);
  EXPECT_EQ(agents[0].agent_id(), "agent-1");
  EXPECT_EQ(agents[1].agent_id(), "agent-2");
  EXPECT_EQ(agents[0].next_tick(), fork_tick);
  EXPECT_EQ((*session)->Info().status(), v1::EPISODE_STATUS_RUNNING);

  // Feed the recorded inputs from the fork's tick on.
  auto original = RecordingReader::OpenFile(path);
  ASSERT_TRUE(original.ok());
  std::map<uint64_t, uint64_t> hashes;
  std::map<uint64_t, v1::TickInputs> inputs;
  v1::RecordingEntry e;
  while ((*original)->Next(&e)) {
    if (e.has_tick()) hashes[e.tick().tick()] = e.tick().state_hash();
    if (e.has_inputs()) inputs[e.inputs().tick()] = e.inputs();
  }
  for (uint64_t t = fork_tick; t < 120; ++t) {
    for (size_t i = 0; i < agents.size(); ++i) {
      v1::Experiment ex;
      ex.set_session_id(id);
      ex.set_agent_id(agents[i].agent_id());
      ex.set_agent_token(agents[i].agent_token());
      ex.set_tick(t);
      ex.set_seq(t + 1);
      ex.set_experiment(inputs[t].inputs(static_cast<int>(i)).experiment());
      (*session)->Submit(ex, [](absl::StatusOr<const v1::Result*> res) {
        ASSERT_TRUE(res.ok()) << res.status();
      });
    }
  }
  EXPECT_EQ((*session)->Info().status(), v1::EPISODE_STATUS_TRUNCATED);
  auto live = server.StreamAll(id, fork_tick);
  uint64_t compared = 0;
  for (const auto& m : live) {
    if (!m.has_tick()) continue;
    EXPECT_EQ(m.tick().state_hash(), hashes[m.tick().tick()])
        << "tick " << m.tick().tick();
    ++compared;
  }
  EXPECT_EQ(compared, 120 - fork_tick);

  // The fork's own recording starts from the forked state and verifies.
  WaitForRecording(**session, v1::RecordingStatus::STATE_COMPLETE);
  const std::string fork_file =
      dir_ + "/forks/" + (*session)->Info().recording().name();
  r = RunCli({"verify", fork_file});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find(absl::StrCat(120 - fork_tick, " ticks re-simulated (",
                                    fork_tick, " to 119)")),
            std::string::npos)
      << r.out;

  // From the very start: the bodies of the agents that joined at tick 0.
  r = RunCli({"--server", server.address(), "fork", path, "--at-tick", "0"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto first = server.server().registry().Get(client::testing::Lines(r.out)[0]);
  ASSERT_TRUE(first.ok());
  EXPECT_EQ((*first)->Info().agents_size(), 2);
  EXPECT_EQ((*first)->Info().tick(), 0u);

  // Ticks the recording does not hold.
  r = RunCli({"--server", server.address(), "fork", path, "--at-tick", "120"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("tick limit"), std::string::npos) << r.err;
}

// A keyframe published by a live session (StreamTicks) restores the world
// exactly, enactive body included: the fork's first keyframe has the
// source's hash, and the same experiments give the same tick hashes.
// A state that does not hash to its state_hash is refused.
TEST(ForkFromKeyframe, AStreamedKeyframeForksASessionThatContinuesIdentically) {
  TestServer server;
  const uint64_t ticks = 120, fork_tick = 50;
  auto info = server.Create(TwoAgentConfig(ticks));
  auto source = *server.server().registry().Get(info.session_id());
  auto agents = JoinTwo(*source);  // agent-1 enactive, agent-2 scoped
  std::vector<std::vector<v1::ExperimentType>> chosen;
  Play(*source, agents, 0, ticks, 5, &chosen);
  ASSERT_TRUE(source->ended());
  std::map<uint64_t, uint64_t> hashes;
  for (const auto& m : server.StreamAll(source->id(), 0)) {
    if (m.has_tick()) hashes[m.tick().tick()] = m.tick().state_hash();
  }
  const auto from = server.StreamAll(source->id(), fork_tick);
  ASSERT_TRUE(!from.empty() && from[0].has_keyframe());
  const v1::Keyframe kf = from[0].keyframe();
  ASSERT_EQ(kf.tick(), fork_tick);
  // The enactive body's internal reward sum travels in reward_sum.
  EXPECT_EQ(kf.bodies(0).score().reward(), 0.0);
  ASSERT_TRUE(kf.bodies(0).has_reward_sum());
  EXPECT_NE(kf.bodies(0).reward_sum(), 0.0);

  v1::ForkSessionRequest req;
  *req.mutable_config() = info.config();
  *req.mutable_state() = kf;
  auto fork = server.server().registry().Fork(req);
  ASSERT_TRUE(fork.ok()) << fork.status();
  EXPECT_EQ(server.CurrentKeyframe((*fork)->id()).state_hash(),
            kf.state_hash());
  auto forked = JoinTwo(**fork);
  for (uint64_t t = fork_tick; t < ticks; ++t) {
    for (size_t i = 0; i < forked.size(); ++i) {
      (*fork)->Submit(Exp(forked[i], t, t + 1, chosen[t][i]),
                      [](absl::StatusOr<const v1::Result*> r) {
                        ASSERT_TRUE(r.ok()) << r.status();
                      });
    }
  }
  ASSERT_TRUE((*fork)->ended());
  uint64_t compared = 0;
  for (const auto& m : server.StreamAll((*fork)->id(), fork_tick)) {
    if (!m.has_tick()) continue;
    EXPECT_EQ(m.tick().state_hash(), hashes[m.tick().tick()])
        << "tick " << m.tick().tick();
    ++compared;
  }
  EXPECT_EQ(compared, ticks - fork_tick);

  // What the hash covers, changed or missing: refused, naming state_hash.
  auto refused = [&](v1::Keyframe state) {
    *req.mutable_state() = std::move(state);
    auto r = server.server().registry().Fork(req);
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument)
        << r.status();
    EXPECT_NE(r.status().message().find("state_hash"), std::string::npos)
        << r.status();
  };
  v1::Keyframe old_style = kf;  // as keyframes were before reward_sum
  old_style.mutable_bodies(0)->clear_reward_sum();
  refused(old_style);
  v1::Keyframe moved = kf;
  moved.mutable_bodies(1)->mutable_score()->set_food(
      kf.bodies(1).score().food() + 1);
  refused(moved);
  v1::Keyframe other_rng = kf;
  other_rng.set_rng_state(0, kf.rng_state(0) ^ 1);
  refused(other_rng);
}

// ForkSession makes a session, so it meets the same limits and drain as
// CreateSession: RESOURCE_EXHAUSTED at max_sessions, UNAVAILABLE while the
// server drains.
TEST(ForkFromKeyframe, ForkingAtTheSessionLimitOrWhileDrainingIsRefused) {
  service::ServerConfig config;
  config.registry.limits.max_sessions = 1;
  TestServer server(config);
  auto info = server.Create(TwoAgentConfig(50));  // the one session
  JoinTwo(**server.server().registry().Get(info.session_id()));
  v1::ForkSessionRequest req;
  *req.mutable_config() = info.config();
  *req.mutable_state() = server.CurrentKeyframe(info.session_id());
  auto channel =
      grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials());
  auto stub = v1::RecordingService::NewStub(channel);
  auto fork = [&] {
    grpc::ClientContext ctx;
    client::SetDeadline(&ctx, absl::Seconds(10));
    v1::ForkSessionResponse resp;
    return stub->ForkSession(&ctx, req, &resp);
  };
  grpc::Status full = fork();
  EXPECT_EQ(full.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED)
      << full.error_message();
  EXPECT_NE(full.error_message().find("max_sessions=1"), std::string::npos)
      << full.error_message();

  // Once the running session is closed there is room again.
  (*server.server().registry().Get(info.session_id()))->Close("test");
  grpc::Status room = fork();
  EXPECT_TRUE(room.ok()) << room.error_message();
  (*server.server().registry().List().back()).Close("test");

  server.server().StartDrain();
  grpc::Status draining = fork();
  EXPECT_EQ(draining.error_code(), grpc::StatusCode::UNAVAILABLE)
      << draining.error_message();
  EXPECT_NE(draining.error_message().find("draining"), std::string::npos)
      << draining.error_message();
}

// The real recordings kept in fuzz/corpus, made by earlier versions of the
// server, still verify: a cheap check that the format and the world's
// rules stay compatible across versions. (A torn one verifies up to its
// last whole record, with a warning.)
TEST(Corpus, EveryRecordingInTheFuzzCorpusVerifies) {
  DIR* dir = opendir(UMWELT_FUZZ_CORPUS);
  ASSERT_NE(dir, nullptr) << UMWELT_FUZZ_CORPUS;
  std::vector<std::string> files;
  while (dirent* e = readdir(dir)) {
    const std::string name = e->d_name;
    if (absl::EndsWith(name, ".umwrec")) files.push_back(name);
  }
  closedir(dir);
  ASSERT_FALSE(files.empty());
  for (const std::string& name : files) {
    const std::string path = absl::StrCat(UMWELT_FUZZ_CORPUS, "/", name);
    RunResult r = RunCli({"verify", path});
    EXPECT_EQ(r.exit_code, 0) << name << ": " << r.err << r.out;
    EXPECT_NE(r.out.find("ticks re-simulated"), std::string::npos)
        << name << ": " << r.out;
    EXPECT_EQ(r.out.find("diverge"), std::string::npos)
        << name << ": " << r.out;
  }
}

TEST_F(CommandsTest, APythonScriptReadsARecordingWithItsEmbeddedSchema) {
  const std::string path = Record(60);
  auto reader = RecordingReader::OpenFile(path);
  ASSERT_TRUE(reader.ok());
  v1::RecordingEntry e;
  uint64_t last_hash = 0;
  while ((*reader)->Next(&e)) {
    if (e.has_tick()) last_hash = e.tick().state_hash();
  }
  auto py = Subprocess::Start({"/usr/bin/python3", READ_RECORDING_PY, path});
  RunResult r = py->Wait(absl::Seconds(60));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("session " + (*reader)->header().session_id()),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("ticks 60"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(absl::StrCat("last state_hash ", last_hash)),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("complete yes"), std::string::npos) << r.out;
}

// ---------------------------------------------------------------------------
// A real server process: its flags, and killed mid-session.

TEST_F(RecorderTest, TheServerRefusesARecordDirItCannotMake) {
  const std::string file = dir_ + "/a-file";
  WriteFile(file, "x");
  auto server =
      Subprocess::Start({UMWELT_SERVER_PATH, "--listen", "127.0.0.1:0",
                         "--record-dir", file + "/recordings"});
  RunResult r = server->Wait(absl::Seconds(20));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("cannot create the record directory"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("--no-record"), std::string::npos) << r.err;

  server = Subprocess::Start(
      {UMWELT_SERVER_PATH, "--no-record", "--record-dir", dir_});
  r = server->Wait(absl::Seconds(20));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("--record-dir excludes --no-record"), std::string::npos)
      << r.err;
}

TEST_F(RecorderTest, AServerKilledMidSessionLeavesAReadableVerifiablePrefix) {
  auto server = Subprocess::Start(
      {UMWELT_SERVER_PATH, "--listen", "127.0.0.1:0", "--record-dir", dir_});
  std::string address;
  const absl::Time deadline = absl::Now() + absl::Seconds(20);
  while (address.empty() && absl::Now() < deadline) {
    const std::string out = server->OutputSoFar();
    if (auto nl = out.find('\n'); nl != std::string::npos) {
      address = out.substr(std::string("listening on ").size(),
                           nl - std::string("listening on ").size());
    }
    absl::SleepFor(absl::Milliseconds(10));
  }
  ASSERT_FALSE(address.empty());
  RunResult created =
      RunCli({"--server", address, "session", "create", "--agents", "2",
              "--ticks", "1000000", "--seed", "4"});
  ASSERT_EQ(created.exit_code, 0) << created.err;
  const std::string id = client::testing::Lines(created.out)[0];
  auto el =
      Subprocess::Start({UMWELT_EL_PATH, "--server", address, "--session", id});
  auto rl = Subprocess::Start(
      {UMWELT_RL_PATH, "--server", address, "--session", id, "--scope", "4"});
  // Let it run a few hundred ticks.
  const std::string path = dir_ + "/" + id + ".umwrec";
  while (absl::Now() < deadline) {
    struct stat st {};
    if (stat(path.c_str(), &st) == 0 && st.st_size > 100000) break;
    absl::SleepFor(absl::Milliseconds(20));
  }
  ASSERT_EQ(kill(server->pid(), SIGKILL), 0);
  server->Wait(absl::Seconds(10));
  el.reset();
  rl.reset();

  RunResult summary = RunCli({"replay", "--summary", path});
  ASSERT_EQ(summary.exit_code, 0) << summary.err;
  EXPECT_NE(summary.out.find("agents      2"), std::string::npos)
      << summary.out;
  EXPECT_NE(summary.out.find("complete    no"), std::string::npos)
      << summary.out;
  RunResult verify = RunCli({"verify", path});
  EXPECT_EQ(verify.exit_code, 0) << verify.out << verify.err;
  EXPECT_NE(verify.out.find("every state hash identical"), std::string::npos);
  // "PATH: N ticks re-simulated (0 to N-1), …"
  const uint64_t ticks =
      std::strtoull(verify.out.c_str() + path.size() + 2, nullptr, 10);
  EXPECT_GT(ticks, 100u);
}

}  // namespace
}  // namespace umwelt::record
