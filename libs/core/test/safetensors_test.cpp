#include "dancecraft/core/safetensors.hpp"

#include <gtest/gtest.h>

#include <cstring>

#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"

namespace dancecraft::core {
namespace {

std::string make_file(const std::string& header, const std::string& data) {
  std::string out(8, '\0');
  std::uint64_t n = header.size();
  for (int i = 0; i < 8; ++i) out[i] = static_cast<char>((n >> (8 * i)) & 0xff);
  return out + header + data;
}

std::string floats_bytes(std::initializer_list<float> v) {
  std::string s(v.size() * 4, '\0');
  std::memcpy(s.data(), std::data(v), s.size());
  return s;
}

TEST(SafeTensors, ReadsFloatAndQuantizedTensors) {
  std::string data = floats_bytes({1.5f, -2.f, 3.f, 0.25f});  // w (2x2) at 0..16
  data += floats_bytes({0.5f});                               // q scale at 16..20
  data += std::string{'\x02', '\xfe', '\x7f'};                // q int8 at 20..23
  const std::string header =
      R"({"w":{"dtype":"F32","shape":[2,2],"data_offsets":[0,16]},)"
      R"("q.weight_scale":{"dtype":"F32","shape":[1],"data_offsets":[16,20]},)"
      R"("q.weight_q":{"dtype":"I8","shape":[3],"data_offsets":[20,23]},)"
      R"("__metadata__":{"licence":"test"}})";
  SafeTensors st(make_file(header, data), "mem");
  EXPECT_EQ(st.floats("w", {2, 2}), (std::vector<float>{1.5f, -2.f, 3.f, 0.25f}));
  EXPECT_EQ(st.dequantized_weight("q"), (std::vector<float>{1.f, -1.f, 63.5f}));
  EXPECT_EQ(st.metadata().at("licence"), "test");
  EXPECT_THROW(st.floats("w", {4}), Error);
  EXPECT_THROW(st.at("missing"), Error);
}

TEST(SafeTensors, RefusesMalformedFiles) {
  EXPECT_THROW(SafeTensors(std::string("abc"), "short"), Error);
  // header length pointing past the end
  EXPECT_THROW(SafeTensors(make_file("{}", "").substr(0, 9), "cut"), Error);
  EXPECT_THROW(SafeTensors(make_file("[1,2]", ""), "array"), Error);
  EXPECT_THROW(
      SafeTensors(make_file(R"({"a":{"dtype":"F16","shape":[1],"data_offsets":[0,2]}})", "xx"),
                  "f16"),
      Error);
  // byte range does not match the shape
  EXPECT_THROW(
      SafeTensors(make_file(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,4]}})", "abcd"),
                  "size"),
      Error);
  // range outside the data
  EXPECT_THROW(
      SafeTensors(make_file(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})", "abcd"),
                  "range"),
      Error);
  try {
    SafeTensors(make_file("{not json", ""), "named.safetensors");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("named.safetensors"), std::string::npos);
  }
}

TEST(SafeTensors, OpensTheSharedBeatNetWeights) {
  const auto path = resolve_models_dir(std::nullopt) / "beatnet" / "beatnet_model_1.safetensors";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "no " << path;
  SafeTensors st(path);
  EXPECT_EQ(st.names().size(), 14u);
  const auto w = st.floats("lstm.weight_ih_l0", {600, 150});
  double sum = 0;
  for (float v : w) sum += std::abs(v);
  EXPECT_GT(sum, 1.0);
}

}  // namespace
}  // namespace dancecraft::core
