// libFuzzer target: sweep specs (experiments::ParseSweepSpec, text format
// or JSON by content) and their resolution into trials
// (experiments::ResolveSweep: names, ranges, the grid, the trial limit).
// Whatever the input, the result is a sweep or an error with a message —
// never a crash, a hang or unbounded memory.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <utility>

#include "absl/strings/string_view.h"
#include "experiments/spec.h"
#include "google/protobuf/stubs/logging.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  google::protobuf::SetLogHandler(nullptr);  // parse errors are expected
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const absl::string_view text(reinterpret_cast<const char*>(data), size);
  auto spec = umwelt::experiments::ParseSweepSpec(text, "fuzz");
  if (!spec.ok()) {
    if (spec.status().message().empty()) std::abort();
    return 0;
  }
  auto sweep = umwelt::experiments::ResolveSweep(*std::move(spec));
  if (!sweep.ok()) {
    if (sweep.status().message().empty()) std::abort();
    return 0;
  }
  if (sweep->trials.empty()) std::abort();
  return 0;
}
