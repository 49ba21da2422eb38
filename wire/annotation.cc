#include "wire/annotation.h"

#include <cmath>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"

namespace umwelt::wire {
namespace {

// The name quoted for a message: printable ASCII as it is, any other byte
// as '?', at most 40 of them.
std::string Quoted(absl::string_view name) {
  std::string out = "'";
  for (size_t i = 0; i < name.size() && i < 40; ++i) {
    const unsigned char c = static_cast<unsigned char>(name[i]);
    out += c >= 0x20 && c < 0x7f ? static_cast<char>(c) : '?';
  }
  return absl::StrCat(out, name.size() > 40 ? "…'" : "'");
}

absl::Status CheckValues(const v1::Annotation& annotation,
                         absl::string_view field) {
  if (annotation.values_size() > kMaxAnnotationValues) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ".values has ", annotation.values_size(),
                     " entries; at most ", kMaxAnnotationValues));
  }
  for (int i = 0; i < annotation.values_size(); ++i) {
    const v1::AnnotationValue& v = annotation.values(i);
    const std::string where = absl::StrCat(field, ".values[", i, "]");
    if (!ValidAnnotationName(v.name())) {
      return absl::InvalidArgumentError(absl::StrCat(
          where, ".name ", Quoted(v.name()),
          " is not a name: 1 to 32 letters, digits, '_', '-' or '.', "
          "starting with a letter"));
    }
    bool repeated = false;  // at most 16 names: no set needed
    for (int j = 0; j < i; ++j)
      repeated |= annotation.values(j).name() == v.name();
    if (repeated) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ".name ", Quoted(v.name()), " is given twice"));
    }
    if (!std::isfinite(v.value())) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ".value is ", v.value(), " (", v.name(),
                       "); an annotation's numbers must be finite"));
    }
  }
  return absl::OkStatus();
}

}  // namespace

bool ValidAnnotationName(absl::string_view name) {
  if (name.empty() || name.size() > kMaxAnnotationNameLength ||
      !absl::ascii_isalpha(static_cast<unsigned char>(name[0]))) {
    return false;
  }
  for (char c : name) {
    if (!absl::ascii_isalnum(static_cast<unsigned char>(c)) && c != '_' &&
        c != '-' && c != '.') {
      return false;
    }
  }
  return true;
}

absl::Status ValidateAnnotation(const v1::Annotation& annotation,
                                uint32_t max_bytes, absl::string_view field) {
  if (absl::Status s = CheckValues(annotation, field); !s.ok()) return s;
  const size_t bytes = annotation.ByteSizeLong();
  if (bytes > max_bytes) {
    return absl::ResourceExhaustedError(absl::StrCat(
        field, " takes ", bytes,
        " bytes, over the server limit "
        "max_annotation_bytes=",
        max_bytes,
        max_bytes == 0 ? " (this server accepts no annotations)" : ""));
  }
  return absl::OkStatus();
}

bool RefusesAnnotation(const absl::Status& status) {
  return (absl::IsInvalidArgument(status) ||
          absl::IsResourceExhausted(status)) &&
         absl::StartsWith(status.message(), kAnnotationField);
}

}  // namespace umwelt::wire
