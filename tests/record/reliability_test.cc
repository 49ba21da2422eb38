// The recorder and RecordingService under stress and faults: many
// StreamRecording calls from several clients at once (streams read to the
// end, resumed from a tick, abandoned midway), the --record-sync policies,
// and a disk that fills up while a session is recorded.
#include <sys/mount.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <iostream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "client/connection.h"
#include "grpcpp/create_channel.h"
#include "gtest/gtest.h"
#include "server/record/file.h"
#include "server/record/recording.h"
#include "server/service/recorder.h"
#include "tests/client/test_support.h"
#include "tests/server/test_support.h"
#include "umwelt/v1/recording.grpc.pb.h"

namespace umwelt::record {
namespace {

using client::testing::TestServer;

std::string MakeTempDir() {
  std::string tmpl =
      absl::StrCat(::testing::TempDir(), "/reliability_test_XXXXXX");
  char* dir = mkdtemp(tmpl.data());
  EXPECT_NE(dir, nullptr);
  return tmpl;
}

void WaitForRecordingEnd(service::Session& s) {
  const absl::Time deadline = absl::Now() + absl::Seconds(30);
  while (s.Info().recording().state() == v1::RecordingStatus::STATE_RECORDING &&
         absl::Now() < deadline) {
    absl::SleepFor(absl::Milliseconds(5));
  }
}

std::vector<v1::JoinResponse> JoinTwo(service::Session& session) {
  std::vector<v1::JoinResponse> agents;
  for (int i = 0; i < 2; ++i) {
    v1::JoinRequest j;
    j.set_session_id(session.id());
    if (i == 1) j.mutable_body()->mutable_scoped()->set_scope(3);
    auto a = session.Join(j);
    EXPECT_TRUE(a.ok()) << a.status();
    agents.push_back(*a);
  }
  return agents;
}

// Plays ticks [0, ticks) of a two-agent session; each experiment's result
// is counted in *answered when given.
void Play(service::Session& session,
          const std::vector<v1::JoinResponse>& agents, uint64_t ticks,
          std::atomic<uint64_t>* answered = nullptr) {
  for (uint64_t t = 0; t < ticks; ++t) {
    for (const auto& a : agents) {
      const v1::Experiment e =
          service::Exp(a, t, t + 1,
                       t % 4 == 3 ? v1::EXPERIMENT_TYPE_TURN_LEFT
                                  : v1::EXPERIMENT_TYPE_STEP);
      session.Submit(e, [answered](absl::StatusOr<const v1::Result*> r) {
        EXPECT_TRUE(r.ok()) << r.status();
        if (answered != nullptr && r.ok()) ++*answered;
      });
    }
  }
}

v1::SessionConfig TwoAgentConfig(uint64_t ticks) {
  v1::SessionConfig c;
  c.set_seed(11);
  c.set_tick_limit(ticks);
  c.set_agents(2);
  c.set_keyframe_interval(25);
  return c;
}

// Every entry of a recording file; fails the test on a read error.
struct FileSummary {
  uint64_t ticks = 0;
  bool ended = false;
  std::optional<std::string> warning;
  absl::Status status;
};
FileSummary Summarise(const std::string& path) {
  FileSummary s;
  auto reader = RecordingReader::OpenFile(path);
  if (!reader.ok()) {
    s.status = reader.status();
    return s;
  }
  v1::RecordingEntry e;
  while ((*reader)->Next(&e)) {
    if (e.has_tick()) ++s.ticks;
    if (e.has_end()) s.ended = true;
  }
  s.status = (*reader)->status();
  s.warning = (*reader)->warning();
  return s;
}

// ---------------------------------------------------------------------------
// StreamRecording under stress.

// 1 000 StreamRecording calls from 8 clients (a channel each) at once, of
// three kinds: read to the end, resumed from a tick, and abandoned after a
// few messages (the client cancels). Every call ends within its deadline
// with the status its kind implies. Bounded: each call has a 30 s
// deadline, the test CTest's timeout.
TEST(StreamRecordingStress, AThousandStreamsFromEightClientsAllEnd) {
  const std::string dir = MakeTempDir();
  service::ServerConfig config;
  config.record.dir = dir;
  TestServer server(std::move(config));
  auto info = server.Create(TwoAgentConfig(60));
  auto session = *server.server().registry().Get(info.session_id());
  Play(*session, JoinTwo(*session), 60);
  WaitForRecordingEnd(*session);
  ASSERT_EQ(session->Info().recording().state(),
            v1::RecordingStatus::STATE_COMPLETE);
  const std::string name = session->Info().recording().name();

  constexpr int kClients = 8;
  constexpr int kStreamsPerClient = 125;
  std::atomic<int> whole{0}, resumed{0}, abandoned{0}, wrong{0};
  const absl::Time start = absl::Now();
  std::vector<std::thread> clients;
  for (int c = 0; c < kClients; ++c) {
    clients.emplace_back([&, c] {
      grpc::ChannelArguments args;
      args.SetInt("umwelt.client", c);  // a connection of its own
      auto channel = grpc::CreateCustomChannel(
          server.address(), grpc::InsecureChannelCredentials(), args);
      auto stub = v1::RecordingService::NewStub(channel);
      for (int i = 0; i < kStreamsPerClient; ++i) {
        const int kind = (c + i) % 3;
        grpc::ClientContext ctx;
        client::SetDeadline(&ctx, absl::Seconds(30));
        v1::StreamRecordingRequest req;
        req.set_name(name);
        if (kind == 1) req.set_from_tick(30);
        auto stream = stub->StreamRecording(&ctx, req);
        v1::StreamRecordingResponse msg;
        int n = 0;
        bool end = false;
        while (stream->Read(&msg)) {
          ++n;
          end = msg.has_end();
          if (kind == 2 && n == 3) ctx.TryCancel();
        }
        const grpc::Status s = stream->Finish();
        bool ok = false;
        switch (kind) {
          case 0:  // ticks 0…59, keyframes 0, 25, 50, 60, the end
            ok = s.ok() && n == 60 + 4 + 1 && end;
            if (ok) ++whole;
            break;
          case 1:  // keyframe 25, ticks 25…59, keyframes 50, 60, the end
            ok = s.ok() && n == 1 + 35 + 2 + 1 && end;
            if (ok) ++resumed;
            break;
          case 2:  // cancelled (or it was over before the cancel arrived)
            ok = (s.error_code() == grpc::StatusCode::CANCELLED && !end) ||
                 (s.ok() && end && n == 60 + 4 + 1);
            if (ok) ++abandoned;
            break;
        }
        if (!ok) {
          ++wrong;
          ADD_FAILURE() << "client " << c << " stream " << i << " kind " << kind
                        << ": " << n << " messages, status " << s.error_code()
                        << " " << s.error_message();
        }
      }
    });
  }
  for (auto& t : clients) t.join();
  const absl::Duration took = absl::Now() - start;
  std::cout << "1000 StreamRecording calls: " << whole << " whole, " << resumed
            << " resumed, " << abandoned << " abandoned, " << wrong
            << " wrong, in " << took << "\n";
  EXPECT_EQ(wrong.load(), 0);
  EXPECT_EQ(whole + resumed + abandoned, kClients * kStreamsPerClient);
}

// ---------------------------------------------------------------------------
// --record-sync.

// A file that counts its syncs.
class CountingSink final : public Sink {
 public:
  CountingSink(std::unique_ptr<Sink> inner, std::atomic<int>* syncs)
      : inner_(std::move(inner)), syncs_(syncs) {}
  absl::Status Append(absl::string_view data) override {
    return inner_->Append(data);
  }
  absl::Status Flush() override { return inner_->Flush(); }
  absl::Status Sync() override {
    ++*syncs_;
    return inner_->Sync();
  }

