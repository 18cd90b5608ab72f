#include "dancecraft/motion/library.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <atomic>
#include <bit>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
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

void save_library(const Library& lib, const std::filesystem::path& path) {
  const std::string bytes = serialize_library(lib);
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
