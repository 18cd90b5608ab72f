#include "dancecraft/audio/encode.hpp"

#include <sndfile.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <system_error>
#include <vector>

#include "dancecraft/core/error.hpp"

namespace dancecraft::audio {

void write_wav(const std::filesystem::path& path, const AudioBuffer& b) {
  if (b.channels < 1 || b.sample_rate < 1)
    fail(path.string(), "nothing to write (no channels or rate)");
  std::vector<float> clean(b.samples.size());
  std::transform(b.samples.begin(), b.samples.end(), clean.begin(),
                 [](float v) { return std::isfinite(v) ? std::clamp(v, -1.0f, 1.0f) : 0.0f; });
  const std::filesystem::path tmp = path.string() + ".tmp";
  SF_INFO info{};
  info.samplerate = b.sample_rate;
  info.channels = b.channels;
  info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
  SNDFILE* f = sf_open(tmp.c_str(), SFM_WRITE, &info);
  if (!f) fail(path.string(), std::string("cannot write: ") + sf_strerror(nullptr));
  const sf_count_t frames =
      static_cast<sf_count_t>(clean.size() / static_cast<std::size_t>(b.channels));
  const sf_count_t n = frames > 0 ? sf_writef_float(f, clean.data(), frames) : 0;
  const int closed = sf_close(f);
  std::error_code ec;
  if (n != frames || closed != 0) {
    std::filesystem::remove(tmp, ec);
    fail(path.string(), "short write");
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) fail(path.string(), "cannot rename into place: " + ec.message());
}

}  // namespace dancecraft::audio
