// The page's files (tools/web/page/ and the chart library from
// tools/web/node_modules), compiled into the binary at build time by
// embed_assets.cmake: `umwelt web` needs nothing outside itself.
#ifndef UMWELT_TOOLS_WEB_ASSETS_H_
#define UMWELT_TOOLS_WEB_ASSETS_H_

#include <cstddef>

#include "absl/strings/string_view.h"

namespace umwelt::web {

struct Asset {
  const char* path;          // as requested, e.g. "/app.js"
  const char* content_type;  // e.g. "text/javascript; charset=utf-8"
  const unsigned char* data;
  size_t size;
};

// The asset served at `path` ("/" is "/index.html"), or nullptr.
const Asset* FindAsset(absl::string_view path);

}  // namespace umwelt::web

#endif  // UMWELT_TOOLS_WEB_ASSETS_H_
