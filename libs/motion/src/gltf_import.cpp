// glTF 2.0 / GLB / VRM rig and animation import. tinygltf parses the JSON and the buffers;
// everything read from them (indices, ranges, counts, values) is checked here, because
// tinygltf 2.7 validates little beyond the JSON syntax.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"
#include "dancecraft/motion/gltf.hpp"
#include "glb_container.hpp"

// The tinygltf implementation lives in this file only. Pixels are never needed, so stb_image
// is not compiled in: images get a no-op loader and untrusted image bytes are never decoded.
// (Debian also ships libtinygltf.so; the definitions here take precedence when linking.) The
// pragmas matter only where the header is not a system header, e.g. a vendored copy.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wpedantic"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wunused-variable"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wimplicit-fallthrough"
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include <tiny_gltf.h>
#pragma GCC diagnostic pop

#include <meshoptimizer.h>
#include <nlohmann/json.hpp>

namespace dancecraft::motion {
namespace {

static_assert(std::endian::native == std::endian::little,
              "GLB headers and accessor bytes are read in place as little-endian");

using Bytes = glb::Bytes;

// Limits that keep a hostile file from exhausting memory; real rigs are far below them.
constexpr std::size_t kMaxViewBytes = std::size_t{512} << 20;     // one decoded bufferView
constexpr std::size_t kMaxAccessorFloats = std::size_t{1} << 27;  // one accessor, as floats
constexpr double kMaxFrames = 1'000'000.0;                        // one clip
constexpr double kMaxMotionCells = static_cast<double>(1 << 24);  // frames x joints
// Below this a detected key rate means sparse hand-set keys, not a baking rate.
constexpr float kMinDetectedFps = 10.0f;
constexpr float kFallbackFps = 30.0f;
// A joint whose sampled offset moves further than this from its rest offset (in skeleton
// units) makes the clip carry per-joint translations.
constexpr float kMovedOffset = 1e-4f;

constexpr const char* kMeshopt = "EXT_meshopt_compression";
constexpr const char* kStubUri = "data:application/octet-stream;base64,AAAA";

// ---------------------------------------------------------------------------------------
// Loading with tinygltf

bool is_meshopt_fallback(const nlohmann::json& buffer) {
  if (!buffer.is_object() || buffer.contains("uri")) return false;
  const auto ext = buffer.find("extensions");
  if (ext == buffer.end() || !ext->is_object()) return false;
  const auto meshopt = ext->find(kMeshopt);
  if (meshopt == ext->end() || !meshopt->is_object()) return false;
  const auto fallback = meshopt->find("fallback");
  return fallback != meshopt->end() && fallback->is_boolean() && fallback->get<bool>();
}

// tinygltf gives a GLB buffer without "uri" the BIN chunk and rejects it when its byteLength
// is larger. EXT_meshopt_compression fallback buffers are exactly that: a declared size (20 MB
// in the VALID avatars) with no bytes behind it, to be filled by a decoder. Each is pointed
// at a 3-byte data URI so that tinygltf loads the file; the views that use it are decoded from
// their compressed source instead (ViewReader). Nothing is returned when no buffer needs it.
std::optional<std::string> stub_meshopt_fallbacks(std::string_view json) {
  if (json.find(kMeshopt) == std::string_view::npos) return std::nullopt;
  try {
    nlohmann::json doc = nlohmann::json::parse(json.begin(), json.end(), nullptr, false);
    if (doc.is_discarded() || !doc.is_object()) return std::nullopt;  // tinygltf reports it
    const auto buffers = doc.find("buffers");
    if (buffers == doc.end() || !buffers->is_array()) return std::nullopt;
    bool changed = false;
    for (auto& buffer : *buffers) {
      if (!is_meshopt_fallback(buffer)) continue;
      buffer["uri"] = kStubUri;
      buffer["byteLength"] = 3;
      changed = true;
    }
    if (changed) return doc.dump();
  } catch (const std::exception&) {
    // Invalid UTF-8 and the like: leave the text alone and let tinygltf report it.
  }
  return std::nullopt;
}

bool skip_image(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                const unsigned char*, int, void*) {
  return true;
}

// Input given as bytes has no folder to resolve a uri against; refusing every file access
// also keeps fuzzed input from reading the disk.
bool refuse_exists(const std::string&, void*) { return false; }
std::string keep_path(const std::string& path, void*) { return path; }
bool refuse_read(std::vector<unsigned char>*, std::string* err, const std::string& path, void*) {
  if (err) *err += "external file '" + path + "' is not read for input given as bytes\n";
  return false;
}
bool refuse_write(std::string*, const std::string&, const std::vector<unsigned char>&, void*) {
  return false;
}

// tinygltf's messages end lines with '\n'; one line reads better inside ours.
std::string one_line(std::string text) {
  std::replace(text.begin(), text.end(), '\n', ' ');
  while (!text.empty() && text.back() == ' ') text.pop_back();
  if (text.size() > 600) text = text.substr(0, 600) + "...";
  return text.empty() ? "no reason given" : text;
}

// ---------------------------------------------------------------------------------------
// Caps (GltfLimits)

// The top-level arrays whose length is capped.
struct CountedArray {
  const char* key;
  std::size_t GltfLimits::*cap;
  const char* cap_name;
};
constexpr CountedArray kCounted[] = {
    {"nodes", &GltfLimits::max_nodes, "max_nodes"},
    {"skins", &GltfLimits::max_skins, "max_skins"},
    {"meshes", &GltfLimits::max_meshes, "max_meshes"},
    {"accessors", &GltfLimits::max_accessors, "max_accessors"},
    {"bufferViews", &GltfLimits::max_buffer_views, "max_buffer_views"},
    {"buffers", &GltfLimits::max_buffers, "max_buffers"},
    {"animations", &GltfLimits::max_animations, "max_animations"},
};
constexpr std::size_t kNoArray = std::size(kCounted);

// Counts the elements of the capped arrays and the nesting depth without building a
// document, stopping at the first cap passed. Syntax errors end the scan quietly: tinygltf
// reports them in its own words.
class CapScan final : public nlohmann::json_sax<nlohmann::json> {
 public:
  explicit CapScan(const GltfLimits& limits) : limits_(limits) {}

  bool null() override { return value(); }
  bool boolean(bool) override { return value(); }
  bool number_integer(number_integer_t) override { return value(); }
  bool number_unsigned(number_unsigned_t) override { return value(); }
  bool number_float(number_float_t, const string_t&) override { return value(); }
  bool string(string_t&) override { return value(); }
  bool binary(binary_t&) override { return value(); }
  bool start_object(std::size_t) override { return open(false); }
  bool end_object() override { return close(); }
  bool start_array(std::size_t) override { return open(true); }
  bool end_array() override { return close(); }
  bool key(string_t& k) override {
    if (depth_ == 1) top_key_ = k;
    return true;
  }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override {
    return false;
  }

  // What was over a cap, or "" when nothing was.
  std::string over() const {
    if (too_deep_)
      return "JSON nested more than " + std::to_string(limits_.max_json_depth) +
             " levels deep (GltfLimits::max_json_depth)";
    if (over_ == kNoArray) return "";
    const CountedArray& c = kCounted[over_];
    return "more than " + std::to_string(limits_.*c.cap) + " " + c.key +
           " (GltfLimits::" + c.cap_name + ")";
  }

 private:
  // An element directly inside a capped top-level array is one more of that kind.
  bool value() {
    if (depth_ != 2 || counting_ == kNoArray) return true;
    if (++counts_[counting_] <= limits_.*kCounted[counting_].cap) return true;
    over_ = counting_;
    return false;
  }
  bool open(bool array) {
    if (!value()) return false;
    if (++depth_ > limits_.max_json_depth) {
      too_deep_ = true;
      return false;
    }
    if (depth_ == 2) {
      counting_ = kNoArray;
      for (std::size_t i = 0; array && i < kNoArray; ++i)
        if (top_key_ == kCounted[i].key) counting_ = i;
    }
    return true;
  }
  bool close() {
    if (depth_ == 2) counting_ = kNoArray;
    --depth_;
    return true;
  }

