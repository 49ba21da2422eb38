#include "agents/harness/config_file.h"

#include <string>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "google/protobuf/util/json_util.h"

namespace umwelt::harness {

absl::StatusOr<v1::SessionConfig> ParseSessionConfig(absl::string_view text,
                                                     absl::string_view source) {
  absl::string_view rest = absl::StripLeadingAsciiWhitespace(text);
  if (rest.empty() || rest.front() != '{') {
    return client::ParseSessionConfig(text, source,
                                      client::ConfigFormat::kText);
  }
  v1::SessionConfig config;
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  auto status = google::protobuf::util::JsonStringToMessage(std::string(text),
                                                            &config, options);
  if (!status.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(source, ": ", std::string(status.message())));
  }
  return config;
}

}  // namespace umwelt::harness
