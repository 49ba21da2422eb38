#include "wire/token_file.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"

namespace umwelt::wire {

absl::StatusOr<std::string> ReadTokenFile(absl::string_view flag,
                                          const std::string& path,
                                          size_t min_length) {
  auto error = [&](absl::string_view what) {
    return absl::InvalidArgumentError(
        absl::StrCat(flag, " ", path, ": ", what));
  };
  std::ifstream in(path, std::ios::binary);
  if (!in) return error(std::strerror(errno));
  const std::string text((std::istreambuf_iterator<char>(in)),
                         std::istreambuf_iterator<char>());
  const absl::string_view token = absl::StripAsciiWhitespace(text);
  if (token.empty()) return error("the file holds no token");
  if (token.size() < min_length) {
    return error(absl::StrCat("the token has ", token.size(),
                              " characters; at least ", min_length,
                              " are needed (e.g. `openssl rand -hex 32`)"));
  }
  for (char c : token) {
    if (absl::ascii_isspace(static_cast<unsigned char>(c)) ||
        absl::ascii_iscntrl(static_cast<unsigned char>(c))) {
      return error("the token holds white space or control characters");
    }
  }
  return std::string(token);
}

}  // namespace umwelt::wire
