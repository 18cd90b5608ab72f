#include "json_input.hpp"

#include <cmath>
#include <set>

#include "dancecraft/core/error.hpp"

namespace dancecraft::server {

namespace {

std::string type_name(const nlohmann::json& v) {
  if (v.is_number_integer() || v.is_number_unsigned()) return "an integer";
  if (v.is_number_float()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_boolean()) return "a boolean";
  if (v.is_null()) return "null";
  if (v.is_array()) return "an array";
  return "an object";
}

std::string short_quote(std::string_view s) {
  std::string out = "'";
  for (const char c : s.substr(0, 40)) out += (c >= 0x20 && c < 0x7f) ? c : '?';
  return out + (s.size() > 40 ? "...'" : "'");
}

}  // namespace

nlohmann::json parse_object(std::string_view text, std::string_view source, std::size_t max_bytes,
                            int max_depth) {
  if (text.size() > max_bytes)
    fail(source, "a message of " + std::to_string(text.size()) + " bytes (at most " +
                     std::to_string(max_bytes) + ")");
  // Keys seen in each open object, innermost last; the callback sees every key as it is read.
  std::vector<std::set<std::string>> open;
  std::string problem;
  const nlohmann::json::parser_callback_t check =
      [&](int depth, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
        using E = nlohmann::json::parse_event_t;
        if (!problem.empty()) return false;
        if (depth > max_depth) {
          problem = "nested deeper than " + std::to_string(max_depth);
          return false;
        }
        if (event == E::object_start)
          open.emplace_back();
        else if (event == E::object_end && !open.empty())
          open.pop_back();
        else if (event == E::key && !open.empty() &&
                 !open.back().insert(parsed.get<std::string>()).second)
          problem = "field " + short_quote(parsed.get<std::string>()) + " given twice";
        return problem.empty();
      };
  nlohmann::json j = nlohmann::json::parse(text.begin(), text.end(), check, false);
  if (!problem.empty()) fail(source, problem);
  if (j.is_discarded()) fail(source, "not JSON (or not UTF-8, or a number out of range)");
  if (!j.is_object()) fail(source, "not a JSON object");
  return j;
}

Schema& Schema::number(std::string name, double min, double max, bool required) {
  fields_.push_back({std::move(name), Kind::kNumber, required, min, max, {}});
  return *this;
}
Schema& Schema::integer(std::string name, double min, double max, bool required) {
  fields_.push_back({std::move(name), Kind::kInteger, required, min, max, {}});
  return *this;
}
Schema& Schema::boolean(std::string name, bool required) {
  fields_.push_back({std::move(name), Kind::kBoolean, required, 0, 0, {}});
  return *this;
}
Schema& Schema::text(std::string name, std::size_t max_length, bool required) {
  fields_.push_back(
      {std::move(name), Kind::kText, required, 0, static_cast<double>(max_length), {}});
  return *this;
}
Schema& Schema::one_of(std::string name, std::initializer_list<std::string_view> values,
                       bool required) {
  Field f{std::move(name), Kind::kOneOf, required, 0, 0, {}};
  for (std::string_view v : values) f.values.emplace_back(v);
  fields_.push_back(std::move(f));
  return *this;
}

void Schema::validate(const nlohmann::json& object) const {
  if (!object.is_object()) fail(source_, "not a JSON object");
  for (const auto& [key, value] : object.items()) {
    bool known = false;
    for (const Field& f : fields_) known = known || f.name == key;
    if (!known) fail(source_, "unknown field " + short_quote(key));
  }
  for (const Field& f : fields_) {
    const auto it = object.find(f.name);
    if (it == object.end()) {
      if (f.required) fail(source_, "field '" + f.name + "' is missing");
      continue;
    }
    const nlohmann::json& v = *it;
    const std::string field = "field '" + f.name + "'";
    switch (f.kind) {
      case Kind::kNumber:
      case Kind::kInteger: {
        if (!v.is_number()) fail(source_, field + ": expected a number, got " + type_name(v));
        const double d = v.get<double>();
        if (!std::isfinite(d) || d < f.min || d > f.max)
          fail(source_, field + ": " + std::to_string(d) + " is outside " + std::to_string(f.min) +
                            ".." + std::to_string(f.max));
        if (f.kind == Kind::kInteger && d != std::floor(d))
          fail(source_, field + ": expected a whole number");
        break;
      }
      case Kind::kBoolean:
        if (!v.is_boolean()) fail(source_, field + ": expected true or false, got " + type_name(v));
        break;
      case Kind::kText:
        if (!v.is_string()) fail(source_, field + ": expected a string, got " + type_name(v));
        if (v.get_ref<const std::string&>().size() > static_cast<std::size_t>(f.max))
          fail(source_, field + ": longer than " + std::to_string(static_cast<std::size_t>(f.max)) +
                            " characters");
        break;
      case Kind::kOneOf: {
        if (!v.is_string()) fail(source_, field + ": expected a string, got " + type_name(v));
        const auto& s = v.get_ref<const std::string&>();
        bool ok = false;
        std::string allowed;
        for (const std::string& a : f.values) {
          ok = ok || a == s;
          allowed += (allowed.empty() ? "" : " or ") + a;
        }
        if (!ok) fail(source_, field + ": " + short_quote(s) + " (use " + allowed + ")");
        break;
      }
    }
  }
}

AudioHeader parse_audio_header(std::string_view text) {
  static const Schema schema = Schema("audio header")
                                   .number("rate", 8000, 192000)
                                   .integer("channels", 1, 32, false)
                                   .one_of("format", {"f32", "s16"});
  const nlohmann::json j = parse_object(text, schema.source(), 1024, 2);
  schema.validate(j);
  AudioHeader h;
  h.rate = j.at("rate").get<double>();
  if (const auto it = j.find("channels"); it != j.end())
    h.channels = static_cast<int>(it->get<double>());
  if (const auto it = j.find("format"); it != j.end())
    h.format = it->get_ref<const std::string&>() == "s16" ? SampleFormat::kS16 : SampleFormat::kF32;
  return h;
}

}  // namespace dancecraft::server
