// Token files (--admin-token-file, --watch-token-file): one secret per file,
// surrounding white space ignored. Shared by the server and every client.
// Reads a file; safe from any thread.
#ifndef UMWELT_WIRE_TOKEN_FILE_H_
#define UMWELT_WIRE_TOKEN_FILE_H_

#include <cstddef>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace umwelt::wire {

// The token in the file at `path`. INVALID_ARGUMENT "FLAG PATH: …" when the
// file cannot be read, holds no token, a token shorter than `min_length`
// characters, or one with white space or control characters inside.
absl::StatusOr<std::string> ReadTokenFile(absl::string_view flag,
                                          const std::string& path,
                                          size_t min_length = 1);

}  // namespace umwelt::wire

#endif  // UMWELT_WIRE_TOKEN_FILE_H_