 private:
  std::unique_ptr<Sink> inner_;
  std::atomic<int>* syncs_;
};

int SyncsFor(const std::string& policy, uint64_t ticks) {
  auto every = service::ParseRecordSync(policy);
  EXPECT_TRUE(every.ok()) << every.status();
  std::atomic<int> syncs{0};
  service::RecorderOptions options;
  options.dir = MakeTempDir();
  options.sync_every_ticks = *every;
  options.create_file =
      [&syncs](
          const std::string& path) -> absl::StatusOr<std::unique_ptr<Sink>> {
    auto file = CreateSinkFile(path);
    if (!file.ok()) return file.status();
    return std::unique_ptr<Sink>(new CountingSink(*std::move(file), &syncs));
  };
  auto recorder = service::Recorder::Open(options);
  EXPECT_TRUE(recorder.ok()) << recorder.status();
  service::ServerConfig config;
  config.registry.recorder = *recorder;
  {
    TestServer server(std::move(config));
    auto info = server.Create(TwoAgentConfig(ticks));
    auto session = *server.server().registry().Get(info.session_id());
    auto agents = JoinTwo(*session);
    // In bursts of 10 ticks, each written before the next is played, so
    // that the writer sees at least one batch per burst however busy the
    // machine is.
    for (uint64_t t = 0; t < ticks; t += 10) {
      for (uint64_t k = t; k < t + 10; ++k) {
        for (const auto& a : agents) {
          const v1::Experiment e =
              service::Exp(a, k, k + 1, v1::EXPERIMENT_TYPE_STEP);
          session->Submit(e, [](absl::StatusOr<const v1::Result*>) {});
        }
      }
      const absl::Time give_up = absl::Now() + absl::Seconds(30);
      while (session->Info().recording().ticks_written() < t + 10 &&
             absl::Now() < give_up) {
        absl::SleepFor(absl::Milliseconds(1));
      }
    }
    WaitForRecordingEnd(*session);
    EXPECT_EQ(session->Info().recording().state(),
              v1::RecordingStatus::STATE_COMPLETE);
  }
  recorder->reset();
  return syncs.load();
}

TEST(RecordSync, PoliciesParseAndPrint) {
  EXPECT_EQ(*service::ParseRecordSync("none"), 0u);
  EXPECT_EQ(*service::ParseRecordSync("tick"), 1u);
  EXPECT_EQ(*service::ParseRecordSync("100"), 100u);
  for (const char* bad : {"", "0", "-1", "never", "1e3", "10000000000"}) {
    EXPECT_FALSE(service::ParseRecordSync(bad).ok()) << bad;
  }
  EXPECT_EQ(service::RecordSyncName(0), "none");
  EXPECT_EQ(service::RecordSyncName(1), "tick");
  EXPECT_EQ(service::RecordSyncName(250), "250");
  EXPECT_EQ(
      service::RecordSyncName(service::RecorderOptions::kDefaultSyncEveryTicks),
      "none");
}

TEST(RecordSync, TheWriterSyncsAsThePolicySays) {
  // 200 ticks in 20 bursts of 10, each written before the next.
  EXPECT_EQ(SyncsFor("none", 200), 0);
  const int every_tick = SyncsFor("tick", 200);
  EXPECT_GE(every_tick, 20);  // one per burst at least
  EXPECT_LE(every_tick, 201);
  // Every 50 ticks: at 50, 100, 150, 200 (the last with the end), give or
  // take a batch boundary.
  const int every_50 = SyncsFor("50", 200);
  EXPECT_GE(every_50, 3);
  EXPECT_LE(every_50, 5);
  // A recording shorter than N is synced once, at its end.
  EXPECT_EQ(SyncsFor("1000", 200), 1);
}

// ---------------------------------------------------------------------------
// A disk that fills up.

// A record directory that can hold `bytes`: a tmpfs of that size when this
// process may mount one (root, or CAP_SYS_ADMIN), else nothing (the test
// then uses a file that refuses writes past `bytes`, and says so).
class SmallDisk {
 public:
  explicit SmallDisk(size_t bytes) : dir_(MakeTempDir()) {
    mounted_ = mount("umwelt-test", dir_.c_str(), "tmpfs", MS_NOSUID | MS_NODEV,
                     absl::StrCat("size=", bytes, ",mode=0755").c_str()) == 0;
    if (!mounted_) why_not_ = std::strerror(errno);
  }
  ~SmallDisk() {
    if (mounted_) umount2(dir_.c_str(), MNT_DETACH);
  }
  const std::string& dir() const { return dir_; }
  bool mounted() const { return mounted_; }
  const std::string& why_not() const { return why_not_; }

