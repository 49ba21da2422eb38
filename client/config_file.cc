#include "client/config_file.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <optional>
#include <sstream>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "google/protobuf/descriptor.h"
#include "google/protobuf/io/tokenizer.h"
#include "google/protobuf/text_format.h"
#include "google/protobuf/util/json_util.h"

namespace umwelt::client {
namespace {

// 1-based line and column of byte `offset` of `text`.
std::string PositionAt(absl::string_view text, size_t offset) {
  offset = std::min(offset, text.size());
  int line = 1;
  size_t line_start = 0;
  for (size_t i = 0; i < offset; ++i) {
    if (text[i] == '\n') {
      ++line;
      line_start = i + 1;
    }
  }
  return absl::StrCat(line, ":", offset - line_start + 1);
}

class FirstError final : public google::protobuf::io::ErrorCollector {
 public:
  void AddError(int line, google::protobuf::io::ColumnNumber column,
                const std::string& message) override {
    if (!message_.empty()) return;
    line_ = line;
    column_ = column;
    message_ = message;
  }

  bool has_error() const { return !message_.empty(); }

  // "LINE:COLUMN: message", 1-based. The parser reports an unknown field
  // after its name; the position given is the name's.
  std::string Describe(absl::string_view text) const {
    int column = column_;
    constexpr absl::string_view kNoField = "\" has no field named \"";
    absl::string_view name = message_;
    if (absl::ConsumePrefix(&name, "Message type \"") &&
        name.find(kNoField) != absl::string_view::npos) {
      name.remove_prefix(name.find(kNoField) + kNoField.size());
      name = name.substr(0, name.find('"'));
      std::vector<absl::string_view> lines = absl::StrSplit(text, '\n');
      if (line_ >= 0 && static_cast<size_t>(line_) < lines.size() &&
          !name.empty()) {
        absl::string_view row = lines[line_];
        const size_t end = std::min(row.size(), static_cast<size_t>(column));
        const size_t at = row.substr(0, end).rfind(name);
        if (at != absl::string_view::npos) column = static_cast<int>(at);
      }
    }
    return absl::StrCat(line_ + 1, ":", column + 1, ": ", message_);
  }

 private:
  int line_ = 0;
  int column_ = 0;
  std::string message_;
};

// Where each field name of a JSON document is, found by a scanner as
// lenient as protobuf's JSON parser (quoted or bare keys, single or double
// quotes, trailing commas). It stops at the first thing it does not
// understand; the parser reports that.
class JsonFieldIndex {
 public:
  struct Field {
    // Normalised names (lower case, no '_'), outermost first.
    std::vector<std::string> path;
    size_t key_offset = 0;
    size_t value_offset = 0;
  };

  explicit JsonFieldIndex(absl::string_view text) : text_(text) {
    SkipSpace();
    root_offset_ = pos_;
    std::vector<std::string> path;
    Value(path, 0);
  }

  size_t root_offset() const { return root_offset_; }

  // The field at `path` (proto or JSON names), its first or last
  // occurrence.
  std::optional<Field> Find(const std::vector<std::string>& path,
                            bool last) const {
    std::vector<std::string> want;
    for (const auto& p : path) want.push_back(Normalise(p));
    std::optional<Field> found;
    for (const Field& f : fields_) {
      if (f.path != want) continue;
      found = f;
      if (!last) break;
    }
    return found;
  }

  static std::string Normalise(absl::string_view name) {
    std::string out;
    for (char c : name) {
      if (c != '_') out.push_back(absl::ascii_tolower(c));
    }
    return out;
  }

 private:
  static constexpr int kMaxDepth = 100;

  bool AtEnd() const { return pos_ >= text_.size(); }
  char Peek() const { return AtEnd() ? '\0' : text_[pos_]; }
  void SkipSpace() {
    while (!AtEnd() && absl::ascii_isspace(text_[pos_])) ++pos_;
  }
  static bool IsBare(char c) {
    return absl::ascii_isalnum(c) || c == '_' || c == '-' || c == '+' ||
           c == '.';
  }

