#pragma once
// Reader for the safetensors format (8-byte little-endian header length, a JSON header
// {name: {dtype, shape, data_offsets}}, then raw little-endian C-order data), which is how
// ../shared/models ships every pretrained weight. The file is memory-mapped; tensors are
// views into the map, so a SafeTensors object must outlive the spans it hands out.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace dancecraft::core {

class MappedFile;

enum class DType { kF32, kI8, kI32 };

struct TensorView {
  DType dtype = DType::kF32;
  std::vector<std::int64_t> shape;
  const std::byte* data = nullptr;  // into the map; alignment is not guaranteed
  std::size_t bytes = 0;

  std::int64_t elements() const;
};

class SafeTensors {
 public:
  // Throws Error naming the path on a missing file, a truncated or malformed header, an
  // unknown dtype, a shape that does not match its byte range, or ranges outside the file.
  explicit SafeTensors(const std::filesystem::path& path);
  // Parses bytes held by the caller (tests, fuzzing); `source` names them in errors.
  SafeTensors(std::string_view bytes, std::string source);
  ~SafeTensors();
  SafeTensors(SafeTensors&&) noexcept;
  SafeTensors& operator=(SafeTensors&&) noexcept;

  const std::string& source() const { return source_; }
  bool contains(const std::string& name) const { return tensors_.count(name) != 0; }
  std::vector<std::string> names() const;
  const std::map<std::string, std::string>& metadata() const { return metadata_; }

  // Throws Error naming the file and tensor if it is absent.
  const TensorView& at(const std::string& name) const;

  // Copies a tensor out as float: F32 as is, I8/I32 converted (no scale applied).
  // `expect_shape` (if not empty) must match exactly, else Error.
  std::vector<float> floats(const std::string& name,
                            const std::vector<std::int64_t>& expect_shape = {}) const;
  // An int8 tensor `name.weight_q` times its per-tensor `name.weight_scale`[0], or, if the
  // file has a float `name.weight`, that one. Lets callers ignore which layers were quantized.
  std::vector<float> dequantized_weight(const std::string& name,
                                        const std::vector<std::int64_t>& expect_shape = {}) const;
  std::vector<std::int32_t> ints(const std::string& name) const;

 private:
  void parse(std::string_view bytes);

  std::string source_;
  std::unique_ptr<MappedFile> map_;
  std::map<std::string, TensorView> tensors_;
  std::map<std::string, std::string> metadata_;
};

}  // namespace dancecraft::core