 private:
  std::string dir_;
  bool mounted_ = false;
  std::string why_not_;
};

// The stand-in for a full disk where no tmpfs can be mounted: a file that
// fails with ENOSPC's message once `*left` bytes are used up.
class QuotaSink final : public Sink {
 public:
  QuotaSink(std::unique_ptr<Sink> inner,
            std::shared_ptr<std::atomic<int64_t>> left)
      : inner_(std::move(inner)), left_(std::move(left)) {}
  absl::Status Append(absl::string_view data) override {
    held_ += data.size();
    return inner_->Append(data);
  }
  absl::Status Flush() override {
    if (*left_ - static_cast<int64_t>(held_) < 0) {
      return absl::ResourceExhaustedError(
          "write: No space left on device (the test's quota)");
    }
    *left_ -= static_cast<int64_t>(held_);
    held_ = 0;
    return inner_->Flush();
  }

 private:
  std::unique_ptr<Sink> inner_;
  std::shared_ptr<std::atomic<int64_t>> left_;
  size_t held_ = 0;
};

TEST(DiskFull, TheSessionGoesOnTheRecorderSaysWhyAndTheFileStaysReadable) {
  constexpr size_t kDisk = 256 << 10;
  SmallDisk disk(kDisk);
  service::RecorderOptions options;
  options.dir = disk.dir();
  if (disk.mounted()) {
    std::cout << "record directory: a tmpfs of " << kDisk << " bytes\n";
  } else {
    std::cout << "no tmpfs (" << disk.why_not() << "): a file that refuses "
              << "writes past " << kDisk << " bytes stands in for the disk\n";
    auto left = std::make_shared<std::atomic<int64_t>>(kDisk);
    options.create_file =
        [left](
            const std::string& path) -> absl::StatusOr<std::unique_ptr<Sink>> {
      auto file = CreateSinkFile(path);
      if (!file.ok()) return file.status();
      return std::unique_ptr<Sink>(new QuotaSink(*std::move(file), left));
    };
  }
  auto recorder = service::Recorder::Open(options);
  ASSERT_TRUE(recorder.ok()) << recorder.status();
  service::ServerConfig config;
  config.registry.recorder = *recorder;
  TestServer server(std::move(config));
  // Ticks of ~100 bytes: 20 000 of them need several times the disk.
  constexpr uint64_t kTicks = 20000;
  auto c = TwoAgentConfig(kTicks);
  c.set_keyframe_interval(500);
  auto info = server.Create(c);
  auto session = *server.server().registry().Get(info.session_id());
  auto agents = JoinTwo(*session);
  std::atomic<uint64_t> answered{0};
  for (uint64_t t = 0; t < kTicks; t += 500) {
    // In slices, so that the writer keeps up and meets the full disk
    // rather than falling behind.
    for (uint64_t k = t; k < t + 500; ++k) {
      for (const auto& a : agents) {
        const v1::Experiment e =
            service::Exp(a, k, k + 1,
                         k % 4 == 3 ? v1::EXPERIMENT_TYPE_TURN_LEFT
                                    : v1::EXPERIMENT_TYPE_STEP);
        session->Submit(e, [&answered](absl::StatusOr<const v1::Result*> r) {
          if (r.ok()) ++answered;
        });
      }
    }
    absl::SleepFor(absl::Milliseconds(10));
  }
  // The session went on to its end.
  EXPECT_EQ(answered.load(), 2 * kTicks);
  EXPECT_EQ(session->Info().tick(), kTicks);
  WaitForRecordingEnd(*session);
  const v1::RecordingStatus rs = session->Info().recording();
  EXPECT_EQ(rs.state(), v1::RecordingStatus::STATE_FAILED)
      << rs.ShortDebugString();
  EXPECT_NE(rs.message().find("No space left on device"), std::string::npos)
      << rs.message();
  std::cout << "recorder: " << rs.message() << " after " << rs.ticks_written()
            << " ticks\n";
  // The file reads up to where the disk filled (perhaps ending inside a
  // record, which the reader reports as a torn tail).
  const FileSummary f = Summarise(disk.dir() + "/" + rs.name());
  EXPECT_TRUE(f.status.ok()) << f.status;
  EXPECT_GT(f.ticks, 100u);
  EXPECT_LT(f.ticks, kTicks);
  EXPECT_FALSE(f.ended);
  std::cout << "file: " << f.ticks << " ticks readable"
            << (f.warning ? absl::StrCat(" (", *f.warning, ")") : "") << "\n";
  // The other sessions' recordings are refused too, but sessions start:
  // a new session on the full disk runs.
  auto info2 = server.Create(TwoAgentConfig(10));
  auto session2 = *server.server().registry().Get(info2.session_id());
  std::atomic<uint64_t> answered2{0};
  Play(*session2, JoinTwo(*session2), 10, &answered2);
  EXPECT_EQ(answered2.load(), 20u);
}

}  // namespace
}  // namespace umwelt::record
