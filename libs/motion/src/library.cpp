#include "dancecraft/motion/library.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <atomic>
#include <bit>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <type_traits>
#include <utility>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/mapped_file.hpp"
#include "dancecraft/motion/canonical.hpp"

namespace dancecraft::motion {

namespace {

constexpr char kMagic[8] = {'D', 'C', 'L', 'I', 'B', '\r', '\n', '\x1a'};
constexpr std::uint32_t kMaxClips = 1'000'000;
constexpr std::uint32_t kMaxString = 1 << 16;
constexpr std::uint32_t kMaxFrames = 10'000'000;
// A version-2 clip may declare at most this much decoded data beyond what its compressed
// bytes could plausibly expand to, so hostile sizes never make the reader allocate much.
// The writer stores a clip uncompressed rather than exceed it.
constexpr std::uint64_t kMaxRawFloor = 8u << 20;
constexpr std::uint64_t kMaxRawRatio = 2048;
// Quantised translations stay well inside int32 so that predictions never overflow meaning.
constexpr double kMaxTranslationSteps = 1 << 30;

// Little-endian writer. The machines this runs on are little-endian; the static_assert
// below keeps a big-endian port from silently writing another format.
static_assert(std::endian::native == std::endian::little, "library format is little-endian");
static_assert(sizeof(Quat) == 4 * sizeof(float) && sizeof(Vec3) == 3 * sizeof(float),
              "clips are copied as float blocks");

class Writer {
 public:
  template <typename T>
  void pod(const T& v) {
    const auto* p = reinterpret_cast<const char*>(&v);
    out_.append(p, sizeof(T));
  }
  void str(std::string_view s) {
    pod(static_cast<std::uint32_t>(s.size()));
    out_.append(s);
  }
  void floats(const float* p, std::size_t n) {
    if (n == 0) return;
    out_.append(reinterpret_cast<const char*>(p), n * sizeof(float));
  }
  std::string& bytes() { return out_; }