  const GltfLimits& limits_;
  std::size_t depth_ = 0;
  std::string top_key_;
  std::size_t counting_ = kNoArray;
  std::size_t counts_[kNoArray] = {};
  std::size_t over_ = kNoArray;
  bool too_deep_ = false;
};

void check_caps(std::string_view json, const GltfLimits& limits, std::string_view source) {
  CapScan scan(limits);
  nlohmann::json::sax_parse(json.begin(), json.end(), &scan, nlohmann::json::input_format_t::json,
                            false);
  if (const std::string over = scan.over(); !over.empty())
    fail(source, "refused: " + over + "; this importer reads no larger glTF");
}

// Bytes the import holds decoded, against GltfLimits::max_decoded_bytes; taken before each
// allocation so that a file over the cap is refused before it is decoded.
class DecodeBudget {
 public:
  DecodeBudget(std::size_t cap, std::string_view source) : cap_(cap), source_(source) {}
  void take(std::size_t bytes, const std::string& what) {
    if (bytes > cap_ - used_)
      fail(source_, "refused: " + what + " would bring the decoded data to more than " +
                        std::to_string(cap_) + " bytes (GltfLimits::max_decoded_bytes)");
    used_ += bytes;
  }

 private:
  std::size_t cap_, used_ = 0;
  std::string_view source_;
};

enum class Container { kGlb, kJson };

// Parses the file with tinygltf. `folder` resolves external buffers of a file on disk;
// without it no other file is read.
tinygltf::Model load_model(Bytes bytes, Container kind, std::string_view source,
                           const std::optional<std::filesystem::path>& folder,
                           const GltfLimits& limits) {
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(skip_image, nullptr);
  if (!folder)
    loader.SetFsCallbacks({refuse_exists, keep_path, refuse_read, refuse_write, nullptr});
  const std::string base = folder ? folder->string() : std::string();

  std::vector<unsigned char> patched;
  std::string text;
  Bytes input = bytes;
  if (kind == Container::kGlb) {
    const glb::Layout g = glb::check(bytes, source);
    check_caps(g.json, limits, source);
    input = bytes.first(g.length);
    if (auto json = stub_meshopt_fallbacks(g.json)) {
      patched = glb::with_json_chunk(bytes, g, std::move(*json), source);
      input = patched;
    }
  } else {
    text.assign(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    check_caps(text, limits, source);
    if (auto json = stub_meshopt_fallbacks(text)) text = std::move(*json);
  }
  if (input.size() > std::numeric_limits<unsigned>::max() ||
      text.size() > std::numeric_limits<unsigned>::max())
    fail(source, "glTF input larger than 4 GiB");

  tinygltf::Model model;
  std::string err, warn;
  bool ok = false;
  try {
    ok = kind == Container::kGlb
             ? loader.LoadBinaryFromMemory(&model, &err, &warn, input.data(),
                                           static_cast<unsigned>(input.size()), base)
             : loader.LoadASCIIFromString(&model, &err, &warn, text.data(),
                                          static_cast<unsigned>(text.size()), base);
  } catch (const std::exception& e) {
    fail(source, std::string("glTF could not be parsed: ") + e.what());
  }
  if (!ok) fail(source, "glTF could not be parsed: " + one_line(err + warn));
  return model;
}

// Required extensions that change only data this importer never reads (mesh attributes,
// materials, textures, lights), or that it decodes itself (EXT_meshopt_compression).
bool can_handle_required(std::string_view name) {
  static constexpr std::string_view kHandled[] = {
      "EXT_meshopt_compression", "KHR_mesh_quantization",      "EXT_texture_webp",
      "KHR_texture_basisu",      "KHR_draco_mesh_compression", "KHR_texture_transform",
      "KHR_lights_punctual",     "EXT_mesh_gpu_instancing",    "EXT_texture_avif"};
  return name.starts_with("KHR_materials_") ||
         std::find(std::begin(kHandled), std::end(kHandled), name) != std::end(kHandled);
}

void check_required_extensions(const tinygltf::Model& model, std::string_view source) {
  for (const std::string& name : model.extensionsRequired)
    if (!can_handle_required(name))
      fail(source, "requires the glTF extension " + name + ", which this importer cannot decode");
}

template <class T>
const T& at_index(const std::vector<T>& items, int index, std::string_view kind,
                  std::string_view source) {
  if (index < 0 || static_cast<std::size_t>(index) >= items.size())
    fail(source, std::string(kind) + " index " + std::to_string(index) + " is out of range (" +
                     std::to_string(items.size()) + " in the file)");
  return items[static_cast<std::size_t>(index)];
}

// A non-negative integer from a JSON number held by tinygltf, or -1 if it is none.
long long whole_number(const tinygltf::Value& v) {
  if (!v.IsNumber()) return -1;
  const double d = v.GetNumberAsDouble();
  if (!(d >= 0.0) || d > 9.0e15 || d != std::floor(d)) return -1;
  return static_cast<long long>(d);
}

// ---------------------------------------------------------------------------------------
// Buffer views, decoded when EXT_meshopt_compression compressed them

class ViewReader {
 public:
  ViewReader(const tinygltf::Model& model, DecodeBudget& budget, std::string_view source)
      : model_(model), budget_(budget), source_(source) {}

  // The bytes of a buffer view; decoded (once) when it is meshopt-compressed.
  Bytes view(int index) {
    const auto& bv = at_index(model_.bufferViews, index, "bufferView", source_);
    if (const auto it = decoded_.find(index); it != decoded_.end()) return it->second;
    const auto ext = bv.extensions.find(kMeshopt);
    if (ext == bv.extensions.end()) return plain(bv, index);
    return decoded_.emplace(index, decode(bv, ext->second, index)).first->second;
  }

 private:
  std::string name(int index) const { return "bufferView " + std::to_string(index); }

  Bytes range(int buffer, std::size_t offset, std::size_t length, const std::string& what) {
    const auto& b = at_index(model_.buffers, buffer, what + ": buffer", source_);
    if (b.uri == kStubUri)
      fail(source_, what + " reads buffer " + std::to_string(buffer) + ", an " + kMeshopt +
                        " fallback that holds no data");
    if (offset > b.data.size() || length > b.data.size() - offset)
      fail(source_, what + ": bytes " + std::to_string(offset) + "+" + std::to_string(length) +
                        " lie outside buffer " + std::to_string(buffer) + " (" +
                        std::to_string(b.data.size()) + " bytes)");
    return Bytes(b.data).subspan(offset, length);
  }

  Bytes plain(const tinygltf::BufferView& bv, int index) {
    return range(bv.buffer, bv.byteOffset, bv.byteLength, name(index));
  }

  std::size_t field(const tinygltf::Value& ext, const char* key, std::optional<std::size_t> dflt,
                    const std::string& what) const {
    const long long v = whole_number(ext.Get(key));
    if (v >= 0) return static_cast<std::size_t>(v);
    if (dflt && !ext.Has(key)) return *dflt;
    fail(source_, what + ": '" + key + "' is missing or not a size");
  }
  static std::string text(const tinygltf::Value& ext, const char* key, const char* dflt) {
    const tinygltf::Value& v = ext.Get(key);
    return v.IsString() ? v.Get<std::string>() : std::string(dflt);
  }

  // Decodes per the EXT_meshopt_compression spec: the extension names the compressed bytes
  // (buffer, byteOffset, byteLength) and the result (count elements of byteStride bytes).
  std::vector<unsigned char> decode(const tinygltf::BufferView& bv, const tinygltf::Value& ext,
                                    int index) {
    const std::string what = name(index) + " (" + kMeshopt + ")";
    if (!ext.IsObject()) fail(source_, what + ": the extension is not an object");
    const std::size_t buffer = field(ext, "buffer", std::nullopt, what);
    const std::size_t offset = field(ext, "byteOffset", 0, what);
    const std::size_t length = field(ext, "byteLength", std::nullopt, what);
    const std::size_t stride = field(ext, "byteStride", std::nullopt, what);
    const std::size_t count = field(ext, "count", std::nullopt, what);
    const std::string mode = text(ext, "mode", "");
    const std::string filter = text(ext, "filter", "NONE");
    if (buffer > static_cast<std::size_t>(std::numeric_limits<int>::max()))
      fail(source_, what + ": buffer index out of range");
    const Bytes src = range(static_cast<int>(buffer), offset, length, what);
    if (count == 0 || stride == 0 || count > kMaxViewBytes / stride)
      fail(source_, what + ": count x byteStride must be between 1 byte and 512 MiB");
    budget_.take(count * stride, what);
    std::vector<unsigned char> out(count * stride);
    int rc = 0;
    if (mode == "ATTRIBUTES") {
      if (stride % 4 != 0 || stride > 256)
        fail(source_, what + ": ATTRIBUTES needs a byteStride that is a multiple of 4, up to 256");
      rc = meshopt_decodeVertexBuffer(out.data(), count, stride, src.data(), src.size());
    } else if (mode == "TRIANGLES" || mode == "INDICES") {
      if (stride != 2 && stride != 4) fail(source_, what + ": indices need a byteStride of 2 or 4");
      if (mode == "TRIANGLES" && count % 3 != 0)
        fail(source_, what + ": TRIANGLES needs a count that is a multiple of 3");
      rc = mode == "TRIANGLES"
               ? meshopt_decodeIndexBuffer(out.data(), count, stride, src.data(), src.size())
               : meshopt_decodeIndexSequence(out.data(), count, stride, src.data(), src.size());
    } else {
      fail(source_, what + ": unknown mode '" + mode + "'");
    }
    if (rc != 0)
      fail(source_, what + ": the compressed data is corrupt (meshoptimizer error " +
                        std::to_string(rc) + ")");
    unfilter(out, count, stride, mode, filter, what);
    if (bv.byteLength < out.size()) out.resize(bv.byteLength);
    return out;
  }

  // The filters undo a lossy pre-encoding (unit vectors, quaternions, floats as 2^E*M); each
  // is defined only for ATTRIBUTES and for certain strides, which meshoptimizer asserts.
  void unfilter(std::vector<unsigned char>& data, std::size_t count, std::size_t stride,
                const std::string& mode, const std::string& filter, const std::string& what) {
    if (filter == "NONE") return;
    if (mode != "ATTRIBUTES") fail(source_, what + ": filter " + filter + " needs ATTRIBUTES");
    if (filter == "OCTAHEDRAL" && (stride == 4 || stride == 8))
      meshopt_decodeFilterOct(data.data(), count, stride);
    else if (filter == "QUATERNION" && stride == 8)
      meshopt_decodeFilterQuat(data.data(), count, stride);
    else if (filter == "EXPONENTIAL" && stride % 4 == 0)
      meshopt_decodeFilterExp(data.data(), count, stride);
    else
      fail(source_, what + ": filter '" + filter + "' with byteStride " + std::to_string(stride) +
                        " is not defined");
  }

  const tinygltf::Model& model_;
  DecodeBudget& budget_;
  std::string_view source_;
  std::map<int, std::vector<unsigned char>> decoded_;
};

// ---------------------------------------------------------------------------------------
// Accessors

int components_of(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return 1;
    case TINYGLTF_TYPE_VEC2:
      return 2;
    case TINYGLTF_TYPE_VEC3:
      return 3;
    case TINYGLTF_TYPE_VEC4:
      return 4;
    case TINYGLTF_TYPE_MAT4:
      return 16;
    default:
      return 0;  // MAT2 / MAT3 have column padding and nothing here reads them
  }
}

std::size_t component_bytes(int component_type) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return 4;
    default:
      return 0;
  }
}

