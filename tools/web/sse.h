// Server-Sent Events and JSON, as the page reads them: each message is
// "event: NAME\ndata: JSON\n\n", the JSON of a protobuf message in
// protobuf's own JSON mapping (lowerCamelCase names, enums by name, 64-bit
// integers as strings), so the page and proto/umwelt/v1 share one schema.
#ifndef UMWELT_TOOLS_WEB_SSE_H_
#define UMWELT_TOOLS_WEB_SSE_H_

#include <memory>
#include <string>

#include "absl/strings/string_view.h"
#include "google/protobuf/message.h"

namespace umwelt::web {

// One rendered event, shared by every viewer that is sent it.
using Event = std::shared_ptr<const std::string>;

// `message` in protobuf's JSON mapping, on one line.
std::string ToJson(const google::protobuf::Message& message);

// "event: NAME\ndata: DATA\n\n"; `data` must hold no newline (JSON from
// ToJson and the gateway's own never does).
Event MakeEvent(absl::string_view name, absl::string_view data);

// `text` as a JSON string literal, quotes included.
std::string JsonQuote(absl::string_view text);

// {"code":"NOT_FOUND","message":"…"}: what the gateway answers for a
// refused request, and the data of an "error" event.
std::string ErrorJson(absl::string_view code, absl::string_view message);

}  // namespace umwelt::web

#endif  // UMWELT_TOOLS_WEB_SSE_H_