 private:
  std::string out_;
};

class Reader {
 public:
  Reader(std::string_view bytes, std::string_view source) : b_(bytes), source_(source) {}
  template <typename T>
  T pod(std::string_view what) {
    need(sizeof(T), what);
    T v;
    std::memcpy(&v, b_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string str(std::string_view what) {
    const auto n = pod<std::uint32_t>(what);
    if (n > kMaxString) error(std::string(what) + " is longer than " + std::to_string(kMaxString));
    need(n, what);
    std::string s(b_.substr(pos_, n));
    pos_ += n;
    return s;
  }
  void floats(float* p, std::size_t n, std::string_view what) {
    if (n == 0) return;  // an empty vector's data() may be null, which memcpy must not see
    need(n * sizeof(float), what);
    std::memcpy(p, b_.data() + pos_, n * sizeof(float));
    pos_ += n * sizeof(float);
  }
  std::size_t remaining() const { return b_.size() - pos_; }
  std::string_view take(std::size_t n, std::string_view what) {
    need(n, what);
    const std::string_view v = b_.substr(pos_, n);
    pos_ += n;
    return v;
  }
  [[noreturn]] void error(const std::string& msg) const {
    fail(source_, msg + " (at byte " + std::to_string(pos_) + ")");
  }

 private:
  void need(std::size_t n, std::string_view what) const {
    if (n > remaining()) error("truncated while reading " + std::string(what));
  }
  std::string_view b_;
  std::string_view source_;
  std::size_t pos_ = 0;
};

void write_info(Writer& w, const ClipInfo& i) {
  for (const std::string* s :
       {&i.name, &i.source, &i.licence, &i.style, &i.content, &i.music, &i.original, &i.partner})
    w.str(*s);
  w.pod(static_cast<std::uint8_t>(i.kind));
  w.pod(static_cast<std::uint8_t>(i.robot_derived));
  for (float v : {i.bone_direction_error_deg, i.source_skate_cm, i.skate_unlocked_cm, i.skate_cm,
                  i.fit_error_cm})
    w.pod(v);
}

ClipInfo read_info(Reader& r) {
  ClipInfo i;
  for (std::string* s :
       {&i.name, &i.source, &i.licence, &i.style, &i.content, &i.music, &i.original, &i.partner})
    *s = r.str("clip metadata");
  const auto kind = r.pod<std::uint8_t>("clip kind");
  if (kind > 2) r.error("unknown clip kind " + std::to_string(kind));
  i.kind = static_cast<ClipKind>(kind);
  i.robot_derived = r.pod<std::uint8_t>("clip flags") != 0;
  for (float* v : {&i.bone_direction_error_deg, &i.source_skate_cm, &i.skate_unlocked_cm,
                   &i.skate_cm, &i.fit_error_cm})
    *v = r.pod<float>("clip quality");
  return i;
}

// ----- version 2 ----------------------------------------------------------------------------
// Per clip, after the metadata, frame rate and frame count as in version 1:
//   u8 flags (bit 0: per-joint translations), u8 rotation bits, u8 predictor, u8 encoding
//   (0 stored, 1 zstd), f32 translation step (m), u64 decoded size, u64 stored size, bytes.
// The decoded block holds streams over time, one per channel component, so that the
// predictor sees a smooth signal and zstd sees long runs of small residuals:
//   joints x frames   u8   largest component's index (bits 0-1) and the quaternion's sign
//                          (bit 2): a clip decodes with the signs it was saved with
//   joints x 3 x frames u16  the other three components, quantised to +-(2^(bits-1)-1)
//                          over +-1/sqrt(2), as zigzag residuals; low bytes, then high bytes
//   3 x frames        u32  root translation in steps, zigzag residuals, four byte planes
//   joints x 3 x frames u32 per-joint translations, likewise (flag bit 0 only)
// Residuals are taken modulo 2^16 / 2^32, so decoding reproduces the quantised values exactly.

enum : std::uint8_t { kFlagJointTranslation = 1 };
enum : std::uint8_t { kStored = 0, kZstd = 1 };

struct Layout {
  std::size_t frames = 0, joints = 0;
  bool per_joint = false;
  std::size_t sign_bytes() const { return frames * joints; }
  std::size_t rot_values() const { return frames * joints * 3; }
  std::size_t root_values() const { return frames * 3; }
  std::size_t joint_values() const { return per_joint ? frames * joints * 3 : 0; }
  std::uint64_t raw_size() const {
    return sign_bytes() + 2 * rot_values() + 4 * (root_values() + joint_values());
  }
};

template <typename U>
U zigzag(U v) {
  using S = std::make_signed_t<U>;
  const S s = static_cast<S>(v);
  return static_cast<U>((v << 1) ^ static_cast<U>(s < 0 ? ~U{0} : U{0}));
}
template <typename U>
U unzigzag(U z) {
  return static_cast<U>((z >> 1) ^ static_cast<U>(U{0} - (z & 1)));
}
template <typename U>
U predict(const U* x, std::size_t f, int order) {
  if (f == 0) return 0;
  if (order == 1 || f == 1) return x[f - 1];
  return static_cast<U>(2 * x[f - 1] - x[f - 2]);
}

// One stream of n values as residuals into byte planes (plane p of value i at p * n + i).
template <typename U>
void put_stream(const U* x, std::size_t n, int order, char* out) {
  for (std::size_t f = 0; f < n; ++f) {
    const U r = zigzag(static_cast<U>(x[f] - predict(x, f, order)));
    for (std::size_t p = 0; p < sizeof(U); ++p)
      out[p * n + f] = static_cast<char>(static_cast<unsigned char>(r >> (8 * p)));
  }
}
template <typename U>
void get_stream(const char* in, std::size_t n, int order, U* x) {
  for (std::size_t f = 0; f < n; ++f) {
    U r = 0;
    for (std::size_t p = 0; p < sizeof(U); ++p)
      r = static_cast<U>(r | static_cast<U>(static_cast<unsigned char>(in[p * n + f])) << (8 * p));
    x[f] = static_cast<U>(predict(x, f, order) + unzigzag(r));
  }
}

constexpr float kInvSqrt2 = 0.70710678f;

// What a version-2 clip may declare, one rule for the writer's options and the reader's
// header alike.
bool rotation_bits_ok(int bits) { return bits >= 8 && bits <= 16; }
bool translation_step_ok(float step_m) { return step_m >= 1e-6f && step_m <= 1e-2f; }
bool predictor_ok(int order) { return order == 1 || order == 2; }

std::string encode_clip(const Motion& m, const LibraryFormat& fmt, const std::string& name) {
  const Layout L{static_cast<std::size_t>(m.num_frames), static_cast<std::size_t>(m.num_joints),
                 !m.joint_translation.empty()};
  const std::size_t F = L.frames, J = L.joints;
  std::string raw(L.raw_size(), '\0');
  char* signs = raw.data();
  char* rot = signs + L.sign_bytes();
  char* root = rot + 2 * L.rot_values();
  char* joint = root + 4 * L.root_values();
  const float scale = static_cast<float>((1 << (fmt.rotation_bits - 1)) - 1) / kInvSqrt2;
  const float lim = static_cast<float>((1 << (fmt.rotation_bits - 1)) - 1);
  std::vector<std::uint16_t> comp(3 * F);
  for (std::size_t j = 0; j < J; ++j) {
    for (std::size_t f = 0; f < F; ++f) {
      const Quat& q = m.rotations[f * J + j];
      // The tolerance version 1's reader has, so that both versions take the same clips.
      if (!(std::abs(q.squaredNorm() - 1.0f) <= 1e-3f))
        fail(name, "a rotation is not a unit quaternion");
      const Eigen::Vector4f c = q.normalized().coeffs();
      int big = 0;
      for (int k = 1; k < 4; ++k)
        if (std::abs(c[k]) > std::abs(c[big])) big = k;
      const bool negative = c[big] < 0;
      signs[j * F + f] = static_cast<char>(big | (negative ? 4 : 0));
      for (int k = 0, slot = 0; k < 4; ++k) {
        if (k == big) continue;
        const float v = std::clamp(std::round((negative ? -c[k] : c[k]) * scale), -lim, lim);
        comp[static_cast<std::size_t>(slot++) * F + f] =
            static_cast<std::uint16_t>(static_cast<std::int16_t>(v));
      }
    }
    for (std::size_t k = 0; k < 3; ++k)
      put_stream(comp.data() + k * F, F, fmt.predictor, rot + 2 * (j * 3 + k) * F);
  }
  std::vector<std::uint32_t> steps(F);
  const auto put_translations = [&](const std::vector<Vec3>& v, std::size_t stride,
                                    std::size_t index, char* out) {
    for (std::size_t k = 0; k < 3; ++k) {
      for (std::size_t f = 0; f < F; ++f) {
        const double s = std::round(static_cast<double>(v[f * stride + index][k]) /
                                    static_cast<double>(fmt.translation_step_m));
        if (!(std::abs(s) <= kMaxTranslationSteps))
          fail(name, "a translation is too far from the origin for the library format");
        steps[f] = static_cast<std::uint32_t>(static_cast<std::int32_t>(s));
      }
      put_stream(steps.data(), F, fmt.predictor, out + 4 * k * F);
    }
  };
  put_translations(m.root_translation, 1, 0, root);
  for (std::size_t j = 0; L.per_joint && j < J; ++j)
    put_translations(m.joint_translation, J, j, joint + 4 * j * 3 * F);
  return raw;
}

void decode_clip(std::string_view raw, const Layout& L, int bits, int order, float step, Motion& m,
                 Reader& r, const std::string& name) {
  const std::size_t F = L.frames, J = L.joints;
  const char* signs = raw.data();
  const char* rot = signs + L.sign_bytes();
  const char* root = rot + 2 * L.rot_values();
  const char* joint = root + 4 * L.root_values();
  const int lim = (1 << (bits - 1)) - 1;
  const float unscale = kInvSqrt2 / static_cast<float>(lim);
  std::vector<std::uint16_t> comp(3 * F);
  for (std::size_t j = 0; j < J; ++j) {
    for (std::size_t k = 0; k < 3; ++k)
      get_stream(rot + 2 * (j * 3 + k) * F, F, order, comp.data() + k * F);
    for (std::size_t f = 0; f < F; ++f) {
      const auto code = static_cast<unsigned char>(signs[j * F + f]);
      if (code > 7) r.error("clip " + name + " has a bad rotation code");
      const int big = code & 3;
      Eigen::Vector4f c;
      float sum = 0;
      for (int k = 0, slot = 0; k < 4; ++k) {
        if (k == big) continue;
        const int v = static_cast<std::int16_t>(comp[static_cast<std::size_t>(slot++) * F + f]);
        if (v < -lim || v > lim) r.error("clip " + name + " has a rotation out of range");
        c[k] = static_cast<float>(v) * unscale;
        sum += c[k] * c[k];
      }
      if (sum > 1.001f) r.error("clip " + name + " has a rotation that is not a unit quaternion");
      c[big] = std::sqrt(std::max(0.0f, 1 - sum));
      c.normalize();
      if (code & 4) c = -c;
      m.rotations[f * J + j].coeffs() = c;
    }
  }
  std::vector<std::uint32_t> steps(F);
  const auto get_translations = [&](const char* in, std::vector<Vec3>& v, std::size_t stride,
                                    std::size_t index) {
    for (std::size_t k = 0; k < 3; ++k) {
      get_stream(in + 4 * k * F, F, order, steps.data());
      for (std::size_t f = 0; f < F; ++f)
        v[f * stride + index][static_cast<Eigen::Index>(k)] =
            static_cast<float>(static_cast<double>(static_cast<std::int32_t>(steps[f])) * step);
    }
  };
  get_translations(root, m.root_translation, 1, 0);
  if (L.per_joint) {
    m.joint_translation.resize(F * J);
    for (std::size_t j = 0; j < J; ++j)
      get_translations(joint + 4 * j * 3 * F, m.joint_translation, J, j);
  }
}

struct ZstdC {
  void operator()(ZSTD_CCtx* c) const { ZSTD_freeCCtx(c); }
};
struct ZstdD {
  void operator()(ZSTD_DCtx* d) const { ZSTD_freeDCtx(d); }
};

void check_format(const LibraryFormat& f) {
  if (f.version != 1 && f.version != 2)
    fail("library format", "version " + std::to_string(f.version) + " cannot be written");
  if (!rotation_bits_ok(f.rotation_bits)) fail("library format", "rotation bits must be 8 to 16");
  if (!translation_step_ok(f.translation_step_m))
    fail("library format", "translation step must be 1e-6 to 1e-2 m");
  if (!predictor_ok(f.predictor)) fail("library format", "predictor must be 1 or 2");
  if (f.zstd_level < 1 || f.zstd_level > ZSTD_maxCLevel())
    fail("library format", "zstd level out of range");
}

void write_motion_v2(Writer& w, const Motion& m, const LibraryFormat& fmt, ZSTD_CCtx* cctx,
                     const std::string& name) {
  m.validate(name);
  const std::string raw = encode_clip(m, fmt, name);
  std::string packed(ZSTD_compressBound(raw.size()), '\0');
  const std::size_t n =
      ZSTD_compressCCtx(cctx, packed.data(), packed.size(), raw.data(), raw.size(), fmt.zstd_level);
  if (ZSTD_isError(n)) fail(name, std::string("zstd: ") + ZSTD_getErrorName(n));
  packed.resize(n);
  const bool zstd = n < raw.size() && raw.size() <= kMaxRawFloor + kMaxRawRatio * n;
  w.pod(static_cast<std::uint8_t>(m.joint_translation.empty() ? 0 : kFlagJointTranslation));
  w.pod(static_cast<std::uint8_t>(fmt.rotation_bits));
  w.pod(static_cast<std::uint8_t>(fmt.predictor));
  w.pod(static_cast<std::uint8_t>(zstd ? kZstd : kStored));
  w.pod(fmt.translation_step_m);
  w.pod(static_cast<std::uint64_t>(raw.size()));
  const std::string& stored = zstd ? packed : raw;
  w.pod(static_cast<std::uint64_t>(stored.size()));
  w.bytes().append(stored);
}

void read_motion_v2(Reader& r, Motion& m, ZSTD_DCtx* dctx, const std::string& name) {
  const auto flags = r.pod<std::uint8_t>("clip flags");
  const auto bits = r.pod<std::uint8_t>("rotation bits");
  const auto order = r.pod<std::uint8_t>("predictor");
  const auto encoding = r.pod<std::uint8_t>("encoding");
  const auto step = r.pod<float>("translation step");
  const auto raw_size = r.pod<std::uint64_t>("decoded size");
  const auto stored_size = r.pod<std::uint64_t>("stored size");
  const std::string clip = "clip " + name;
  if ((flags & ~kFlagJointTranslation) != 0) r.error(clip + " has unknown flags");
  if (!rotation_bits_ok(bits)) r.error(clip + " has " + std::to_string(bits) + " rotation bits");
  if (!predictor_ok(order)) r.error(clip + " has an unknown predictor");
  if (encoding != kStored && encoding != kZstd) r.error(clip + " has an unknown encoding");
  if (!translation_step_ok(step)) r.error(clip + " has a bad translation step");
  const Layout L{static_cast<std::size_t>(m.num_frames), static_cast<std::size_t>(m.num_joints),
                 (flags & kFlagJointTranslation) != 0};
  if (raw_size != L.raw_size()) r.error(clip + " declares a decoded size its frames do not have");
  if (stored_size > r.remaining()) r.error(clip + " claims more bytes than the file holds");
  if (encoding == kStored ? stored_size != raw_size
                          : raw_size > kMaxRawFloor + kMaxRawRatio * stored_size)
    r.error(clip + " claims more data than its stored bytes can hold");
  const std::string_view stored = r.take(stored_size, "clip data");
  std::string buffer;
  std::string_view raw = stored;
  if (encoding == kZstd) {
    if (ZSTD_getFrameContentSize(stored.data(), stored.size()) != raw_size ||
        ZSTD_findFrameCompressedSize(stored.data(), stored.size()) != stored.size())
      r.error(clip + " has a zstd frame of the wrong size");
    buffer.resize(raw_size);
    const std::size_t n =
        ZSTD_decompressDCtx(dctx, buffer.data(), buffer.size(), stored.data(), stored.size());
    if (ZSTD_isError(n) || n != raw_size)
      r.error(clip + " does not decompress" +
              (ZSTD_isError(n) ? std::string(": ") + ZSTD_getErrorName(n) : std::string()));
    raw = buffer;
  }
  m.rotations.resize(L.frames * L.joints);
  m.root_translation.resize(L.frames);
  decode_clip(raw, L, bits, order, step, m, r, name);
}

}  // namespace

std::string_view clip_kind_name(ClipKind kind) {
  switch (kind) {
    case ClipKind::kDance:
      return "dance";
    case ClipKind::kTransitionCorpus:
      return "transition-corpus";
    case ClipKind::kIdle:
      return "idle";
  }
  return "unknown";
}

const LibraryClip* Library::find(std::string_view name) const {
  for (const LibraryClip& c : clips)
    if (c.info.name == name) return &c;
  return nullptr;
}

std::string serialize_library(const Library& lib, const LibraryFormat& format) {
  check_format(format);
  const std::unique_ptr<ZSTD_CCtx, ZstdC> cctx(ZSTD_createCCtx());
  if (!cctx) fail("library", "cannot make a zstd context");
  Writer w;
  w.bytes().append(kMagic, sizeof kMagic);
  w.pod(format.version);
  w.pod(static_cast<std::uint32_t>(canonical::kJointCount));
  w.pod(static_cast<std::uint32_t>(lib.clips.size()));
  for (const LibraryClip& c : lib.clips) {
    if (c.motion.num_joints != canonical::kJointCount)
      fail(c.info.name, "clip is not on the canonical skeleton");
    write_info(w, c.info);
    w.pod(c.motion.fps);
    w.pod(static_cast<std::uint32_t>(c.motion.num_frames));
    if (format.version == 2) {
      write_motion_v2(w, c.motion, format, cctx.get(), c.info.name);
      continue;
    }
    // Quat and Vec3 are plain float arrays (x y z w; x y z), so a clip is two block copies.
    w.floats(reinterpret_cast<const float*>(c.motion.rotations.data()),
             c.motion.rotations.size() * 4);
    w.floats(reinterpret_cast<const float*>(c.motion.root_translation.data()),
             c.motion.root_translation.size() * 3);
  }
  const auto crc = static_cast<std::uint32_t>(crc32(
      0L, reinterpret_cast<const Bytef*>(w.bytes().data()), static_cast<uInt>(w.bytes().size())));
  w.pod(crc);
  return std::move(w.bytes());
}

Library parse_library(std::string_view bytes, std::string_view source) {
  if (bytes.size() < sizeof kMagic + 16 || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    fail(source, "not a DanceCraft library file");
  const std::string_view body = bytes.substr(0, bytes.size() - 4);
  std::uint32_t stored = 0;
  std::memcpy(&stored, bytes.data() + body.size(), 4);
  const auto crc = static_cast<std::uint32_t>(
      crc32(0L, reinterpret_cast<const Bytef*>(body.data()), static_cast<uInt>(body.size())));
  Reader r(body.substr(sizeof kMagic), source);
  const auto version = r.pod<std::uint32_t>("version");
  if (version != 1 && version != 2)
    r.error("library version " + std::to_string(version) +
            ", this build reads versions 1 and 2: rebuild it with `dancecraft library build`");
  if (crc != stored) fail(source, "checksum mismatch: the file is corrupt or truncated");
  const auto joints = r.pod<std::uint32_t>("joint count");
  if (joints != static_cast<std::uint32_t>(canonical::kJointCount))
    r.error("library has " + std::to_string(joints) + " joints, the canonical skeleton " +
            std::to_string(canonical::kJointCount));
  const auto count = r.pod<std::uint32_t>("clip count");
  if (count > kMaxClips) r.error("clip count " + std::to_string(count) + " is absurd");
  Library lib;
  lib.file_version = version;
  lib.clips.reserve(std::min<std::size_t>(count, r.remaining() / 64 + 1));
  const std::unique_ptr<ZSTD_DCtx, ZstdD> dctx(ZSTD_createDCtx());
  if (!dctx) fail(source, "cannot make a zstd context");
  for (std::uint32_t c = 0; c < count; ++c) {
    LibraryClip clip;
    clip.info = read_info(r);
    const auto fps = r.pod<float>("frame rate");
    const auto frames = r.pod<std::uint32_t>("frame count");
    if (!(fps > 0 && fps < 1000)) r.error("clip " + clip.info.name + " has a bad frame rate");
    if (frames == 0) r.error("clip " + clip.info.name + " has no frames");
    if (version == 2) {
      if (frames > kMaxFrames) r.error("clip " + clip.info.name + " claims too many frames");
      // No allocation before the sizes are checked: the frame count alone may be hostile.
      Motion m;
      m.fps = fps;
      m.num_frames = static_cast<int>(frames);
      m.num_joints = static_cast<int>(joints);
      read_motion_v2(r, m, dctx.get(), clip.info.name);
      clip.motion = std::move(m);
      clip.motion.validate(std::string(source) + ": clip " + clip.info.name);
      lib.clips.push_back(std::move(clip));
      continue;
    }
    const std::size_t floats_needed = static_cast<std::size_t>(frames) * (joints * 4 + 3);
    if (frames > kMaxFrames || floats_needed * sizeof(float) > r.remaining())
      r.error("clip " + clip.info.name + " claims " + std::to_string(frames) +
              " frames, more than the file holds");
    clip.motion = Motion::with_size(static_cast<int>(frames), static_cast<int>(joints), fps);
    r.floats(reinterpret_cast<float*>(clip.motion.rotations.data()),
             clip.motion.rotations.size() * 4, "rotations");
    r.floats(reinterpret_cast<float*>(clip.motion.root_translation.data()),
             clip.motion.root_translation.size() * 3, "root path");
    for (const Quat& q : clip.motion.rotations)
      if (!q.coeffs().allFinite() || std::abs(q.squaredNorm() - 1.0f) > 1e-3f)
        r.error("clip " + clip.info.name + " has a rotation that is not a unit quaternion");
    clip.motion.validate(std::string(source) + ": clip " + clip.info.name);
    lib.clips.push_back(std::move(clip));
  }
  if (r.remaining() != 0) r.error("trailing bytes after the last clip");
  return lib;
}

namespace {

std::string errno_text() { return std::strerror(errno); }

// The temporary file lies beside the target (a rename stays in one file system), under a
// name no other save uses at the same time (process id, a counter, and O_EXCL to be sure),
// and is removed again unless it was renamed into place. Unlike mkstemp's 0600 it is
// created 0666 less the umask, as any new file.
class TempFile {
 public:
  explicit TempFile(const std::filesystem::path& target) {
    static std::atomic<unsigned> counter{0};
    for (int attempt = 0; attempt < 100; ++attempt) {
      path_ = target.string() + ".tmp." + std::to_string(::getpid()) + "." +
              std::to_string(counter.fetch_add(1));
      fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
      if (fd_ >= 0 || errno != EEXIST) break;  // EEXIST: left by a crashed save of a reused pid
    }
    if (fd_ < 0) {
      renamed_ = true;  // nothing of ours to remove
      fail(path_, "cannot create a temporary file: " + errno_text());
    }
  }
  ~TempFile() {
    if (fd_ >= 0) ::close(fd_);
    if (!renamed_) ::unlink(path_.c_str());
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;

  int fd() const { return fd_; }
  const std::string& path() const { return path_; }
  // Closes the descriptor, reporting what a delayed write error close returns.
  void close() {
    const int fd = std::exchange(fd_, -1);
    if (::close(fd) != 0) fail(path_, "write failed: " + errno_text());
  }
  void renamed() { renamed_ = true; }

 private:
  int fd_ = -1;
  std::string path_;
  bool renamed_ = false;
};

void write_all(int fd, std::string_view bytes, const std::string& name) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) fail(name, "write failed: " + errno_text());
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
}

// Without this the rename itself may be lost in a power cut, leaving the old file (or, on
// some file systems, none).
void sync_folder(const std::filesystem::path& folder) {
  const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) fail(folder.string(), "cannot open the folder to flush it: " + errno_text());
  const int rc = ::fsync(fd);
  const int saved = errno;
  ::close(fd);
  if (rc != 0)
    fail(folder.string(), std::string("cannot flush the folder: ") + std::strerror(saved));
}

}  // namespace

void save_library(const Library& lib, const std::filesystem::path& path,
                  const LibraryFormat& format) {
  const std::string bytes = serialize_library(lib, format);
  TempFile tmp(path);
  // A library replacing another keeps its mode (a server running as another user may read it).
  struct stat old {};
  if (::stat(path.c_str(), &old) == 0 && ::fchmod(tmp.fd(), old.st_mode & 07777) != 0)
    fail(tmp.path(), "cannot set its mode: " + errno_text());
  write_all(tmp.fd(), bytes, tmp.path());
  if (::fsync(tmp.fd()) != 0) fail(tmp.path(), "cannot flush to disk: " + errno_text());
  tmp.close();
  if (::rename(tmp.path().c_str(), path.c_str()) != 0)
    fail(path.string(), "cannot replace: " + errno_text());
  tmp.renamed();
  const std::filesystem::path folder = path.parent_path();
  sync_folder(folder.empty() ? std::filesystem::path(".") : folder);
}

LibraryLock::LibraryLock(const std::filesystem::path& library) {
  const std::string name = library.string() + ".lock";
  fd_ = ::open(name.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) fail(name, "cannot open the library's lock file: " + errno_text());
  while (::flock(fd_, LOCK_EX) != 0) {
    if (errno == EINTR) continue;
    const std::string why = errno_text();
    ::close(fd_);
    fail(name, "cannot lock: " + why);
  }
}

LibraryLock::~LibraryLock() {
  if (fd_ >= 0) ::close(fd_);  // closing the last descriptor releases the flock
}

Library update_library(const std::filesystem::path& path,
                       const std::function<void(Library&)>& change) {
  const LibraryLock lock(path);
  Library lib = load_library(path);
  change(lib);
  save_library(lib, path);
  return lib;
}

Library load_library(const std::filesystem::path& path) {
  const core::MappedFile file(path);
  return parse_library(file.bytes(), path.string());
}

}  // namespace dancecraft::motion
