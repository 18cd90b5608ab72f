#include "dancecraft/core/safetensors.hpp"

#include <cstring>
#include <nlohmann/json.hpp>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/mapped_file.hpp"

namespace dancecraft::core {
namespace {

// A header larger than this is not a weight file of ours; refuse before parsing it.
constexpr std::uint64_t kMaxHeaderBytes = 64ull << 20;

std::size_t dtype_size(DType t) {
  switch (t) {
    case DType::kF32:
      return 4;
    case DType::kI8:
      return 1;
    case DType::kI32:
      return 4;
  }
  return 1;
}

std::string shape_text(const std::vector<std::int64_t>& s) {
  std::string out = "[";
  for (std::size_t i = 0; i < s.size(); ++i) out += (i ? "," : "") + std::to_string(s[i]);
  return out + "]";
}

}  // namespace

std::int64_t TensorView::elements() const {
  std::int64_t n = 1;
  for (std::int64_t d : shape) n *= d;
  return n;
}

SafeTensors::SafeTensors(const std::filesystem::path& path)
    : source_(path.string()), map_(std::make_unique<MappedFile>(path)) {
  parse(map_->bytes());
}

SafeTensors::SafeTensors(std::string_view bytes, std::string source) : source_(std::move(source)) {
  parse(bytes);
}

SafeTensors::~SafeTensors() = default;
SafeTensors::SafeTensors(SafeTensors&&) noexcept = default;
SafeTensors& SafeTensors::operator=(SafeTensors&&) noexcept = default;

void SafeTensors::parse(std::string_view bytes) {
  if (bytes.size() < 8)
    fail(source_, "not a safetensors file (shorter than its 8-byte header length)");
  std::uint64_t header_len = 0;
  for (int i = 7; i >= 0; --i)
    header_len = (header_len << 8) | static_cast<unsigned char>(bytes[i]);
  if (header_len > kMaxHeaderBytes || header_len > bytes.size() - 8)
    fail(source_, "safetensors header length " + std::to_string(header_len) + " exceeds the file");
  const std::string_view header = bytes.substr(8, header_len);
  const std::byte* data = reinterpret_cast<const std::byte*>(bytes.data()) + 8 + header_len;
  const std::uint64_t data_size = bytes.size() - 8 - header_len;

  nlohmann::json j = nlohmann::json::parse(header, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) fail(source_, "safetensors header is not a JSON object");
  for (auto& [name, entry] : j.items()) {
    if (name == "__metadata__") {
      if (entry.is_object())
        for (auto& [k, v] : entry.items())
          if (v.is_string()) metadata_[k] = v.get<std::string>();
      continue;
    }
    const std::string where = source_ + ": tensor '" + name + "'";
    if (!entry.is_object() || !entry.contains("dtype") || !entry.contains("shape") ||
        !entry.contains("data_offsets"))
      fail(where, "needs dtype, shape and data_offsets");
    const auto& dt = entry["dtype"];
    const auto& shape = entry["shape"];
    const auto& offs = entry["data_offsets"];
    if (!dt.is_string() || !shape.is_array() || !offs.is_array() || offs.size() != 2)
      fail(where, "malformed dtype, shape or data_offsets");
    TensorView t;
    const std::string dts = dt.get<std::string>();
    if (dts == "F32")
      t.dtype = DType::kF32;
    else if (dts == "I8")
      t.dtype = DType::kI8;
    else if (dts == "I32")
      t.dtype = DType::kI32;
    else
      fail(where, "unsupported dtype " + dts);
    std::uint64_t count = 1;
    for (const auto& d : shape) {
      if (!d.is_number_unsigned() || d.get<std::uint64_t>() > (1ull << 40))
        fail(where, "shape entries must be non-negative integers");
      t.shape.push_back(static_cast<std::int64_t>(d.get<std::uint64_t>()));
      count *= d.get<std::uint64_t>();
      if (count > (1ull << 40)) fail(where, "shape is too large");
    }
    if (!offs[0].is_number_unsigned() || !offs[1].is_number_unsigned())
      fail(where, "data_offsets must be non-negative integers");
    const std::uint64_t begin = offs[0].get<std::uint64_t>();
    const std::uint64_t end = offs[1].get<std::uint64_t>();
    if (begin > end || end > data_size) fail(where, "data_offsets lie outside the file");
    if (end - begin != count * dtype_size(t.dtype))
      fail(where, "byte range of " + std::to_string(end - begin) + " does not match shape " +
                      shape_text(t.shape));
    t.data = data + begin;
    t.bytes = end - begin;
    tensors_.emplace(name, std::move(t));
  }
}

std::vector<std::string> SafeTensors::names() const {
  std::vector<std::string> out;
  for (const auto& [k, v] : tensors_) out.push_back(k);
  return out;
}

const TensorView& SafeTensors::at(const std::string& name) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end()) fail(source_, "has no tensor '" + name + "'");
  return it->second;
}

std::vector<float> SafeTensors::floats(const std::string& name,
                                       const std::vector<std::int64_t>& expect_shape) const {
  const TensorView& t = at(name);
  if (!expect_shape.empty() && t.shape != expect_shape)
    fail(source_, "tensor '" + name + "' has shape " + shape_text(t.shape) + ", expected " +
                      shape_text(expect_shape));
  const auto n = static_cast<std::size_t>(t.elements());
  std::vector<float> out(n);
  switch (t.dtype) {
    case DType::kF32:
      std::memcpy(out.data(), t.data, n * 4);
      break;
    case DType::kI8:
      for (std::size_t i = 0; i < n; ++i)
        out[i] = static_cast<float>(static_cast<std::int8_t>(t.data[i]));
      break;
    case DType::kI32:
      for (std::size_t i = 0; i < n; ++i) {
        std::int32_t v;
        std::memcpy(&v, t.data + 4 * i, 4);
        out[i] = static_cast<float>(v);
      }
      break;
  }
  return out;
}

std::vector<float> SafeTensors::dequantized_weight(
    const std::string& name, const std::vector<std::int64_t>& expect_shape) const {
  if (contains(name + ".weight")) return floats(name + ".weight", expect_shape);
  std::vector<float> w = floats(name + ".weight_q", expect_shape);
  const std::vector<float> scale = floats(name + ".weight_scale");
  if (scale.size() != 1) fail(source_, "tensor '" + name + ".weight_scale' must hold one value");
  for (float& v : w) v *= scale[0];
  return w;
}

std::vector<std::int32_t> SafeTensors::ints(const std::string& name) const {
  const TensorView& t = at(name);
  if (t.dtype != DType::kI32) fail(source_, "tensor '" + name + "' is not I32");
  std::vector<std::int32_t> out(static_cast<std::size_t>(t.elements()));
  std::memcpy(out.data(), t.data, out.size() * 4);
  return out;
}

}  // namespace dancecraft::core
