#include "tools/web/sse.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "google/protobuf/util/json_util.h"

namespace umwelt::web {

std::string ToJson(const google::protobuf::Message& message) {
  std::string out;
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = false;
  // Messages come from the server or a recording, which protobuf parsed:
  // printing them cannot fail.
  static_cast<void>(
      google::protobuf::util::MessageToJsonString(message, &out, options));
  return out;
}

Event MakeEvent(absl::string_view name, absl::string_view data) {
  return std::make_shared<const std::string>(
      absl::StrCat("event: ", name, "\ndata: ", data, "\n\n"));
}

std::string JsonQuote(absl::string_view text) {
  std::string out = "\"";
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (c < 0x20) {
          absl::StrAppendFormat(&out, "\\u%04x", c);
        } else {
          out += ch;
        }
    }
  }
  out += "\"";
  return out;
}

std::string ErrorJson(absl::string_view code, absl::string_view message) {
  return absl::StrCat("{\"code\":", JsonQuote(code),
                      ",\"message\":", JsonQuote(message), "}");
}

}  // namespace umwelt::web
