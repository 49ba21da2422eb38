// The bounds of an experiment's annotation (v1::Annotation): what the server
// checks before it accepts one, and what agents that annotate keep within.
// Pure functions; safe from any thread.
//
//   if (absl::Status s = ValidateAnnotation(e.annotation(), max_bytes);
//       !s.ok()) refuse(s);
#ifndef UMWELT_WIRE_ANNOTATION_H_
#define UMWELT_WIRE_ANNOTATION_H_

#include <cstddef>
#include <cstdint>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "umwelt/v1/world.pb.h"

namespace umwelt::wire {

// The protocol's bounds (proto/umwelt/v1/world.proto, Annotation).
inline constexpr int kMaxAnnotationValues = 16;
inline constexpr size_t kMaxAnnotationNameLength = 32;
// The server's default for --max-annotation-bytes (wire::Limits).
inline constexpr uint32_t kDefaultMaxAnnotationBytes = 512;

// Whether `name` may name an annotation's value: 1 to 32 characters of
// letters, digits, '_', '-' and '.', starting with a letter.
bool ValidAnnotationName(absl::string_view name);

// OK for an annotation within the bounds. INVALID_ARGUMENT naming the
// field under `field` (e.g. "experiment.annotation.values[2].value is
// nan; …") for too many values, a bad or repeated name or a value that is
// not finite; RESOURCE_EXHAUSTED naming max_annotation_bytes when its
// serialized size is over `max_bytes` (0: every annotation is).
inline constexpr char kAnnotationField[] = "experiment.annotation";
absl::Status ValidateAnnotation(const v1::Annotation& annotation,
                                uint32_t max_bytes,
                                absl::string_view field = kAnnotationField);

// Whether `status` is the server's refusal of an experiment's annotation
// (what ValidateAnnotation returns, as an agent receives it): an agent
// then plays on without annotations.
bool RefusesAnnotation(const absl::Status& status);

}  // namespace umwelt::wire

#endif  // UMWELT_WIRE_ANNOTATION_H_