template <class T>
T load_as(const unsigned char* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// One component as float. Normalized integers map to [0, 1] or [-1, 1] by the glTF rules
// (animation rotations may be stored that way, and KHR_mesh_quantization widens their use).
float component(const unsigned char* p, int component_type, bool normalized) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return load_as<float>(p);
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      const float v = load_as<std::int8_t>(p);
      return normalized ? std::max(v / 127.0f, -1.0f) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: {
      const float v = load_as<std::uint8_t>(p);
      return normalized ? v / 255.0f : v;
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      const float v = load_as<std::int16_t>(p);
      return normalized ? std::max(v / 32767.0f, -1.0f) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      const float v = load_as<std::uint16_t>(p);
      return normalized ? v / 65535.0f : v;
    }
    default:
      return static_cast<float>(load_as<std::uint32_t>(p));
  }
}

// True when `count` elements of `element` bytes, `stride` apart from `offset`, fit in `size`.
bool fits(std::size_t offset, std::size_t stride, std::size_t element, std::size_t count,
          std::size_t size) {
  if (count == 0) return offset <= size;
  if (offset > size || element > size - offset) return false;
  return (count - 1) <= (size - offset - element) / stride;
}

class AccessorReader {
 public:
  AccessorReader(const tinygltf::Model& model, ViewReader& views, DecodeBudget& budget,
                 std::string_view source)
      : model_(model), views_(views), budget_(budget), source_(source) {}

  // All elements of an accessor of type `want`, as floats, element-major. `what` names the
  // use in errors ("animation 'Walk' sampler 3 output").
  std::vector<float> read(int index, int want, const std::string& what) {
    const auto& a = at_index(model_.accessors, index, what + ": accessor", source_);
    const std::string name = what + " (accessor " + std::to_string(index) + ")";
    const int width = components_of(a.type);
    if (a.type != want || width == 0) fail(source_, name + " has the wrong type");
    const std::size_t bytes = component_bytes(a.componentType);
    if (bytes == 0) fail(source_, name + " has an unknown component type");
    if (a.count > kMaxAccessorFloats / static_cast<std::size_t>(width))
      fail(source_, name + ": count " + std::to_string(a.count) + " is too large");
    budget_.take(a.count * static_cast<std::size_t>(width) * sizeof(float), name);
    std::vector<float> values(a.count * static_cast<std::size_t>(width), 0.0f);
    if (a.bufferView >= 0) read_dense(a, width, bytes, name, values);
    if (a.sparse.isSparse) read_sparse(a, width, bytes, name, values);
    for (std::size_t i = 0; i < values.size(); ++i)
      if (!std::isfinite(values[i]))
        fail(source_, name + " holds a non-finite value at element " +
                          std::to_string(i / static_cast<std::size_t>(width)));
    return values;
  }

 private:
  void read_dense(const tinygltf::Accessor& a, int width, std::size_t bytes,
                  const std::string& name, std::vector<float>& values) {
    const Bytes view = views_.view(a.bufferView);
    const std::size_t element = bytes * static_cast<std::size_t>(width);
    const std::size_t declared =
        model_.bufferViews[static_cast<std::size_t>(a.bufferView)].byteStride;
    const std::size_t stride = declared != 0 ? declared : element;
    if (stride < element) fail(source_, name + ": byteStride is smaller than one element");
    if (!fits(a.byteOffset, stride, element, a.count, view.size()))
      fail(source_, name + ": " + std::to_string(a.count) + " elements from byte " +
                        std::to_string(a.byteOffset) + " run past the end of its bufferView (" +
                        std::to_string(view.size()) + " bytes)");
    for (std::size_t k = 0; k < a.count; ++k) {
      const unsigned char* p = view.data() + a.byteOffset + k * stride;
      for (int c = 0; c < width; ++c)
        values[k * static_cast<std::size_t>(width) + static_cast<std::size_t>(c)] =
            component(p + static_cast<std::size_t>(c) * bytes, a.componentType, a.normalized);
    }
  }