  // A quoted string (its contents in *out) or a bare word.
  bool Scalar(std::string* out) {
    const char quote = Peek();
    if (quote == '"' || quote == '\'') {
      ++pos_;
      while (!AtEnd() && text_[pos_] != quote) {
        if (text_[pos_] == '\\') ++pos_;
        if (!AtEnd()) out->push_back(text_[pos_++]);
      }
      if (AtEnd()) return false;
      ++pos_;
      return true;
    }
    const size_t start = pos_;
    while (!AtEnd() && IsBare(text_[pos_])) ++pos_;
    out->assign(text_.data() + start, pos_ - start);
    return pos_ > start;
  }

  bool Value(std::vector<std::string>& path, int depth) {
    if (depth > kMaxDepth) return false;
    SkipSpace();
    const char c = Peek();
    if (c == '{') return Object(path, depth);
    if (c == '[') {
      ++pos_;
      while (true) {
        SkipSpace();
        if (Peek() == ']') {
          ++pos_;
          return true;
        }
        if (!Value(path, depth + 1)) return false;
        SkipSpace();
        if (Peek() == ',') {
          ++pos_;
        } else if (Peek() != ']') {
          return false;
        }
      }
    }
    std::string ignored;
    return Scalar(&ignored);
  }

  bool Object(std::vector<std::string>& path, int depth) {
    ++pos_;  // '{'
    while (true) {
      SkipSpace();
      if (Peek() == '}') {
        ++pos_;
        return true;
      }
      Field field;
      field.key_offset = pos_;
      std::string key;
      if (!Scalar(&key)) return false;
      SkipSpace();
      if (Peek() != ':') return false;
      ++pos_;
      SkipSpace();
      path.push_back(Normalise(key));
      field.path = path;
      field.value_offset = pos_;
      fields_.push_back(field);
      const bool ok = Value(path, depth + 1);
      path.pop_back();
      if (!ok) return false;
      SkipSpace();
      if (Peek() == ',') {
        ++pos_;
      } else if (Peek() != '}') {
        return false;
      }
    }
  }

