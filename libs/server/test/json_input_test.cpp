// Strict JSON from the network: the audio header's schema, and the parser's refusals, each
// naming the field or the fault.
#include "json_input.hpp"

#include <gtest/gtest.h>

#include "dancecraft/core/error.hpp"

namespace dancecraft::server {
namespace {

std::string refusal(std::string_view text) {
  try {
    parse_audio_header(text);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(JsonInput, ReadsAValidAudioHeader) {
  const AudioHeader h = parse_audio_header(R"({"rate": 44100, "channels": 2, "format": "s16"})");
  EXPECT_EQ(h.rate, 44100);
  EXPECT_EQ(h.channels, 2);
  EXPECT_EQ(h.format, SampleFormat::kS16);
  const AudioHeader d = parse_audio_header(R"({"rate": 48000.0})");
  EXPECT_EQ(d.channels, 1);
  EXPECT_EQ(d.format, SampleFormat::kF32);
}

TEST(JsonInput, NamesTheFieldOfAWrongType) {
  // The input that ended the process before issue 25: a field of the wrong type.
  EXPECT_NE(refusal(R"({"rate": "48000"})").find("field 'rate': expected a number, got a string"),
            std::string::npos);
  EXPECT_NE(refusal(R"({"rate": 48000, "channels": "2"})").find("field 'channels'"),
            std::string::npos);
  EXPECT_NE(refusal(R"({"rate": 48000, "channels": 1.5})").find("whole number"), std::string::npos);
  EXPECT_NE(refusal(R"({"rate": 48000, "format": 3})").find("field 'format'"), std::string::npos);
  EXPECT_NE(refusal(R"({"rate": [48000]})").find("got an array"), std::string::npos);
  EXPECT_NE(refusal(R"({"rate": null})").find("got null"), std::string::npos);
  EXPECT_NE(refusal(R"({"rate": {"a": 1}})").find("got an object"), std::string::npos);
  EXPECT_NE(refusal(R"({"rate": true})").find("got a boolean"), std::string::npos);
}

TEST(JsonInput, RefusesOutOfRangeMissingAndUnknownFields) {
  EXPECT_NE(refusal(R"({"rate": 5})").find("field 'rate'"), std::string::npos);
  EXPECT_NE(refusal(R"({"rate": 1e300})").find("outside"), std::string::npos);
  EXPECT_NE(refusal(R"({"rate": -48000})").find("outside"), std::string::npos);
  EXPECT_NE(refusal(R"({"rate": 48000, "channels": 0})").find("field 'channels'"),
            std::string::npos);
  EXPECT_NE(refusal(R"({"rate": 48000, "channels": 33})").find("field 'channels'"),
            std::string::npos);
  EXPECT_NE(refusal(R"({"rate": 48000, "channels": 4294967297})").find("field 'channels'"),
            std::string::npos);
  EXPECT_NE(refusal(R"({"channels": 1})").find("'rate' is missing"), std::string::npos);
  EXPECT_NE(refusal(R"({"rate": 48000, "format": "mp3"})").find("use f32 or s16"),
            std::string::npos);
  EXPECT_NE(refusal(R"({"rate": 48000, "volume": 11})").find("unknown field 'volume'"),
            std::string::npos);
}

TEST(JsonInput, RefusesWhatIsNotOneStrictObject) {
  EXPECT_NE(refusal("{not json").find("not JSON"), std::string::npos);
  EXPECT_NE(refusal("[48000]").find("not a JSON object"), std::string::npos);
  EXPECT_NE(refusal("48000").find("not a JSON object"), std::string::npos);
  EXPECT_NE(refusal(R"({"rate": NaN})").find("not JSON"), std::string::npos);
  EXPECT_NE(refusal(R"({"rate": Infinity})").find("not JSON"), std::string::npos);
  EXPECT_NE(refusal(R"({"rate": 1e400})").find("not JSON"),
            std::string::npos);  // overflows a double
  EXPECT_NE(refusal(R"({"rate": 48000, "rate": 8})").find("'rate' given twice"), std::string::npos);
  EXPECT_NE(refusal(R"({"rate": 48000, "x": [[[[1]]]]})").find("nested deeper"), std::string::npos);
  EXPECT_NE(refusal("{\"rate\": 48000, \"format\": \"\xff\xfe\"}").find("not JSON"),
            std::string::npos);  // not UTF-8
  EXPECT_NE(refusal(std::string(2000, ' ') + "{}").find("bytes (at most"), std::string::npos);
  EXPECT_NE(refusal(R"({"rate": 48000} {"rate": 8000})").find("not JSON"),
            std::string::npos);  // two objects
}

TEST(JsonInput, ParseObjectFindsDuplicatesAtAnyDepth) {
  EXPECT_THROW(parse_object(R"({"a": {"b": 1, "b": 2}})", "test"), Error);
  EXPECT_NO_THROW(
      parse_object(R"({"a": {"b": 1}, "c": {"b": 2}})", "test"));  // same key, other objects
  EXPECT_NO_THROW(parse_object(R"({"a": [{"b": 1}, {"b": 2}]})", "test"));
}

TEST(JsonInput, SchemaChecksEveryKind) {
  const Schema s =
      Schema("edge announcement").text("url", 10).number("viewers", 0, 100).boolean("leaving");
  EXPECT_NO_THROW(s.validate(nlohmann::json::parse(R"({"url": "http://a", "viewers": 3})")));
  EXPECT_NO_THROW(
      s.validate(nlohmann::json::parse(R"({"url": "http://a", "viewers": 3, "leaving": true})")));
  EXPECT_THROW(s.validate(nlohmann::json::parse(R"({"url": "http://abcdefgh", "viewers": 3})")),
               Error);
  EXPECT_THROW(
      s.validate(nlohmann::json::parse(R"({"url": "http://a", "viewers": 3, "leaving": 1})")),
      Error);
  EXPECT_THROW(s.validate(nlohmann::json::parse(R"({"url": 7, "viewers": 3})")), Error);
}

}  // namespace
}  // namespace dancecraft::server