  // Sparse accessors replace chosen elements of the dense (or all-zero) base.
  void read_sparse(const tinygltf::Accessor& a, int width, std::size_t bytes,
                   const std::string& name, std::vector<float>& values) {
    const auto& s = a.sparse;
    const std::size_t index_bytes = component_bytes(s.indices.componentType);
    if (s.count < 0 || static_cast<std::size_t>(s.count) > a.count || s.indices.byteOffset < 0 ||
        s.values.byteOffset < 0 || index_bytes == 0 ||
        s.indices.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT ||
        s.indices.componentType == TINYGLTF_COMPONENT_TYPE_BYTE ||
        s.indices.componentType == TINYGLTF_COMPONENT_TYPE_SHORT)
      fail(source_, name + ": invalid sparse storage");
    const auto count = static_cast<std::size_t>(s.count);
    const std::size_t element = bytes * static_cast<std::size_t>(width);
    const Bytes iv = views_.view(s.indices.bufferView);
    const Bytes vv = views_.view(s.values.bufferView);
    const auto io = static_cast<std::size_t>(s.indices.byteOffset);
    const auto vo = static_cast<std::size_t>(s.values.byteOffset);
    if (!fits(io, index_bytes, index_bytes, count, iv.size()) ||
        !fits(vo, element, element, count, vv.size()))
      fail(source_, name + ": sparse data runs past the end of its bufferView");
    for (std::size_t k = 0; k < count; ++k) {
      const auto at = static_cast<std::size_t>(
          component(iv.data() + io + k * index_bytes, s.indices.componentType, false));
      if (at >= a.count) fail(source_, name + ": sparse index out of range");
      for (int c = 0; c < width; ++c)
        values[at * static_cast<std::size_t>(width) + static_cast<std::size_t>(c)] =
            component(vv.data() + vo + k * element + static_cast<std::size_t>(c) * bytes,
                      a.componentType, a.normalized);
    }
  }

  const tinygltf::Model& model_;
  ViewReader& views_;
  DecodeBudget& budget_;
  std::string_view source_;
};

// ---------------------------------------------------------------------------------------
// Nodes

struct Trs {
  Vec3 t = Vec3::Zero();
  Quat r = Quat::Identity();
  Vec3 s = Vec3::Ones();
};

Eigen::Affine3f affine_of(const Trs& x) {
  Eigen::Affine3f a = Eigen::Affine3f::Identity();
  a.linear() = x.r.toRotationMatrix() * x.s.asDiagonal();
  a.translation() = x.t;
  return a;
}

bool all_finite(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double d) { return std::isfinite(d); });
}

// A node matrix split into translation, rotation and scale (a mirror goes into scale x).
Trs trs_from_matrix(const std::vector<double>& m) {
  const Eigen::Matrix4d mat = Eigen::Map<const Eigen::Matrix4d>(m.data());  // column-major
  const Eigen::Matrix3d linear = mat.topLeftCorner<3, 3>();
  Eigen::Vector3d scale(linear.col(0).norm(), linear.col(1).norm(), linear.col(2).norm());
  if (linear.determinant() < 0.0) scale.x() = -scale.x();
  Trs out;
  out.t = mat.block<3, 1>(0, 3).cast<float>();
  out.s = scale.cast<float>();
  if (scale.cwiseAbs().minCoeff() > 1e-12) {
    const Eigen::Matrix3d rotation = linear * scale.cwiseInverse().asDiagonal();
    out.r = Eigen::Quaterniond(rotation).normalized().cast<float>();
  }
  return out;
}

Trs rest_trs(const tinygltf::Node& n, int index, std::string_view source) {
  const std::string what = "node " + std::to_string(index) + " (" + n.name + ")";
  if (!all_finite(n.matrix) || !all_finite(n.translation) || !all_finite(n.rotation) ||
      !all_finite(n.scale))
    fail(source, what + " has a non-finite transform");
  if (!n.matrix.empty()) {
    if (n.matrix.size() != 16) fail(source, what + ": a matrix needs 16 numbers");
    return trs_from_matrix(n.matrix);
  }
  if ((!n.translation.empty() && n.translation.size() != 3) ||
      (!n.rotation.empty() && n.rotation.size() != 4) || (!n.scale.empty() && n.scale.size() != 3))
    fail(source, what + ": translation, rotation or scale has the wrong length");
  Trs out;
  if (!n.translation.empty())
    out.t = Eigen::Vector3d(n.translation[0], n.translation[1], n.translation[2]).cast<float>();
  if (!n.scale.empty()) out.s = Eigen::Vector3d(n.scale[0], n.scale[1], n.scale[2]).cast<float>();
  if (!n.rotation.empty()) {
    const Eigen::Quaterniond q(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);
    if (q.norm() < 1e-6) fail(source, what + " has a zero-length rotation");
    out.r = q.normalized().cast<float>();
  }
  return out;
}

// Parent node of every node (-1 for scene roots). A node with two parents or a cycle would
// make hierarchy walks ambiguous or endless, so both are errors.
std::vector<int> node_parents(const tinygltf::Model& model, std::string_view source) {
  const int n = static_cast<int>(model.nodes.size());
  std::vector<int> parent(static_cast<std::size_t>(n), -1);
  for (int i = 0; i < n; ++i)
    for (int c : model.nodes[static_cast<std::size_t>(i)].children) {
      if (c < 0 || c >= n)
        fail(source, "node " + std::to_string(i) + " lists child " + std::to_string(c) +
                         ", which does not exist");
      if (parent[static_cast<std::size_t>(c)] != -1 || c == i)
        fail(source, "node " + std::to_string(c) + " has more than one parent");
      parent[static_cast<std::size_t>(c)] = i;
    }
  // 0 = not yet seen, 1 = on the current walk up, 2 = known to reach a root.
  std::vector<unsigned char> state(static_cast<std::size_t>(n), 0);
  std::vector<int> walk;
  for (int i = 0; i < n; ++i) {
    walk.clear();
    int k = i;
    while (k >= 0 && state[static_cast<std::size_t>(k)] == 0) {
      state[static_cast<std::size_t>(k)] = 1;
      walk.push_back(k);
      k = parent[static_cast<std::size_t>(k)];
    }
    if (k >= 0 && state[static_cast<std::size_t>(k)] == 1)
      fail(source, "the node hierarchy has a cycle through node " + std::to_string(k));
    for (int w : walk) state[static_cast<std::size_t>(w)] = 2;
  }
  return parent;
}

// ---------------------------------------------------------------------------------------
// Which nodes are joints

// The skins' joints: the first skin's in its order, then those further skins add.
std::vector<int> skin_joints(const tinygltf::Model& model, std::string_view source) {
  std::vector<int> out;
  std::vector<char> seen(model.nodes.size(), 0);
  for (std::size_t s = 0; s < model.skins.size(); ++s)
    for (int j : model.skins[s].joints) {
      at_index(model.nodes, j, "skin " + std::to_string(s) + " joint node", source);
      if (seen[static_cast<std::size_t>(j)]) continue;
      seen[static_cast<std::size_t>(j)] = 1;
      out.push_back(j);
    }
  return out;
}

// VRM humanoid bones as (bone, node): VRM 1.0 keeps an object keyed by bone name, VRM 0.x an
// array of {bone, node}.
std::vector<std::pair<std::string, int>> vrm_humanoid(const tinygltf::Model& model,
                                                      std::string_view source) {
  std::vector<std::pair<std::string, int>> out;
  const auto add = [&](const std::string& bone, const tinygltf::Value& node) {
    const long long i = whole_number(node);
    if (i < 0 || static_cast<std::size_t>(i) >= model.nodes.size())
      fail(source, "VRM humanoid bone " + bone + " names no valid node");
    out.emplace_back(bone, static_cast<int>(i));
  };
  const auto humanoid_bones = [&](const char* ext) -> const tinygltf::Value* {
    const auto it = model.extensions.find(ext);
    if (it == model.extensions.end() || !it->second.IsObject()) return nullptr;
    const tinygltf::Value& humanoid = it->second.Get("humanoid");
    if (!humanoid.IsObject()) return nullptr;
    return &humanoid.Get("humanBones");
  };
  if (const tinygltf::Value* bones = humanoid_bones("VRMC_vrm"); bones && bones->IsObject()) {
    for (const std::string& bone : bones->Keys())
      if (const tinygltf::Value& b = bones->Get(bone); b.IsObject()) add(bone, b.Get("node"));
  } else if (const tinygltf::Value* list = humanoid_bones("VRM"); list && list->IsArray()) {
    for (std::size_t i = 0; i < list->ArrayLen(); ++i) {
      const tinygltf::Value& b = list->Get(static_cast<int>(i));
      if (b.IsObject() && b.Get("bone").IsString())
        add(b.Get("bone").Get<std::string>(), b.Get("node"));
    }
  }
  return out;
}

