#include "dancecraft/audio/decode.hpp"

#include <sndfile.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <system_error>

#include "dancecraft/core/error.hpp"

namespace dancecraft::audio {
namespace {

// Frames per sf_readf_float call. Output grows only by what was really decoded, so a header
// that claims 2^60 frames costs nothing until the frames exist.
constexpr sf_count_t kChunkFrames = 16384;
// What a header's frame count may pre-reserve, in samples (16 MiB of floats): enough for a
// typical song, small enough that a lying header can't make it matter.
constexpr std::size_t kMaxReserve = std::size_t{1} << 22;

// libsndfile's virtual I/O over a byte range. Seeking past the end is allowed (reads there
// return nothing), like lseek; seeking before the start is refused.
struct MemoryReader {
  const char* data;
  sf_count_t size;
  sf_count_t pos;
};

sf_count_t mem_length(void* user) { return static_cast<MemoryReader*>(user)->size; }

sf_count_t mem_seek(sf_count_t offset, int whence, void* user) {
  auto* m = static_cast<MemoryReader*>(user);
  sf_count_t base = 0;
  switch (whence) {
    case SEEK_SET:
      base = 0;
      break;
    case SEEK_CUR:
      base = m->pos;
      break;
    case SEEK_END:
      base = m->size;
      break;
    default:
      return -1;
  }
  // Offsets come from the file's own fields: guard the addition against overflow.
  if ((offset > 0 && base > SF_COUNT_MAX - offset) || base + offset < 0) return -1;
  m->pos = base + offset;
  return m->pos;
}

sf_count_t mem_read(void* ptr, sf_count_t count, void* user) {
  auto* m = static_cast<MemoryReader*>(user);
  if (count <= 0 || m->pos >= m->size) return 0;
  const sf_count_t n = std::min(count, m->size - m->pos);
  std::memcpy(ptr, m->data + m->pos, static_cast<std::size_t>(n));
  m->pos += n;
  return n;
}

sf_count_t no_write(const void*, sf_count_t, void*) { return 0; }

sf_count_t mem_tell(void* user) { return static_cast<MemoryReader*>(user)->pos; }

// The same over a FILE*, so that files are streamed and detected exactly like memory.
struct FileReader {
  std::FILE* file;
  sf_count_t size;
};

sf_count_t file_length(void* user) { return static_cast<FileReader*>(user)->size; }

sf_count_t file_seek(sf_count_t offset, int whence, void* user) {
  auto* f = static_cast<FileReader*>(user);
  if (whence != SEEK_SET && whence != SEEK_CUR && whence != SEEK_END) return -1;
  if (fseeko(f->file, static_cast<off_t>(offset), whence) != 0) return -1;
  return ftello(f->file);
}

sf_count_t file_read(void* ptr, sf_count_t count, void* user) {
  if (count <= 0) return 0;
  return static_cast<sf_count_t>(
      std::fread(ptr, 1, static_cast<std::size_t>(count), static_cast<FileReader*>(user)->file));
}

sf_count_t file_tell(void* user) { return ftello(static_cast<FileReader*>(user)->file); }

struct SndfileCloser {
  void operator()(SNDFILE* f) const { sf_close(f); }
};
struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

AudioBuffer decode(SF_VIRTUAL_IO& io, void* user, std::string_view source,
                   std::size_t max_samples) {
  SF_INFO info{};
  std::unique_ptr<SNDFILE, SndfileCloser> sf(sf_open_virtual(&io, SFM_READ, &info, user));
  if (!sf) {
    // sf_strerror(nullptr) is libsndfile's last open error ("Format not recognised.", ...).
    fail(source, std::string("not a readable sound file: ") + sf_strerror(nullptr));
  }
  if (info.samplerate < kMinSampleRate || info.samplerate > kMaxSampleRate) {
    fail(source, "sample rate " + std::to_string(info.samplerate) + " Hz is outside " +
                     std::to_string(kMinSampleRate) + ".." + std::to_string(kMaxSampleRate) +
                     " Hz");
  }
  if (info.channels < 1 || info.channels > kMaxChannels) {
    fail(source, std::to_string(info.channels) + " channels; 1.." + std::to_string(kMaxChannels) +
                     " are supported");
  }
  const auto channels = static_cast<std::size_t>(info.channels);

  AudioBuffer out;
  out.sample_rate = info.samplerate;
  out.channels = info.channels;
  // The header's frame count is a hint only: MP3's is an estimate (a few percent high in the
  // shared examples), and a corrupt header's can be anything.
  if (info.frames > 0) {
    const auto hinted = static_cast<std::size_t>(
        std::min<sf_count_t>(info.frames, static_cast<sf_count_t>(kMaxReserve / channels)));
    // One chunk more, because the last read asks for a whole chunk past the end.
    out.samples.reserve(std::min(hinted * channels, max_samples) +
                        static_cast<std::size_t>(kChunkFrames) * channels);
  }
  while (true) {
    const std::size_t have = out.samples.size();
    // Ask for at most one frame more than the cap allows, so going over is detected without
    // decoding (or allocating) far past it.
    const auto room =
        static_cast<sf_count_t>((max_samples - std::min(have, max_samples)) / channels) + 1;
    const sf_count_t want = std::min(kChunkFrames, room);
    out.samples.resize(have + static_cast<std::size_t>(want) * channels);
    const sf_count_t got = sf_readf_float(sf.get(), out.samples.data() + have, want);
    out.samples.resize(have + static_cast<std::size_t>(std::max<sf_count_t>(got, 0)) * channels);
    if (out.samples.size() > max_samples) {
      fail(source, "decodes to more than " + std::to_string(max_samples) +
                       " samples; longer inputs are refused");
    }
    if (got <= 0) break;
  }
  if (out.samples.empty()) fail(source, "holds no audio frames");
  // Past the reserve the vector doubles; a decoded song is kept for a while (analysis,
  // preview), so hand back slack beyond an eighth.
  if (out.samples.capacity() - out.samples.size() > out.samples.size() / 8) {
    out.samples.shrink_to_fit();
  }
  return out;
}

}  // namespace

AudioBuffer decode_memory(std::string_view bytes, std::string_view source_name,
                          std::size_t max_samples) {
  if (bytes.empty()) fail(source_name, "empty input, not a sound file");
  MemoryReader reader{bytes.data(), static_cast<sf_count_t>(bytes.size()), 0};
  SF_VIRTUAL_IO io{mem_length, mem_seek, mem_read, no_write, mem_tell};
  return decode(io, &reader, source_name, max_samples);
}

AudioBuffer decode_file(const std::filesystem::path& path, std::size_t max_samples) {
  const std::string source = path.string();
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (!std::filesystem::exists(status)) fail(source, "no such file");
  if (std::filesystem::is_directory(status)) fail(source, "is a directory, not a sound file");
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(source.c_str(), "rb"));
  if (!file) fail(source, std::string("cannot open: ") + std::strerror(errno));
  // The length from the open handle, not from the path, so both describe the same file.
  if (fseeko(file.get(), 0, SEEK_END) != 0) fail(source, "cannot seek: not a regular file");
  const off_t size = ftello(file.get());
  if (size < 0 || fseeko(file.get(), 0, SEEK_SET) != 0)
    fail(source, "cannot seek: not a regular file");
  if (size == 0) fail(source, "empty file, not a sound file");
  FileReader reader{file.get(), static_cast<sf_count_t>(size)};
  SF_VIRTUAL_IO io{file_length, file_seek, file_read, no_write, file_tell};
  return decode(io, &reader, source, max_samples);
}

}  // namespace dancecraft::audio