  absl::string_view text_;
  size_t pos_ = 0;
  size_t root_offset_ = 0;
  std::vector<Field> fields_;
};

// The message type at `path` below `type`, or nullptr when a name on the
// way is not a message field.
const google::protobuf::Descriptor* MessageAt(
    const google::protobuf::Descriptor* type,
    const std::vector<std::string>& path) {
  for (const auto& name : path) {
    if (type == nullptr) return nullptr;
    const google::protobuf::FieldDescriptor* field = nullptr;
    for (int i = 0; i < type->field_count() && field == nullptr; ++i) {
      if (type->field(i)->name() == name ||
          type->field(i)->json_name() == name) {
        field = type->field(i);
      }
    }
    if (field == nullptr) return nullptr;
    type = field->message_type();
  }
  return type;
}

// "SOURCE:LINE:COLUMN: what" for the byte at `offset` of `text`.
std::string Located(absl::string_view source, absl::string_view text,
                    size_t offset, absl::string_view what) {
  return absl::StrCat(source, ":", PositionAt(text, offset), ": ", what);
}

// A syntax error, "What.\n<up to 20 characters each side>\n<spaces>^":
// located by finding protobuf's excerpt in the text; nullopt when
// `message` is not of that shape.
std::optional<std::string> DescribeJsonSyntaxError(absl::string_view text,
                                                   absl::string_view source,
                                                   absl::string_view message) {
  if (!absl::EndsWith(message, "^") || !absl::StrContains(message, '\n')) {
    return std::nullopt;
  }
  const size_t first_nl = message.find('\n');
  const size_t last_nl = message.rfind('\n');
  absl::string_view what = message.substr(0, first_nl);
  absl::string_view excerpt;
  if (last_nl > first_nl) {
    excerpt = message.substr(first_nl + 1, last_nl - first_nl - 1);
  }
  const size_t caret = message.size() - 1 - (last_nl + 1);
  size_t offset = text.size();
  if (!excerpt.empty()) {
    const size_t at = text.find(excerpt);
    if (at == absl::string_view::npos) {
      return absl::StrCat(source, ": ", message);
    }
    offset = at + caret;
  }
  return Located(source, text, offset, what);
}

// Splits "(path.to.field): what" or "(path) what" or "what" into the path
// and what follows it; false when the parenthesis does not close.
bool SplitErrorPath(absl::string_view message, std::vector<std::string>* path,
                    absl::string_view* rest) {
  *rest = message;
  if (absl::ConsumePrefix(rest, "(")) {
    const size_t close = rest->find(')');
    if (close == absl::string_view::npos) return false;
    absl::string_view dotted = rest->substr(0, close);
    if (!dotted.empty()) *path = absl::StrSplit(dotted, '.');
    rest->remove_prefix(close + 1);
  }
  *rest = absl::StripLeadingAsciiWhitespace(*rest);
  if (absl::ConsumePrefix(rest, ":")) {
    *rest = absl::StripLeadingAsciiWhitespace(*rest);
  }
  return true;
}

// "(clock) foo: Cannot find field." / "foo: Cannot find field.", as
// `rest` "foo: Cannot find field." below `path`: located at the key.
std::string DescribeUnknownField(const google::protobuf::Descriptor* root,
                                 const JsonFieldIndex& index,
                                 absl::string_view text,
                                 absl::string_view source,
                                 std::vector<std::string> path,
                                 absl::string_view rest) {
  const std::string name(rest.substr(0, rest.size() - 20));
  const google::protobuf::Descriptor* type = MessageAt(root, path);
  const std::string type_name =
      type != nullptr ? type->full_name() : absl::StrJoin(path, ".");
  const std::string what = absl::StrCat(
      "Message type \"", type_name, "\" has no field named \"", name, "\".");
  path.push_back(name);
  auto field = index.Find(path, /*last=*/false);
  if (!field) return absl::StrCat(source, ": ", what);
  return Located(source, text, field->key_offset, what);
}

// What a value error says, "path.to.field: what", with "… for type
// type.googleapis.com/umwelt.v1.ClockMode" naming the type, and for an
// enum the names it takes.
std::string ValueErrorText(const std::vector<std::string>& path,
                           absl::string_view rest) {
  const std::string prefix = path.empty()
                                 ? std::string()
                                 : absl::StrCat(absl::StrJoin(path, "."), ": ");
  std::string what = absl::StrCat(prefix, rest);
  const std::string kTypeUrl = "for type type.googleapis.com/";
  if (const size_t at = what.find(kTypeUrl); at != std::string::npos) {
    const std::string type = what.substr(at + kTypeUrl.size());
    what = absl::StrCat(what.substr(0, at), "for type ", type);
    if (const auto* e = google::protobuf::DescriptorPool::generated_pool()
                            ->FindEnumTypeByName(type)) {
      std::vector<std::string> names;
      for (int i = 0; i < e->value_count(); ++i) {
        names.push_back(e->value(i)->name());
      }
      absl::StrAppend(&what, " (one of ", absl::StrJoin(names, ", "), ")");
    }
  }
  return what;
}

// Turns protobuf's JSON error (which carries no line or column) into
// "SOURCE:LINE:COLUMN: what", locating the token or field in `text`.
//
// protobuf 3.21 reports three shapes of error:
//  - syntax: "What.\n<up to 20 characters each side>\n<spaces>^";
//  - a value: "(path.to.field): invalid value … for type …";
//  - an unknown field: "(path.to.message) name: Cannot find field." or,
//    at the top, "name: Cannot find field.".
std::string DescribeJsonError(const google::protobuf::Descriptor* root,
                              absl::string_view text, absl::string_view source,
                              absl::string_view message) {
  if (auto syntax = DescribeJsonSyntaxError(text, source, message)) {
    return *syntax;
  }
  JsonFieldIndex index(text);
  std::vector<std::string> path;
  absl::string_view rest;
  if (!SplitErrorPath(message, &path, &rest)) {
    return absl::StrCat(source, ": ", message);
  }
  if (absl::EndsWith(rest, ": Cannot find field.")) {
    return DescribeUnknownField(root, index, text, source, path, rest);
  }

  std::string what = ValueErrorText(path, rest);
  // "… oneof field 'source' is already set. Cannot set 'text' for type
  // oneof": the second of the two fields is the culprit.
  if (const size_t cannot = rest.find("Cannot set '");
      cannot != absl::string_view::npos) {
    absl::string_view name = rest.substr(cannot + 12);
    name = name.substr(0, name.find('\''));
    if (absl::EndsWith(what, " for type oneof")) {
      what.resize(what.size() - std::strlen(" for type oneof"));
    }
    path.emplace_back(name.data(), name.size());
    auto field = index.Find(path, /*last=*/true);
    if (!field) return absl::StrCat(source, ": ", what);
    return Located(source, text, field->key_offset, what);
  }

  if (path.empty()) return Located(source, text, index.root_offset(), rest);
  auto field = index.Find(path, /*last=*/false);
  if (!field) return absl::StrCat(source, ": ", what);
  return Located(source, text, field->value_offset, what);
}

}  // namespace

ConfigFormat FormatForPath(absl::string_view path) {
  const std::string lower = absl::AsciiStrToLower(path);
  if (absl::EndsWith(lower, ".json")) return ConfigFormat::kJson;
  for (const char* ext :
       {".txtpb", ".textproto", ".textpb", ".pbtxt", ".cfg"}) {
    if (absl::EndsWith(lower, ext)) return ConfigFormat::kText;
  }
  return ConfigFormat::kAuto;
}

absl::Status ParseConfigMessage(absl::string_view text,
                                absl::string_view source, ConfigFormat format,
                                google::protobuf::Message* message) {
  message->Clear();
  if (format == ConfigFormat::kAuto) {
    absl::string_view stripped = absl::StripLeadingAsciiWhitespace(text);
    format = !stripped.empty() && stripped.front() == '{' ? ConfigFormat::kJson
                                                          : ConfigFormat::kText;
  }
  if (format == ConfigFormat::kJson) {
    google::protobuf::util::JsonParseOptions options;
    options.ignore_unknown_fields = false;
    const auto status = google::protobuf::util::JsonStringToMessage(
        google::protobuf::StringPiece(text.data(), text.size()), message,
        options);
    if (!status.ok()) {
      return absl::InvalidArgumentError(DescribeJsonError(
          message->GetDescriptor(), text, source,
          absl::string_view(status.message().data(), status.message().size())));
    }
    return absl::OkStatus();
  }
  FirstError errors;
  google::protobuf::TextFormat::Parser parser;
  parser.RecordErrorsTo(&errors);
  parser.AllowUnknownField(false);
  if (!parser.ParseFromString(std::string(text), message)) {
    return absl::InvalidArgumentError(
        errors.has_error() ? absl::StrCat(source, ":", errors.Describe(text))
                           : absl::StrCat(source, ": not a valid ",
                                          message->GetDescriptor()->name()));
  }
  return absl::OkStatus();
}

absl::StatusOr<v1::SessionConfig> ParseSessionConfig(absl::string_view text,
                                                     absl::string_view source,
                                                     ConfigFormat format) {
  v1::SessionConfig config;
  absl::Status status = ParseConfigMessage(text, source, format, &config);
  if (!status.ok()) return status;
  return config;
}

absl::StatusOr<std::string> ReadTextFile(const std::string& path) {
  struct stat st;
  if (stat(path.c_str(), &st) != 0) {
    const int err = errno;
    const std::string why =
        absl::StrCat("cannot read ", path, ": ", std::strerror(err));
    if (err == ENOENT || err == ENOTDIR) return absl::NotFoundError(why);
    if (err == EACCES) return absl::PermissionDeniedError(why);
    return absl::InvalidArgumentError(why);
  }
  if (S_ISDIR(st.st_mode)) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot read ", path, ": it is a directory"));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int err = errno;
    const std::string why =
        absl::StrCat("cannot read ", path, ": ", std::strerror(err));
    if (err == EACCES) return absl::PermissionDeniedError(why);
    return absl::InvalidArgumentError(why);
  }
  std::ostringstream contents;
  contents << in.rdbuf();
  if (in.bad()) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot read ", path, ": read error"));
  }
  return contents.str();
}

absl::StatusOr<v1::SessionConfig> LoadSessionConfig(const std::string& path) {
  auto text = ReadTextFile(path);
  if (!text.ok()) return text.status();
  return ParseSessionConfig(*text, path, FormatForPath(path));
}

}  // namespace umwelt::client