// A VRM without a skin (rigid parts parented to bones): its humanoid nodes and their
// ancestors, in node order, are the skeleton.
std::vector<int> humanoid_with_ancestors(const std::vector<std::pair<std::string, int>>& bones,
                                         const std::vector<int>& node_parent) {
  std::vector<char> take(node_parent.size(), 0);
  for (const auto& [bone, node] : bones)
    for (int k = node; k >= 0 && !take[static_cast<std::size_t>(k)];
         k = node_parent[static_cast<std::size_t>(k)])
      take[static_cast<std::size_t>(k)] = 1;
  std::vector<int> out;
  for (std::size_t i = 0; i < take.size(); ++i)
    if (take[i]) out.push_back(static_cast<int>(i));
  return out;
}

// ---------------------------------------------------------------------------------------
// Joint tree

struct JointTree {
  std::vector<int> nodes;    // node of each joint; -1 for an added root above separate trees
  std::vector<int> parents;  // nearest listed ancestor
};

std::vector<int> listed_parents(const std::vector<int>& nodes,
                                const std::vector<int>& node_parent) {
  std::unordered_map<int, int> slot;
  for (std::size_t j = 0; j < nodes.size(); ++j) slot.emplace(nodes[j], static_cast<int>(j));
  const bool added_root = !nodes.empty() && nodes[0] < 0;
  std::vector<int> parents(nodes.size(), -1);
  for (std::size_t j = 0; j < nodes.size(); ++j) {
    if (nodes[j] < 0) continue;
    int k = node_parent[static_cast<std::size_t>(nodes[j])];
    while (k >= 0 && !slot.count(k)) k = node_parent[static_cast<std::size_t>(k)];
    parents[j] = k >= 0 ? slot.at(k) : (added_root ? 0 : -1);
  }
  return parents;
}

bool is_ancestor(int ancestor, int node, const std::vector<int>& node_parent) {
  for (int k = node_parent[static_cast<std::size_t>(node)]; k >= 0;
       k = node_parent[static_cast<std::size_t>(k)])
    if (k == ancestor) return true;
  return false;
}

// Deepest node above all `roots`, or -1 when they sit in different scene trees.
int common_ancestor(const std::vector<int>& roots, const std::vector<int>& node_parent) {
  for (int a = node_parent[static_cast<std::size_t>(roots[0])]; a >= 0;
       a = node_parent[static_cast<std::size_t>(a)])
    if (std::all_of(roots.begin() + 1, roots.end(),
                    [&](int r) { return is_ancestor(a, r, node_parent); }))
      return a;
  return -1;
}

// Re-orders a one-root tree depth-first, keeping siblings in their listed order.
JointTree depth_first(const JointTree& t) {
  const std::size_t n = t.nodes.size();
  std::vector<std::vector<int>> children(n);
  int root = 0;
  for (std::size_t j = 0; j < n; ++j) {
    if (t.parents[j] < 0)
      root = static_cast<int>(j);
    else
      children[static_cast<std::size_t>(t.parents[j])].push_back(static_cast<int>(j));
  }
  std::vector<int> order, stack{root};
  while (!stack.empty()) {
    const int j = stack.back();
    stack.pop_back();
    order.push_back(j);
    const auto& c = children[static_cast<std::size_t>(j)];
    stack.insert(stack.end(), c.rbegin(), c.rend());
  }
  std::vector<int> new_index(n);
  for (std::size_t i = 0; i < n; ++i)
    new_index[static_cast<std::size_t>(order[i])] = static_cast<int>(i);
  JointTree out;
  for (int old : order) {
    out.nodes.push_back(t.nodes[static_cast<std::size_t>(old)]);
    const int p = t.parents[static_cast<std::size_t>(old)];
    out.parents.push_back(p < 0 ? -1 : new_index[static_cast<std::size_t>(p)]);
  }
  return out;
}

// The joints as one tree, parents first. Separate trees get their deepest common ancestor
// node as the root (or an added root when they share none), since a Skeleton has one root.
JointTree joint_tree(std::vector<int> nodes, const std::vector<int>& node_parent) {
  JointTree t{std::move(nodes), {}};
  t.parents = listed_parents(t.nodes, node_parent);
  std::vector<int> roots;
  for (std::size_t j = 0; j < t.nodes.size(); ++j)
    if (t.parents[j] < 0) roots.push_back(t.nodes[j]);
  if (roots.size() > 1) {
    t.nodes.insert(t.nodes.begin(), common_ancestor(roots, node_parent));
    t.parents = listed_parents(t.nodes, node_parent);
  }
  for (std::size_t j = 0; j < t.parents.size(); ++j)
    if (j == 0 ? t.parents[j] != -1 : t.parents[j] < 0 || t.parents[j] >= static_cast<int>(j))
      return depth_first(t);
  return t;
}

// ---------------------------------------------------------------------------------------
// Rig layout: how node transforms become joint-local rigid transforms

struct RigLayout {
  std::vector<int> nodes;
  std::vector<int> parents;
  // Nodes whose transforms make up each joint's local transform, top first: those below the
  // parent joint's node down to the joint's own. For the root they start at the scene root,
  // which is how ancestors (a Z-up armature, a 0.01 or 100x scale) are baked into it.
  std::vector<std::vector<int>> chains;
  // Per joint: its full rest world linear map expressed in its rigid frame (Rw^-1 * W). Scale
  // lives here; a child's local translation t becomes the rigid offset stretch[parent] * t.
  std::vector<Mat3> stretch;
  std::vector<Trs> rest;       // rest transform of every node (identity where unused)
  std::vector<char> in_chain;  // nodes that appear in some chain
};

struct Local {
  Quat rotation;
  Vec3 translation;
};

// A joint's rigid local transform for node transforms `pose`: rotations compose along its
// chain; the translation is the chain's full affine translation, carried into the parent's
// rigid frame. At rest this reproduces every joint's glTF world position exactly.
Local joint_local(const RigLayout& rig, std::size_t j, const std::vector<Trs>& pose) {
  Eigen::Affine3f chain = Eigen::Affine3f::Identity();
  Quat r = Quat::Identity();
  for (int n : rig.chains[j]) {
    const Trs& x = pose[static_cast<std::size_t>(n)];
    chain = chain * affine_of(x);
    r = r * x.r;
  }
  const int p = rig.parents[j];
  const Vec3 t = p < 0 ? Vec3(chain.translation())
                       : Vec3(rig.stretch[static_cast<std::size_t>(p)] * chain.translation());
  return {r.normalized(), t};
}

RigLayout rig_layout(const JointTree& tree, const tinygltf::Model& model,
                     const std::vector<int>& node_parent, std::string_view source) {
  RigLayout rig;
  rig.nodes = tree.nodes;
  rig.parents = tree.parents;
  rig.rest.assign(model.nodes.size(), Trs{});
  rig.in_chain.assign(model.nodes.size(), 0);
  const std::size_t J = tree.nodes.size();
  for (std::size_t j = 0; j < J; ++j) {
    const int p = tree.parents[j];
    const int stop = p < 0 ? -1 : tree.nodes[static_cast<std::size_t>(p)];
    std::vector<int> chain;
    for (int k = tree.nodes[j]; k >= 0 && k != stop; k = node_parent[static_cast<std::size_t>(k)])
      chain.push_back(k);
    std::reverse(chain.begin(), chain.end());
    for (int n : chain) {
      rig.rest[static_cast<std::size_t>(n)] =
          rest_trs(model.nodes[static_cast<std::size_t>(n)], n, source);
      rig.in_chain[static_cast<std::size_t>(n)] = 1;
    }
    rig.chains.push_back(std::move(chain));
  }
  // Full (scaled) and rigid rest world transforms, parents first, give each joint's stretch.
  std::vector<Eigen::Affine3f> full(J);
  std::vector<Quat> rigid(J);
  for (std::size_t j = 0; j < J; ++j) {
    const int p = tree.parents[j];
    full[j] = p < 0 ? Eigen::Affine3f::Identity() : full[static_cast<std::size_t>(p)];
    rigid[j] = p < 0 ? Quat::Identity() : rigid[static_cast<std::size_t>(p)];
    for (int n : rig.chains[j]) {
      full[j] = full[j] * affine_of(rig.rest[static_cast<std::size_t>(n)]);
      rigid[j] = rigid[j] * rig.rest[static_cast<std::size_t>(n)].r;
    }
    rig.stretch.push_back(rigid[j].conjugate().toRotationMatrix() * full[j].linear());
  }
  return rig;
}

