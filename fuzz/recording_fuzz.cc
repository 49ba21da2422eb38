// libFuzzer target: the recording reader on arbitrary bytes. Whatever the
// input, reading must end in records, a torn-tail warning or a clear
// error — never a crash, a hang or unbounded memory. Both modes are run;
// salvage must read at least what strict reads.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <string>

#include "google/protobuf/stubs/logging.h"
#include "server/record/file.h"
#include "server/record/log_reader.h"
#include "server/record/recording.h"

namespace {

size_t ReadAll(const std::string& data, bool salvage) {
  namespace record = umwelt::record;
  auto reader = record::RecordingReader::Open(
      std::make_unique<record::StringSource>(data), {.salvage = salvage});
  if (!reader.ok()) return 0;
  size_t entries = 0;
  umwelt::v1::RecordingEntry entry;
  uint64_t offset = 0;
  uint64_t last = 0;
  while ((*reader)->Next(&entry, &offset)) {
    if (entries > 0 && offset <= last) std::abort();  // offsets only grow
    last = offset;
    ++entries;
  }
  (void)(*reader)->warning();
  (void)(*reader)->skipped();
  return entries;
}

}  // namespace

// Damaged strings make protobuf log every failed parse; the failures are
// what is being tested, the log lines only noise.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  google::protobuf::SetLogHandler(nullptr);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  const size_t strict = ReadAll(input, false);
  const size_t salvaged = ReadAll(input, true);
  if (salvaged < strict) std::abort();

  // The framing alone, in both modes.
  for (auto mode : {umwelt::record::log::Reader::Mode::kStrict,
                    umwelt::record::log::Reader::Mode::kSalvage}) {
    umwelt::record::StringSource source(input);
    umwelt::record::log::Reader reader(&source, mode);
    std::string record;
    uint64_t offset = 0;
    while (reader.ReadRecord(&record, &offset)) {
      if (offset + record.size() > size + size / 4 + 64) std::abort();
    }
  }
  return 0;
}
