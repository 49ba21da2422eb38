// The recording framing, tested in the manner of LevelDB's log_test: every
// record written is read back, whatever its size and place in the blocks,
// and every kind of damage is either a torn tail (a warning) or an error
// naming the byte offset.
#include <cstdint>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "server/record/crc32c.h"
#include "server/record/file.h"
#include "server/record/log_format.h"
#include "server/record/log_reader.h"
#include "server/record/log_writer.h"

namespace umwelt::record::log {
namespace {

// A payload of `n` bytes that differs from any other (n, seed).
std::string BigString(size_t n, int seed) {
  std::string s;
  s.reserve(n);
  uint32_t x = static_cast<uint32_t>(seed) * 2654435761u + 1;
  for (size_t i = 0; i < n; ++i) {
    x = x * 1103515245u + 12345u;
    s.push_back(static_cast<char>('a' + (x >> 16) % 26));
  }
  return s;
}

class LogTest : public ::testing::Test {
 protected:
  void Write(const std::string& payload) {
    // Where its first header lands: past a trailer too short for one.
    uint64_t start = writer_.offset();
    if (kBlockSize - start % kBlockSize < kHeaderSize) {
      start += kBlockSize - start % kBlockSize;
    }
    offsets_.push_back(start);
    ASSERT_TRUE(writer_.AddRecord(payload).ok());
  }
  uint64_t WrittenBytes() const { return file_.size(); }

  struct ReadAll {
    std::vector<std::string> records;
    std::vector<uint64_t> offsets;
    absl::Status status;
    std::optional<Reader::TornTail> torn;
    std::vector<Reader::Skipped> skipped;
  };
  static ReadAll Read(const std::string& data,
                      Reader::Mode mode = Reader::Mode::kStrict) {
    StringSource source(data);
    Reader reader(&source, mode);
    ReadAll out;
    std::string record;
    uint64_t offset = 0;
    while (reader.ReadRecord(&record, &offset)) {
      out.records.push_back(record);
      out.offsets.push_back(offset);
    }
    out.status = reader.status();
    out.torn = reader.torn_tail();
    out.skipped = reader.skipped();
    return out;
  }
  // Sets the byte at `offset` of the file.
  void SetByte(uint64_t offset, char value) { file_[offset] = value; }
  void IncrementByte(uint64_t offset, int delta) {
    file_[offset] = static_cast<char>(file_[offset] + delta);
  }
  // Rewrites the checksum of the physical record at `offset` to match its
  // (possibly changed) type and payload.
  void FixChecksum(uint64_t offset, size_t length) {
    uint32_t crc = crc32c::Mask(crc32c::Value(
        absl::string_view(file_.data() + offset + 6, 1 + length)));
    for (int i = 0; i < 4; ++i)
      file_[offset + i] = static_cast<char>(crc >> (8 * i));
  }