// Node names, made unique because Skeleton::find and validate need them to be.
std::vector<std::string> joint_names(const RigLayout& rig, const tinygltf::Model& model) {
  std::vector<std::string> names;
  std::unordered_map<std::string, int> uses;
  for (int n : rig.nodes) {
    std::string name = n < 0 ? "scene_root" : model.nodes[static_cast<std::size_t>(n)].name;
    if (name.empty()) name = "node_" + std::to_string(n);
    ++uses[name];
    names.push_back(std::move(name));
  }
  std::unordered_map<std::string, int> seen;
  for (std::size_t j = 0; j < names.size(); ++j)
    if (uses[names[j]] > 1 && seen[names[j]]++ > 0) names[j] += "#" + std::to_string(rig.nodes[j]);
  return names;
}

Skeleton rig_skeleton(const RigLayout& rig, const tinygltf::Model& model, std::string_view source) {
  Skeleton s;
  std::vector<std::string> names = joint_names(rig, model);
  for (std::size_t j = 0; j < rig.nodes.size(); ++j) {
    const Local l = joint_local(rig, j, rig.rest);
    s.add_joint(std::move(names[j]), rig.parents[j], l.translation, l.rotation);
  }
  s.validate(source);
  return s;
}

// ---------------------------------------------------------------------------------------
// Inverse bind matrices

Eigen::Matrix4f inverse_of(const Transform& t) {
  Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
  const Mat3 rt = t.rotation.conjugate().toRotationMatrix();
  m.topLeftCorner<3, 3>() = rt;
  m.block<3, 1>(0, 3) = -(rt * t.translation);
  return m;
}

// glTF's joint matrix is W_j * IBM_j with W_j the full (scaled) world transform. W_j equals
// the rigid FK transform times stretch_j, so stretch_j * IBM_j is the matrix that pairs with
// the rigid skeleton.
std::vector<Eigen::Matrix4f> inverse_binds(const RigLayout& rig, const Skeleton& skeleton,
                                           const tinygltf::Model& model, AccessorReader& reader,
                                           std::string_view source) {
  const std::size_t J = rig.nodes.size();
  std::vector<Eigen::Matrix4f> out(J, Eigen::Matrix4f::Identity());
  std::vector<char> done(J, 0);
  std::unordered_map<int, std::size_t> slot;
  for (std::size_t j = 0; j < J; ++j) slot.emplace(rig.nodes[j], j);
  for (std::size_t s = 0; s < model.skins.size(); ++s) {
    const auto& skin = model.skins[s];
    std::vector<float> m;
    if (skin.inverseBindMatrices >= 0) {
      m = reader.read(skin.inverseBindMatrices, TINYGLTF_TYPE_MAT4,
                      "skin " + std::to_string(s) + " inverseBindMatrices");
      if (m.size() < 16 * skin.joints.size())
        fail(source, "skin " + std::to_string(s) + " has fewer inverse bind matrices than joints");
    }
    for (std::size_t k = 0; k < skin.joints.size(); ++k) {
      const std::size_t j = slot.at(skin.joints[k]);
      if (done[j]) continue;
      done[j] = 1;
      Eigen::Matrix4f stretch = Eigen::Matrix4f::Identity();
      stretch.topLeftCorner<3, 3>() = rig.stretch[j];
      Eigen::Matrix4f ibm = Eigen::Matrix4f::Identity();  // glTF's default when none is given
      if (!m.empty()) ibm = Eigen::Map<const Eigen::Matrix4f>(m.data() + 16 * k);
      out[j] = stretch * ibm;
    }
  }
  std::vector<Transform> world(J);
  rest_pose(skeleton, world);
  for (std::size_t j = 0; j < J; ++j)
    if (!done[j]) out[j] = inverse_of(world[j]);
  return out;
}

// ---------------------------------------------------------------------------------------
// Animations

enum class Interpolation { kLinear, kStep, kCubic };

struct Curve {
  std::vector<float> times;
  std::vector<float> values;  // per key: the value, or (in-tangent, value, out-tangent)
  int width = 0;              // 4 for rotations (x, y, z, w), 3 for translations
  Interpolation mode = Interpolation::kLinear;
};

struct Channel {
  int node = -1;
  bool rotation = false;
  Curve curve;
};

struct Clip {
  std::string name;
  std::vector<Channel> channels;
};

Interpolation interpolation_of(const std::string& s, const std::string& what,
                               std::string_view source) {
  if (s.empty() || s == "LINEAR") return Interpolation::kLinear;
  if (s == "STEP") return Interpolation::kStep;
  if (s == "CUBICSPLINE") return Interpolation::kCubic;
  fail(source, what + ": unknown interpolation '" + s + "'");
}

Curve read_curve(const tinygltf::AnimationSampler& sampler, bool rotation, AccessorReader& reader,
                 const std::string& what, std::string_view source) {
  Curve c;
  c.mode = interpolation_of(sampler.interpolation, what, source);
  c.width = rotation ? 4 : 3;
  c.times = reader.read(sampler.input, TINYGLTF_TYPE_SCALAR, what + " input");
  if (c.times.empty()) fail(source, what + " has no keys");
  for (std::size_t k = 1; k < c.times.size(); ++k)
    if (c.times[k] < c.times[k - 1]) fail(source, what + ": key times decrease");
  c.values = reader.read(sampler.output, rotation ? TINYGLTF_TYPE_VEC4 : TINYGLTF_TYPE_VEC3,
                         what + " output");
  const std::size_t per_key = c.mode == Interpolation::kCubic ? 3 : 1;
  if (c.values.size() != c.times.size() * per_key * static_cast<std::size_t>(c.width))
    fail(source, what + ": output has " + std::to_string(c.values.size() / c.width) +
                     " elements for " + std::to_string(c.times.size()) + " keys");
  if (rotation)
    for (std::size_t k = 0; k < c.times.size(); ++k) {
      const float* q = c.values.data() + (k * per_key + (per_key == 3 ? 1 : 0)) * 4;
      if (Eigen::Map<const Eigen::Vector4f>(q).norm() < 1e-6f)
        fail(source, what + ": zero-length rotation at key " + std::to_string(k));
    }
  return c;
}

// The rotation and translation channels that move chain nodes. Scale channels are not
// applied: the skeleton is rigid (Motion has no scale), the rigs here key scale 1 throughout,
// and rest scales are already folded into the offsets. Weight (morph) channels are not rig data.
Clip read_clip(const tinygltf::Model& model, int index, const RigLayout& rig,
               AccessorReader& reader, std::string_view source) {
  const auto& a = model.animations[static_cast<std::size_t>(index)];
  Clip clip;
  clip.name = a.name.empty() ? "animation_" + std::to_string(index) : a.name;
  for (std::size_t c = 0; c < a.channels.size(); ++c) {
    const auto& ch = a.channels[c];
    const bool rotation = ch.target_path == "rotation";
    if (ch.target_node < 0 || (!rotation && ch.target_path != "translation")) continue;
    at_index(model.nodes, ch.target_node, "animation channel target node", source);
    if (!rig.in_chain[static_cast<std::size_t>(ch.target_node)]) continue;
    const std::string what = "animation '" + clip.name + "' channel " + std::to_string(c);
    const auto& sampler = at_index(a.samplers, ch.sampler, what + ": sampler", source);
    clip.channels.push_back(
        {ch.target_node, rotation, read_curve(sampler, rotation, reader, what, source)});
  }
  return clip;
}

// Key rate the clips were baked at: the median key spacing in channels with 3+ keys (constant
// channels exported as 2 keys spanning the clip say nothing about it), rounded to a whole rate
// when within 2%. 0 when nothing tells.
float key_rate(const std::vector<const Curve*>& curves) {
  std::vector<float> dense, any;
  for (const Curve* c : curves)
    for (std::size_t k = 1; k < c->times.size(); ++k)
      if (const float d = c->times[k] - c->times[k - 1]; d > 1e-4f)
        (c->times.size() >= 3 ? dense : any).push_back(d);
  std::vector<float>& gaps = dense.empty() ? any : dense;
  if (gaps.empty()) return 0.0f;
  std::nth_element(gaps.begin(), gaps.begin() + static_cast<std::ptrdiff_t>(gaps.size() / 2),
                   gaps.end());
  const float rate = 1.0f / gaps[gaps.size() / 2];
  const float whole = std::round(rate);
  return std::abs(rate - whole) <= 0.02f * rate ? whole : rate;
}

