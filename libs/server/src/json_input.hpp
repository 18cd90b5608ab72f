#pragma once
// JSON that arrives from the network, read strictly: one object, a bounded size and depth, no
// duplicate keys (two parsers would disagree on which one counts), and every field checked
// against a schema for its type and range before anything reads it. nlohmann's parser already
// refuses invalid UTF-8, NaN/Infinity literals and numbers that overflow a double. Every
// refusal is an Error that names the message and the field. Private to the server.
#include <cstddef>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace dancecraft::server {

// Parses `text` as a JSON object, at most `max_bytes` long and `max_depth` deep, with no key
// twice in one object. Throws Error("source: why").
nlohmann::json parse_object(std::string_view text, std::string_view source,
                            std::size_t max_bytes = 4096, int max_depth = 4);

// The fields one message may have. validate() refuses unknown fields, missing required ones,
// wrong types and values out of range, naming the field.
class Schema {
 public:
  explicit Schema(std::string source) : source_(std::move(source)) {}
  Schema& number(std::string name, double min, double max, bool required = true);
  Schema& integer(std::string name, double min, double max, bool required = true);
  Schema& boolean(std::string name, bool required = false);
  Schema& text(std::string name, std::size_t max_length, bool required = true);
  Schema& one_of(std::string name, std::initializer_list<std::string_view> values,
                 bool required = false);
  void validate(const nlohmann::json& object) const;
  const std::string& source() const { return source_; }

 private:
  enum class Kind : std::uint8_t { kNumber, kInteger, kBoolean, kText, kOneOf };
  struct Field {
    std::string name;
    Kind kind;
    bool required;
    double min = 0, max = 0;
    std::vector<std::string> values;
  };
  std::string source_;
  std::vector<Field> fields_;
};

// The audio socket's header: {"rate": Hz, "channels": n, "format": "f32" | "s16"}.
enum class SampleFormat : std::uint8_t { kF32, kS16 };
struct AudioHeader {
  double rate = 0;
  int channels = 1;
  SampleFormat format = SampleFormat::kF32;
};
AudioHeader parse_audio_header(std::string_view text);

}  // namespace dancecraft::server