  std::string file_;
  StringSink sink_{&file_};
  Writer writer_{&sink_};
  std::vector<uint64_t> offsets_;  // of each record written
};

TEST(Crc32c, StandardResults) {
  // RFC 3720, B.4.
  EXPECT_EQ(crc32c::Value("123456789"), 0xE3069283u);
  EXPECT_EQ(crc32c::Value(std::string(32, '\0')), 0x8A9136AAu);
  EXPECT_EQ(crc32c::Value(std::string(32, '\xff')), 0x62A8AB43u);
  EXPECT_EQ(crc32c::Extend(crc32c::Value("hello "), "world"),
            crc32c::Value("hello world"));
  const uint32_t crc = crc32c::Value("foo");
  EXPECT_NE(crc32c::Mask(crc), crc);
  EXPECT_NE(crc32c::Mask(crc32c::Mask(crc)), crc);
  EXPECT_EQ(crc32c::Unmask(crc32c::Mask(crc)), crc);
}

// The CPU's instruction (where Extend uses it) and the table agree on
// every length and alignment, continued or not.
TEST(Crc32c, InstructionAndTableAgree) {
  std::string data(70000, '\0');
  uint32_t x = 12345;
  for (char& c : data) {
    x = x * 1103515245u + 12345u;
    c = static_cast<char>(x >> 16);
  }
  const absl::string_view all(data);
  for (size_t offset = 0; offset < 8; ++offset) {
    for (size_t n = 0; n < 80; ++n) {
      const absl::string_view part = all.substr(offset, n);
      ASSERT_EQ(crc32c::Value(part), crc32c::ExtendPortable(0, part))
          << "offset " << offset << ", length " << n;
      ASSERT_EQ(crc32c::Extend(0x1234567u, part),
                crc32c::ExtendPortable(0x1234567u, part));
    }
  }
  EXPECT_EQ(crc32c::Value(all), crc32c::ExtendPortable(0, all));
  EXPECT_EQ(crc32c::ExtendPortable(0, "123456789"), 0xE3069283u);
  RecordProperty("accelerated", crc32c::Accelerated() ? "yes" : "no");
}

TEST_F(LogTest, EmptyFileReadsNothingAndWarnsNothing) {
  auto r = Read("");
  EXPECT_TRUE(r.records.empty());
  EXPECT_TRUE(r.status.ok());
  EXPECT_FALSE(r.torn);
}

TEST_F(LogTest, ReadsWhatWasWritten) {
  Write("foo");
  Write("bar");
  Write("");
  Write("xxxx");
  auto r = Read(file_);
  ASSERT_TRUE(r.status.ok()) << r.status;
  EXPECT_EQ(r.records, (std::vector<std::string>{"foo", "bar", "", "xxxx"}));
  EXPECT_EQ(r.offsets, offsets_);
  EXPECT_FALSE(r.torn);
  EXPECT_EQ(WrittenBytes(), 4 * kHeaderSize + 10);
}

TEST_F(LogTest, ManyRecordsAcrossManyBlocks) {
  for (int i = 0; i < 100000; ++i) Write(absl::StrCat(i));
  ASSERT_GT(WrittenBytes(), 20 * kBlockSize);
  auto r = Read(file_);
  ASSERT_TRUE(r.status.ok()) << r.status;
  ASSERT_EQ(r.records.size(), 100000u);
  for (int i = 0; i < 100000; ++i) ASSERT_EQ(r.records[i], absl::StrCat(i));
  EXPECT_EQ(r.offsets, offsets_);
}

TEST_F(LogTest, RecordsLargerThanABlock) {
  Write("small");
  Write(BigString(kBlockSize - 1000, 1));
  Write(BigString(3 * kBlockSize + 17, 2));  // FIRST, MIDDLE, MIDDLE, LAST
  Write("tail");
  auto r = Read(file_);
  ASSERT_TRUE(r.status.ok()) << r.status;
  ASSERT_EQ(r.records.size(), 4u);
  EXPECT_EQ(r.records[1], BigString(kBlockSize - 1000, 1));
  EXPECT_EQ(r.records[2], BigString(3 * kBlockSize + 17, 2));
  EXPECT_EQ(r.records[3], "tail");
  EXPECT_EQ(r.offsets, offsets_);
}

TEST_F(LogTest, ATrailerTooShortForAHeaderIsSkipped) {
  // Leaves 6 bytes in the first block, which the writer fills with zeros.
  const size_t n = kBlockSize - 2 * kHeaderSize + 1;
  Write(std::string(n, 'x'));
  ASSERT_EQ(WrittenBytes(), kBlockSize - kHeaderSize + 1);
  Write("next");
  EXPECT_EQ(WrittenBytes(), kBlockSize + kHeaderSize + 4);
  auto r = Read(file_);
  ASSERT_TRUE(r.status.ok()) << r.status;
  ASSERT_EQ(r.records.size(), 2u);
  EXPECT_EQ(r.records[1], "next");
  EXPECT_EQ(r.offsets[1], kBlockSize);
}

TEST_F(LogTest, AHeaderExactlyAtTheEndOfABlockStartsAnEmptyFirst) {
  const size_t n = kBlockSize - 2 * kHeaderSize;
  Write(std::string(n, 'x'));
  ASSERT_EQ(WrittenBytes(), kBlockSize - kHeaderSize);
  Write("spans");  // an empty FIRST ends the block, the LAST holds it all
  auto r = Read(file_);
  ASSERT_TRUE(r.status.ok()) << r.status;
  ASSERT_EQ(r.records.size(), 2u);
  EXPECT_EQ(r.records[1], "spans");
  EXPECT_EQ(r.offsets[1], kBlockSize - kHeaderSize);
}

TEST_F(LogTest, ATornTailAtEveryByteOfTheLastRecordReadsUpToIt) {
  Write("first");
  Write(BigString(1000, 3));
  // The last record crosses a block boundary.
  const std::string last = BigString(kBlockSize + 500, 4);
  Write(last);
  const uint64_t last_start = offsets_.back();
  const std::string whole = file_;
  for (uint64_t cut = last_start; cut < whole.size(); ++cut) {
    auto r = Read(whole.substr(0, cut));
    ASSERT_TRUE(r.status.ok()) << "cut at " << cut << ": " << r.status;
    ASSERT_EQ(r.records.size(), 2u) << "cut at " << cut;
    EXPECT_EQ(r.records[1], BigString(1000, 3));
    if (cut == last_start) {
      EXPECT_FALSE(r.torn) << "a cut between records is a clean end";
    } else {
      ASSERT_TRUE(r.torn) << "cut at " << cut;
      EXPECT_EQ(r.torn->offset, last_start) << "cut at " << cut;
      EXPECT_EQ(r.torn->bytes, cut - last_start);
    }
  }
  auto r = Read(whole);
  EXPECT_EQ(r.records.size(), 3u);
  EXPECT_FALSE(r.torn);
}

TEST_F(LogTest, AChecksumMismatchIsAnErrorNamingTheOffset) {
  Write("one");
  Write("two");
  Write("three");
  IncrementByte(offsets_[1] + kHeaderSize, 1);  // a payload byte of "two"
  auto strict = Read(file_);
  EXPECT_EQ(strict.records, (std::vector<std::string>{"one"}));
  EXPECT_EQ(strict.status.code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(strict.status.message().find(absl::StrCat(
                "byte offset ", offsets_[1], ": checksum mismatch")),
            std::string::npos)
      << strict.status;

  auto salvaged = Read(file_, Reader::Mode::kSalvage);
  ASSERT_TRUE(salvaged.status.ok()) << salvaged.status;
  EXPECT_EQ(salvaged.records, (std::vector<std::string>{"one", "three"}));
  ASSERT_EQ(salvaged.skipped.size(), 1u);
  EXPECT_EQ(salvaged.skipped[0].offset, offsets_[1]);
  EXPECT_EQ(salvaged.skipped[0].bytes, offsets_[2] - offsets_[1]);
}

TEST_F(LogTest, ABadLengthIsAnErrorBeforeTheEnd) {
  Write("one");
  Write("two");
  Write(BigString(kBlockSize, 5));   // the file goes on into the next block
  SetByte(offsets_[1] + 4, '\xff');  // length 0x..ff, past the block
  SetByte(offsets_[1] + 5, '\x7f');
  auto strict = Read(file_);
  EXPECT_EQ(strict.records, (std::vector<std::string>{"one"}));
  EXPECT_EQ(strict.status.code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(strict.status.message().find(absl::StrCat(
                "byte offset ", offsets_[1], ": record length 32767")),
            std::string::npos)
      << strict.status;

  auto salvaged = Read(file_, Reader::Mode::kSalvage);
  ASSERT_TRUE(salvaged.status.ok());
  ASSERT_EQ(salvaged.records.size(), 2u);
  EXPECT_EQ(salvaged.records[1], BigString(kBlockSize, 5));
}

TEST_F(LogTest, ABadLengthInTheLastBlockIsATornTail) {
  Write("one");
  Write("two");
  SetByte(offsets_[1] + 4, 100);
  auto r = Read(file_);
  ASSERT_TRUE(r.status.ok());
  EXPECT_EQ(r.records, (std::vector<std::string>{"one"}));
  ASSERT_TRUE(r.torn);
  EXPECT_EQ(r.torn->offset, offsets_[1]);
}

TEST_F(LogTest, AnUnknownTypeIsAnError) {
  Write("one");
  Write("two");
  Write("three");
  SetByte(offsets_[1] + 6, 9);
  FixChecksum(offsets_[1], 3);
  auto strict = Read(file_);
  EXPECT_EQ(strict.status.code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(strict.status.message().find("unknown record type 9"),
            std::string::npos);
  auto salvaged = Read(file_, Reader::Mode::kSalvage);
  EXPECT_EQ(salvaged.records, (std::vector<std::string>{"one", "three"}));
}

TEST_F(LogTest, AFragmentOutOfOrderIsAnError) {
  Write("one");
  Write("two");
  Write("three");
  SetByte(offsets_[1] + 6, kMiddleType);
  FixChecksum(offsets_[1], 3);
  auto strict = Read(file_);
  EXPECT_EQ(strict.status.code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(strict.status.message().find(absl::StrCat(
                "byte offset ", offsets_[1], ": a MIDDLE fragment without")),
            std::string::npos)
      << strict.status;
  auto salvaged = Read(file_, Reader::Mode::kSalvage);
  EXPECT_EQ(salvaged.records, (std::vector<std::string>{"one", "three"}));
  EXPECT_EQ(salvaged.skipped.size(), 1u);

  // A FIRST whose LAST never comes, followed by a whole record.
  SetByte(offsets_[1] + 6, kFirstType);
  FixChecksum(offsets_[1], 3);
  strict = Read(file_);
  EXPECT_NE(strict.status.message().find(
                absl::StrCat("byte offset ", offsets_[1],
                             ": the record starting here has "
                             "no LAST fragment")),
            std::string::npos)
      << strict.status;
  salvaged = Read(file_, Reader::Mode::kSalvage);
  EXPECT_EQ(salvaged.records, (std::vector<std::string>{"one", "three"}));
}

TEST_F(LogTest, SalvageResumesInsideABlockAndAcrossBlocks) {
  for (int i = 0; i < 10; ++i) Write(absl::StrCat("record ", i));
  Write(BigString(2 * kBlockSize, 6));
  Write("after the big one");
  // Damage record 3 (small) and the middle of the big record.
  IncrementByte(offsets_[3] + kHeaderSize + 2, 1);
  IncrementByte(offsets_[10] + kBlockSize, 1);
  auto salvaged = Read(file_, Reader::Mode::kSalvage);
  ASSERT_TRUE(salvaged.status.ok());
  std::vector<std::string> want;
  for (int i = 0; i < 10; ++i) {
    if (i != 3) want.push_back(absl::StrCat("record ", i));
  }
  want.push_back("after the big one");
  EXPECT_EQ(salvaged.records, want);
  ASSERT_EQ(salvaged.skipped.size(), 2u);
  EXPECT_EQ(salvaged.skipped[0].offset, offsets_[3]);
  EXPECT_EQ(salvaged.skipped[1].offset, offsets_[10]);
}

TEST_F(LogTest, ReadingResumesAfterAReopen) {
  Write("one");
  Writer second(&sink_, file_.size());
  ASSERT_TRUE(second.AddRecord(BigString(kBlockSize, 7)).ok());
  auto r = Read(file_);
  ASSERT_TRUE(r.status.ok());
  ASSERT_EQ(r.records.size(), 2u);
  EXPECT_EQ(r.records[1], BigString(kBlockSize, 7));
}

}  // namespace
}  // namespace umwelt::record::log
