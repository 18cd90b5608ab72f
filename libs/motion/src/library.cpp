#include "dancecraft/motion/library.hpp"

#include <zlib.h>

#include <bit>

#include <cmath>
#include <cstring>
#include <limits>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"
#include "dancecraft/core/mapped_file.hpp"
#include "dancecraft/motion/canonical.hpp"

namespace dancecraft::motion {

namespace {

constexpr char kMagic[8] = {'D', 'C', 'L', 'I', 'B', '\r', '\n', '\x1a'};
constexpr std::uint32_t kMaxClips = 1'000'000;
constexpr std::uint32_t kMaxString = 1 << 16;
constexpr std::uint32_t kMaxFrames = 10'000'000;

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
  for (const std::string* s : {&i.name, &i.source, &i.licence, &i.style, &i.content, &i.music,
                               &i.original, &i.partner})
    w.str(*s);
  w.pod(static_cast<std::uint8_t>(i.kind));
  w.pod(static_cast<std::uint8_t>(i.robot_derived));
  for (float v : {i.bone_direction_error_deg, i.source_skate_cm, i.skate_unlocked_cm, i.skate_cm, i.fit_error_cm}) w.pod(v);
}

ClipInfo read_info(Reader& r) {
  ClipInfo i;
  for (std::string* s : {&i.name, &i.source, &i.licence, &i.style, &i.content, &i.music,
                         &i.original, &i.partner})
    *s = r.str("clip metadata");
  const auto kind = r.pod<std::uint8_t>("clip kind");
  if (kind > 2) r.error("unknown clip kind " + std::to_string(kind));
  i.kind = static_cast<ClipKind>(kind);
  i.robot_derived = r.pod<std::uint8_t>("clip flags") != 0;
  for (float* v : {&i.bone_direction_error_deg, &i.source_skate_cm, &i.skate_unlocked_cm, &i.skate_cm, &i.fit_error_cm})
    *v = r.pod<float>("clip quality");
  return i;
}

}  // namespace

std::string_view clip_kind_name(ClipKind kind) {
  switch (kind) {
    case ClipKind::kDance: return "dance";
    case ClipKind::kTransitionCorpus: return "transition-corpus";
    case ClipKind::kIdle: return "idle";
  }
  return "unknown";
}

const LibraryClip* Library::find(std::string_view name) const {
  for (const LibraryClip& c : clips)
    if (c.info.name == name) return &c;
  return nullptr;
}

std::string serialize_library(const Library& lib) {
  Writer w;
  w.bytes().append(kMagic, sizeof kMagic);
  w.pod(Library::kVersion);
  w.pod(static_cast<std::uint32_t>(canonical::kJointCount));
  w.pod(static_cast<std::uint32_t>(lib.clips.size()));
  for (const LibraryClip& c : lib.clips) {
    if (c.motion.num_joints != canonical::kJointCount)
      fail(c.info.name, "clip is not on the canonical skeleton");
    write_info(w, c.info);
    w.pod(c.motion.fps);
    w.pod(static_cast<std::uint32_t>(c.motion.num_frames));
    // Quat and Vec3 are plain float arrays (x y z w; x y z), so a clip is two block copies.
    w.floats(reinterpret_cast<const float*>(c.motion.rotations.data()), c.motion.rotations.size() * 4);
    w.floats(reinterpret_cast<const float*>(c.motion.root_translation.data()), c.motion.root_translation.size() * 3);
  }
  const auto crc = static_cast<std::uint32_t>(
      crc32(0L, reinterpret_cast<const Bytef*>(w.bytes().data()), static_cast<uInt>(w.bytes().size())));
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
  if (version != Library::kVersion)
    r.error("library version " + std::to_string(version) + ", this build reads version " +
            std::to_string(Library::kVersion) + ": rebuild it with `dancecraft library build`");
  if (crc != stored) fail(source, "checksum mismatch: the file is corrupt or truncated");
  const auto joints = r.pod<std::uint32_t>("joint count");
  if (joints != static_cast<std::uint32_t>(canonical::kJointCount))
    r.error("library has " + std::to_string(joints) + " joints, the canonical skeleton " +
            std::to_string(canonical::kJointCount));
  const auto count = r.pod<std::uint32_t>("clip count");
  if (count > kMaxClips) r.error("clip count " + std::to_string(count) + " is absurd");
  Library lib;
  lib.clips.reserve(std::min<std::size_t>(count, r.remaining() / 64 + 1));
  for (std::uint32_t c = 0; c < count; ++c) {
    LibraryClip clip;
    clip.info = read_info(r);
    const auto fps = r.pod<float>("frame rate");
    const auto frames = r.pod<std::uint32_t>("frame count");
    if (!(fps > 0 && fps < 1000)) r.error("clip " + clip.info.name + " has a bad frame rate");
    if (frames == 0) r.error("clip " + clip.info.name + " has no frames");
    const std::size_t floats_needed = static_cast<std::size_t>(frames) * (joints * 4 + 3);
    if (frames > kMaxFrames || floats_needed * sizeof(float) > r.remaining())
      r.error("clip " + clip.info.name + " claims " + std::to_string(frames) + " frames, more than the file holds");
    clip.motion = Motion::with_size(static_cast<int>(frames), static_cast<int>(joints), fps);
    r.floats(reinterpret_cast<float*>(clip.motion.rotations.data()), clip.motion.rotations.size() * 4, "rotations");
    r.floats(reinterpret_cast<float*>(clip.motion.root_translation.data()), clip.motion.root_translation.size() * 3, "root path");
    for (const Quat& q : clip.motion.rotations)
      if (!q.coeffs().allFinite() || std::abs(q.squaredNorm() - 1.0f) > 1e-3f)
        r.error("clip " + clip.info.name + " has a rotation that is not a unit quaternion");
    clip.motion.validate(std::string(source) + ": clip " + clip.info.name);
    lib.clips.push_back(std::move(clip));
  }
  if (r.remaining() != 0) r.error("trailing bytes after the last clip");
  return lib;
}

void save_library(const Library& lib, const std::filesystem::path& path) {
  const std::string bytes = serialize_library(lib);
  core::write_file_atomic(path, std::as_bytes(std::span(bytes)));
}

Library load_library(const std::filesystem::path& path) {
  const core::MappedFile file(path);
  return parse_library(file.bytes(), path.string());
}

}  // namespace dancecraft::motion