std::vector<const Curve*> curves_of(const Clip& clip) {
  std::vector<const Curve*> out;
  for (const Channel& ch : clip.channels) out.push_back(&ch.curve);
  return out;
}

struct KeySpan {
  std::size_t k;  // last key at or before t (clamped to the first and last)
  float s;        // blend towards key k + 1
};

KeySpan locate(const std::vector<float>& times, float t) {
  if (t <= times.front()) return {0, 0.0f};
  if (t >= times.back()) return {times.size() - 1, 0.0f};
  const auto it = std::upper_bound(times.begin(), times.end(), t);
  const auto k = static_cast<std::size_t>(it - times.begin()) - 1;
  const float dt = times[k + 1] - times[k];
  return {k, dt > 0.0f ? (t - times[k]) / dt : 0.0f};
}

// Key k's part (0 in-tangent, 1 value, 2 out-tangent for CUBICSPLINE; the value otherwise).
Eigen::Vector4f key_part(const Curve& c, std::size_t k, int part) {
  const std::size_t element =
      c.mode == Interpolation::kCubic ? 3 * k + static_cast<std::size_t>(part) : k;
  Eigen::Vector4f v = Eigen::Vector4f::Zero();
  for (int i = 0; i < c.width; ++i)
    v[i] = c.values[element * static_cast<std::size_t>(c.width) + static_cast<std::size_t>(i)];
  return v;
}

Quat as_quat(const Eigen::Vector4f& v) { return Quat(v[3], v[0], v[1], v[2]); }

// The curve at time t; before the first key it holds the first value (Mesh2Motion's addon
// clips start at 1/24 s), after the last it holds the last.
Eigen::Vector4f sample(const Curve& c, float t, bool rotation) {
  const auto [k, s] = locate(c.times, t);
  const Eigen::Vector4f v0 = key_part(c, k, 1);
  if (c.mode == Interpolation::kStep || s <= 0.0f || k + 1 >= c.times.size()) return v0;
  const Eigen::Vector4f v1 = key_part(c, k + 1, 1);
  if (c.mode == Interpolation::kLinear)
    return rotation ? Eigen::Vector4f(
                          as_quat(v0).normalized().slerp(s, as_quat(v1).normalized()).coeffs())
                    : Eigen::Vector4f(v0 + s * (v1 - v0));
  // Cubic Hermite spline with tangents scaled by the key spacing (glTF 2.0, Appendix C).
  const float dt = c.times[k + 1] - c.times[k];
  const float s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * v0 + (s3 - 2 * s2 + s) * dt * key_part(c, k, 2) +
         (-2 * s3 + 3 * s2) * v1 + (s3 - s2) * dt * key_part(c, k + 1, 0);
}

// Samples a clip at `fps` from t = 0 to its last key: frames = floor(duration * fps + 0.5) + 1.
GltfAnimation sample_clip(const Clip& clip, const RigLayout& rig, const Skeleton& skeleton,
                          float fps, std::string_view source) {
  float duration = 0.0f;
  for (const Channel& ch : clip.channels) duration = std::max(duration, ch.curve.times.back());
  const double frames_d = std::floor(static_cast<double>(duration) * fps + 0.5) + 1.0;
  const std::size_t J = rig.nodes.size();
  if (frames_d > kMaxFrames || frames_d * static_cast<double>(J) > kMaxMotionCells)
    fail(source, "animation '" + clip.name + "': " + std::to_string(duration) + " s at " +
                     std::to_string(fps) + " fps is too many frames");
  const int frames = static_cast<int>(frames_d);
  Motion m = Motion::with_size(frames, static_cast<int>(J), fps);
  std::vector<Vec3> offsets(static_cast<std::size_t>(frames) * J);
  bool offsets_move = false;
  std::vector<Trs> pose = rig.rest;
  for (int f = 0; f < frames; ++f) {
    const float t = static_cast<float>(f) / fps;
    for (const Channel& ch : clip.channels) {
      const Eigen::Vector4f v = sample(ch.curve, t, ch.rotation);
      Trs& x = pose[static_cast<std::size_t>(ch.node)];
      if (ch.rotation)
        x.r = as_quat(v).normalized();
      else
        x.t = v.head<3>();
    }
    for (std::size_t j = 0; j < J; ++j) {
      const Local l = joint_local(rig, j, pose);
      // One hemisphere from frame to frame, so that interpolating frames takes the short way.
      m.rotation(f, static_cast<int>(j)) =
          f > 0 ? same_hemisphere(m.rotation(f - 1, static_cast<int>(j)), l.rotation) : l.rotation;
      offsets[static_cast<std::size_t>(f) * J + j] = l.translation;
      if (j > 0 && (l.translation - skeleton.offsets[j]).norm() > kMovedOffset) offsets_move = true;
    }
    m.root_translation[static_cast<std::size_t>(f)] = offsets[static_cast<std::size_t>(f) * J];
  }
  // IK-style rigs (feet and pole targets keyed in translation) need every joint's offset.
  if (offsets_move) m.joint_translation = std::move(offsets);
  m.validate(std::string(source) + ": animation '" + clip.name + "'");
  return {clip.name, std::move(m)};
}

std::vector<GltfAnimation> sample_animations(const tinygltf::Model& model, const RigLayout& rig,
                                             const Skeleton& skeleton, AccessorReader& reader,
                                             const GltfImportOptions& options,
                                             std::string_view source) {
  std::vector<Clip> clips;
  std::vector<const Curve*> all;
  for (std::size_t a = 0; a < model.animations.size(); ++a) {
    clips.push_back(read_clip(model, static_cast<int>(a), rig, reader, source));
    for (const Curve* c : curves_of(clips.back())) all.push_back(c);
  }
  // A clip of sparse keys (a 2-key T-pose) is sampled at the rate the file's other clips
  // were baked at.
  const float file_rate = key_rate(all);
  std::vector<GltfAnimation> out;
  for (const Clip& clip : clips) {
    float fps = options.fps.value_or(key_rate(curves_of(clip)));
    if (!options.fps && fps < kMinDetectedFps)
      fps = file_rate >= kMinDetectedFps ? file_rate : kFallbackFps;
    out.push_back(sample_clip(clip, rig, skeleton, fps, source));
  }
  return out;
}

// ---------------------------------------------------------------------------------------
// Which joints move a vertex (GltfRig::weighted), as the web client reads them from three.js'
// skinIndex / skinWeight (web/src/retarget.js, skeletonOf)

// Vertices read over the whole file; past it every joint counts (the weights are unknown), so
// accessors aliased many times over cannot make the read slow.
constexpr std::size_t kMaxWeightReads = std::size_t{1} << 26;

// Marks the joints of `skin` that vertices of one primitive put weight on; false (nothing
// marked) when the weights cannot be read here.
bool mark_weighted(const tinygltf::Model& model, ViewReader& views, int joints_accessor,
                   int weights_accessor, const tinygltf::Skin& skin,
                   const std::vector<int>& joint_of_node, std::vector<bool>& weighted,
                   std::size_t& reads) {
  const auto n_accessors = static_cast<int>(model.accessors.size());
  if (joints_accessor < 0 || joints_accessor >= n_accessors || weights_accessor < 0 ||
      weights_accessor >= n_accessors)
    return false;
  const auto& ja = model.accessors[static_cast<std::size_t>(joints_accessor)];
  const auto& wa = model.accessors[static_cast<std::size_t>(weights_accessor)];
  // Draco-compressed attributes have no bufferView; sparse weights are rare enough to skip.
  if (ja.bufferView < 0 || wa.bufferView < 0 || ja.sparse.isSparse || wa.sparse.isSparse ||
      ja.type != TINYGLTF_TYPE_VEC4 || wa.type != TINYGLTF_TYPE_VEC4 || ja.count != wa.count)
    return false;
  const std::size_t jb = component_bytes(ja.componentType), wb = component_bytes(wa.componentType);
  if (jb == 0 || wb == 0) return false;
  if (ja.count > kMaxWeightReads - reads) {
    reads = kMaxWeightReads;  // too much to read: every joint counts
    return false;
  }
  reads += ja.count;
  const Bytes jv = views.view(ja.bufferView), wv = views.view(wa.bufferView);
  const auto stride = [&](const tinygltf::Accessor& a, std::size_t element) {
    const std::size_t s = model.bufferViews[static_cast<std::size_t>(a.bufferView)].byteStride;
    return s != 0 ? s : element;
  };
  const std::size_t js = stride(ja, 4 * jb), ws = stride(wa, 4 * wb);
  if (js < 4 * jb || ws < 4 * wb || !fits(ja.byteOffset, js, 4 * jb, ja.count, jv.size()) ||
      !fits(wa.byteOffset, ws, 4 * wb, wa.count, wv.size()))
    return false;
  for (std::size_t v = 0; v < ja.count; ++v)
    for (std::size_t c = 0; c < 4; ++c) {
      const float w =
          component(wv.data() + wa.byteOffset + v * ws + c * wb, wa.componentType, wa.normalized);
      if (!(w > 0)) continue;
      const float j =
          component(jv.data() + ja.byteOffset + v * js + c * jb, ja.componentType, false);
      if (!(j >= 0) || j >= static_cast<float>(skin.joints.size())) continue;
      const int node = skin.joints[static_cast<std::size_t>(j)];
      if (node >= 0 && static_cast<std::size_t>(node) < joint_of_node.size() &&
          joint_of_node[static_cast<std::size_t>(node)] >= 0)
        weighted[static_cast<std::size_t>(joint_of_node[static_cast<std::size_t>(node)])] = true;
    }
  return true;
}

std::vector<bool> skin_weighted(const tinygltf::Model& model, const std::vector<int>& joint_nodes,
                                const std::vector<int>& node_parent, const GltfLimits& limits,
                                std::string_view source) {
  std::vector<int> joint_of_node(model.nodes.size(), -1);
  for (std::size_t j = 0; j < joint_nodes.size(); ++j)
    if (joint_nodes[j] >= 0)
      joint_of_node[static_cast<std::size_t>(joint_nodes[j])] = static_cast<int>(j);
  std::vector<bool> weighted(joint_nodes.size(), false);
  // Its own budget: what is decoded for the weights does not count against the rig's import.
  DecodeBudget budget(limits.max_decoded_bytes, source);
  ViewReader views(model, budget, source);
  bool skinned = false;
  std::size_t reads = 0;
  for (std::size_t n = 0; n < model.nodes.size(); ++n) {
    const tinygltf::Node& node = model.nodes[n];
    if (node.mesh < 0 || static_cast<std::size_t>(node.mesh) >= model.meshes.size()) continue;
    if (node.skin < 0 || static_cast<std::size_t>(node.skin) >= model.skins.size()) {
      // A rigid part carried by a bone (the monk's head mesh, the VRM robot's boxes).
      for (int p = static_cast<int>(n); p >= 0; p = node_parent[static_cast<std::size_t>(p)])
        if (joint_of_node[static_cast<std::size_t>(p)] >= 0) {
          weighted[static_cast<std::size_t>(joint_of_node[static_cast<std::size_t>(p)])] = true;
          break;
        }
      continue;
    }
    const tinygltf::Skin& skin = model.skins[static_cast<std::size_t>(node.skin)];
    for (const tinygltf::Primitive& prim :
         model.meshes[static_cast<std::size_t>(node.mesh)].primitives) {
      const auto j = prim.attributes.find("JOINTS_0"), w = prim.attributes.find("WEIGHTS_0");
      if (j == prim.attributes.end() || w == prim.attributes.end()) continue;
      skinned = true;
      bool read = false;
      try {
        read =
            mark_weighted(model, views, j->second, w->second, skin, joint_of_node, weighted, reads);
      } catch (const Error&) {  // a corrupt or over-budget meshopt view: weights unknown
      }
      if (read) continue;
      for (const int k : skin.joints)
        if (k >= 0 && static_cast<std::size_t>(k) < joint_of_node.size() &&
            joint_of_node[static_cast<std::size_t>(k)] >= 0)
          weighted[static_cast<std::size_t>(joint_of_node[static_cast<std::size_t>(k)])] = true;
    }
  }
  // With no skinned mesh at all (a skeleton, rigid parts on bones) every bone counts.
  if (!skinned || reads >= kMaxWeightReads) weighted.assign(joint_nodes.size(), true);
  return weighted;
}

// ---------------------------------------------------------------------------------------

GltfRig build_rig(const tinygltf::Model& model, std::string_view source,
                  const GltfImportOptions& options) {
  if (options.fps && !(*options.fps > 0.0f && *options.fps <= 10000.0f))
    fail(source, "the sampling rate must be positive");
  check_required_extensions(model, source);
  const std::vector<int> node_parent = node_parents(model, source);
  const auto humanoid = vrm_humanoid(model, source);
  std::vector<int> nodes = skin_joints(model, source);
  if (nodes.empty()) {
    if (humanoid.empty()) fail(source, "no skin (and no VRM humanoid): nothing to import as a rig");
    nodes = humanoid_with_ancestors(humanoid, node_parent);
  }
  const RigLayout rig =
      rig_layout(joint_tree(std::move(nodes), node_parent), model, node_parent, source);
  DecodeBudget budget(options.limits.max_decoded_bytes, source);
  for (std::size_t b = 0; b < model.buffers.size(); ++b)
    budget.take(model.buffers[b].data.size(), "buffer " + std::to_string(b));
  ViewReader views(model, budget, source);
  AccessorReader reader(model, views, budget, source);

  GltfRig out;
  out.skeleton = rig_skeleton(rig, model, source);
  out.node_of_joint = rig.nodes;
  out.inverse_bind = inverse_binds(rig, out.skeleton, model, reader, source);
  for (const auto& [bone, node] : humanoid) {
    const auto it = std::find(rig.nodes.begin(), rig.nodes.end(), node);
    if (it != rig.nodes.end())
      out.humanoid.emplace_back(bone, static_cast<int>(it - rig.nodes.begin()));
  }
  out.extensions_required = model.extensionsRequired;
  if (options.read_skin_weights)
    out.weighted = skin_weighted(model, rig.nodes, node_parent, options.limits, source);
  if (options.load_animations)
    out.animations = sample_animations(model, rig, out.skeleton, reader, options, source);
  return out;
}

Bytes as_bytes(std::span<const std::byte> b) {
  return {reinterpret_cast<const unsigned char*>(b.data()), b.size()};
}

// Text glTF starts with '{' (after an optional UTF-8 byte order mark and white space).
bool looks_like_json(Bytes b) {
  std::size_t i = b.size() >= 3 && b[0] == 0xEF && b[1] == 0xBB && b[2] == 0xBF ? 3 : 0;
  while (i < b.size() && (b[i] == ' ' || b[i] == '\t' || b[i] == '\r' || b[i] == '\n')) ++i;
  return i < b.size() && b[i] == '{';
}

}  // namespace

int GltfRig::humanoid_joint(std::string_view bone) const {
  for (const auto& [name, joint] : humanoid)
    if (name == bone) return joint;
  return -1;
}

const GltfAnimation* GltfRig::find_animation(std::string_view name) const {
  for (const GltfAnimation& a : animations)
    if (a.name == name) return &a;
  return nullptr;
}

GltfRig import_gltf(const std::filesystem::path& path, const GltfImportOptions& options) {
  const std::string source = path.string();
  const std::string data = core::read_file(path);
  const Bytes bytes(reinterpret_cast<const unsigned char*>(data.data()), data.size());
  const Container kind =
      !glb::has_magic(bytes) && looks_like_json(bytes) ? Container::kJson : Container::kGlb;
  return build_rig(load_model(bytes, kind, source, path.parent_path(), options.limits), source,
                   options);
}

GltfRig parse_glb(std::span<const std::byte> bytes, std::string_view source,
                  const GltfImportOptions& options) {
  return build_rig(
      load_model(as_bytes(bytes), Container::kGlb, source, std::nullopt, options.limits), source,
      options);
}

}  // namespace dancecraft::motion
