#include "dancecraft/audio/decode.hpp"

#include <gtest/gtest.h>

#include <sndfile.h>
#include "dancecraft/testing/error_of.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "dancecraft/audio/sanitize.hpp"
#include "dancecraft/core/error.hpp"
#include "test_files.hpp"

namespace dancecraft::audio {
namespace {

namespace fs = std::filesystem;
using testing::slurp;
using testing::spit;
using testing::TempDir;
using testing::write_sound;

const fs::path kData = DANCECRAFT_TEST_DATA;

using dancecraft::testing_support::error_of;

std::vector<float> sine(int rate, int channels, double seconds, double hz, float amp) {
  const auto frames = static_cast<std::size_t>(seconds * rate);
  std::vector<float> s(frames * static_cast<std::size_t>(channels));
  for (std::size_t i = 0; i < frames; ++i) {
    for (int c = 0; c < channels; ++c) {
      // Each channel its own phase, so a channel mix-up would show.
      s[i * static_cast<std::size_t>(channels) + static_cast<std::size_t>(c)] = static_cast<float>(
          amp * std::sin(2 * std::numbers::pi * hz * static_cast<double>(i) / rate + c));
    }
  }
  return s;
}

double rms(std::span<const float> x) {
  double s = 0;
  for (float v : x) s += static_cast<double>(v) * v;
  return x.empty() ? 0.0 : std::sqrt(s / static_cast<double>(x.size()));
}

// The 16-bit WAV of `samples`, as bytes.
std::string wav16(const TempDir& dir, int rate, int channels, std::span<const float> samples) {
  const fs::path p = dir / "tmp.wav";
  if (!write_sound(p, rate, channels, SF_FORMAT_WAV | SF_FORMAT_PCM_16, samples)) return "";
  return slurp(p);
}

void put_u32le(std::string& bytes, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i)
    bytes[at + static_cast<std::size_t>(i)] = static_cast<char>((v >> (8 * i)) & 0xff);
}

TEST(Decode, Pcm16WavKeepsRateChannelsAndValues) {
  TempDir dir;
  std::vector<float> s;
  for (int i = 0; i < 1000; ++i) {
    s.push_back(static_cast<float>(i) / 1000.0f);
    s.push_back(-static_cast<float>(i) / 2000.0f);
  }
  const fs::path p = dir / "stereo.wav";
  ASSERT_TRUE(write_sound(p, 44100, 2, SF_FORMAT_WAV | SF_FORMAT_PCM_16, s));
  const AudioBuffer b = decode_file(p);
  EXPECT_EQ(b.sample_rate, 44100);
  EXPECT_EQ(b.channels, 2);
  ASSERT_EQ(b.frames(), 1000u);
  for (std::size_t i = 0; i < s.size(); ++i) {
    // libsndfile writes x * 32767 and reads n / 32768: up to two steps apart.
    if (std::fabs(b.samples[i] - s[i]) > 2.0f / 32768) {
      ADD_FAILURE() << "sample " << i << ": " << b.samples[i] << " vs " << s[i];
      break;
    }
  }
  // Memory and file decode the same bytes identically.
  const AudioBuffer m = decode_memory(slurp(p), "stereo.wav");
  EXPECT_EQ(m.samples, b.samples);
}

TEST(Decode, MultichannelAndExtremeRates) {
  TempDir dir;
  struct Case {
    int rate;
    int channels;
    int format;
  };
  const Case cases[] = {{8000, 6, SF_FORMAT_WAV | SF_FORMAT_PCM_16},
                        {192000, 1, SF_FORMAT_WAV | SF_FORMAT_PCM_24},
                        {48000, 64, SF_FORMAT_WAV | SF_FORMAT_FLOAT},
                        {96000, 8, SF_FORMAT_FLAC | SF_FORMAT_PCM_24}};
  for (const Case& c : cases) {
    const auto s = sine(c.rate, c.channels, 0.25, 440, 0.5f);
    const fs::path p = dir / ("c" + std::to_string(c.channels) + ".snd");
    ASSERT_TRUE(write_sound(p, c.rate, c.channels, c.format, s));
    const AudioBuffer b = decode_file(p);
    EXPECT_EQ(b.sample_rate, c.rate);
    EXPECT_EQ(b.channels, c.channels);
    EXPECT_EQ(b.frames(), static_cast<std::size_t>(c.rate / 4));
    EXPECT_NEAR(b.duration_s(), 0.25, 1e-9);
    ASSERT_EQ(b.samples.size(), s.size());
    // The last channel of the middle frame: interleaving kept.
    const std::size_t at = (b.frames() / 2) * static_cast<std::size_t>(c.channels) +
                           static_cast<std::size_t>(c.channels - 1);
    EXPECT_NEAR(b.samples[at], s[at], 1e-3f) << c.channels << " channels";
  }
}

TEST(Decode, RefusesRatesAndChannelCountsOutsideTheLimits) {
  TempDir dir;
  const auto s = sine(4000, 1, 0.1, 100, 0.5f);
  ASSERT_TRUE(write_sound(dir / "slow.wav", 4000, 1, SF_FORMAT_WAV | SF_FORMAT_PCM_16, s));
  std::string e = error_of([&] { decode_file(dir / "slow.wav"); });
  EXPECT_NE(e.find("slow.wav"), std::string::npos) << e;
  EXPECT_NE(e.find("sample rate 4000 Hz is outside 8000..192000"), std::string::npos) << e;

  const auto f = sine(384000, 1, 0.01, 100, 0.5f);
  ASSERT_TRUE(write_sound(dir / "fast.wav", 384000, 1, SF_FORMAT_WAV | SF_FORMAT_PCM_16, f));
  e = error_of([&] { decode_file(dir / "fast.wav"); });
  EXPECT_NE(e.find("fast.wav: sample rate 384000 Hz"), std::string::npos) << e;

  const std::vector<float> wide(65 * 10, 0.25f);
  ASSERT_TRUE(write_sound(dir / "wide.wav", 48000, 65, SF_FORMAT_WAV | SF_FORMAT_PCM_16, wide));
  e = error_of([&] { decode_file(dir / "wide.wav"); });
  EXPECT_NE(e.find("wide.wav: 65 channels; 1..64"), std::string::npos) << e;
}

TEST(Decode, FloatWavKeepsOvershootAndNaNForTheSanitizer) {
  TempDir dir;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<float> s{0.25f, 1.5f, nan, -2.0f, inf, -0.5f};
  ASSERT_TRUE(write_sound(dir / "f.wav", 16000, 1, SF_FORMAT_WAV | SF_FORMAT_FLOAT, s));
  AudioBuffer b = decode_file(dir / "f.wav");
  ASSERT_EQ(b.samples.size(), s.size());
  EXPECT_EQ(b.samples[0], 0.25f);
  EXPECT_EQ(b.samples[1], 1.5f);
  EXPECT_TRUE(std::isnan(b.samples[2]));
  EXPECT_EQ(b.samples[3], -2.0f);
  EXPECT_TRUE(std::isinf(b.samples[4]));
  const SampleHealth h = sanitize(b.samples);
  EXPECT_EQ(h.non_finite, 2u);
  EXPECT_EQ(h.clipped, 2u);
  EXPECT_EQ(b.samples, (std::vector<float>{0.25f, 1.0f, 0.0f, -1.0f, 0.0f, -0.5f}));
}

TEST(Decode, WrittenVorbisOpusFlacAndMp3Decode) {
  TempDir dir;
  struct Case {
    const char* name;
    int rate;
    int format;
    double tolerance_s;  // lossy codecs may pad or trim a little
  };
  const Case cases[] = {{"v.ogg", 44100, SF_FORMAT_OGG | SF_FORMAT_VORBIS, 0.01},
                        {"o.opus", 48000, SF_FORMAT_OGG | SF_FORMAT_OPUS, 0.03},
                        {"f.flac", 22050, SF_FORMAT_FLAC | SF_FORMAT_PCM_16, 0.0},
                        {"m.mp3", 44100, SF_FORMAT_MPEG | SF_FORMAT_MPEG_LAYER_III, 0.06}};
  for (const Case& c : cases) {
    const auto s = sine(c.rate, 2, 1.0, 440, 0.5f);
    ASSERT_TRUE(write_sound(dir / c.name, c.rate, 2, c.format, s)) << c.name;
    const AudioBuffer b = decode_file(dir / c.name);
    EXPECT_EQ(b.sample_rate, c.rate) << c.name;
    EXPECT_EQ(b.channels, 2) << c.name;
    EXPECT_NEAR(b.duration_s(), 1.0, c.tolerance_s + 1e-9) << c.name;
    // A 0.5 sine has RMS 0.354; lossy coding keeps it within a few percent.
    EXPECT_NEAR(rms(b.samples), 0.5 / std::numbers::sqrt2, 0.02) << c.name;
  }
}

TEST(Decode, MissingEmptyAndDirectoryInputsAreNamed) {
  TempDir dir;
  std::string e = error_of([&] { decode_file(dir / "nope.ogg"); });
  EXPECT_NE(e.find("nope.ogg: no such file"), std::string::npos) << e;
  spit(dir / "empty.wav", "");
  e = error_of([&] { decode_file(dir / "empty.wav"); });
  EXPECT_NE(e.find("empty.wav: empty file"), std::string::npos) << e;
  e = error_of([&] { decode_file(dir.path()); });
  EXPECT_NE(e.find("is a directory"), std::string::npos) << e;
  e = error_of([&] { decode_memory("", "upload.mp3"); });
  EXPECT_EQ(e, "upload.mp3: empty input, not a sound file");
}

TEST(Decode, CorruptAndTruncatedInputs) {
  TempDir dir;
  // Text is not sound, whatever the extension says.
  spit(dir / "notes.wav", "this is not a sound file at all, just text\n");
  std::string e = error_of([&] { decode_file(dir / "notes.wav"); });
  EXPECT_NE(e.find("notes.wav: not a readable sound file"), std::string::npos) << e;

  const auto s = sine(16000, 1, 0.5, 440, 0.5f);
  const std::string wav = wav16(dir, 16000, 1, s);
  ASSERT_EQ(wav.size(), 44u + 2 * s.size());
  // Cut inside the header.
  e = error_of([&] { decode_memory(wav.substr(0, 20), "cut.wav"); });
  EXPECT_NE(e.find("cut.wav: not a readable sound file"), std::string::npos) << e;
  // Header only: the data chunk is empty.
  e = error_of([&] { decode_memory(wav.substr(0, 44), "header.wav"); });
  EXPECT_NE(e.find("header.wav"), std::string::npos) << e;
  EXPECT_FALSE(e.empty());
  // Cut inside the data: what is there decodes (a download that stopped early still plays).
  const AudioBuffer half = decode_memory(wav.substr(0, 44 + 2 * 4000), "half.wav");
  EXPECT_EQ(half.frames(), 4000u);
  EXPECT_NEAR(half.samples[1234], s[1234], 2.0f / 32768);
  // A FLAC with its frames garbled: refused or shorter, never a crash.
  ASSERT_TRUE(write_sound(dir / "x.flac", 16000, 1, SF_FORMAT_FLAC | SF_FORMAT_PCM_16, s));
  std::string flac = slurp(dir / "x.flac");
  for (std::size_t i = flac.size() / 2; i < flac.size(); i += 7)
    flac[i] = static_cast<char>(flac[i] ^ 0x5a);
  try {
    const AudioBuffer b = decode_memory(flac, "garbled.flac");
    EXPECT_LE(b.frames(), s.size());
  } catch (const Error& err) {
    EXPECT_NE(std::string(err.what()).find("garbled.flac"), std::string::npos) << err.what();
  }
}

// Found by audio_decode_fuzz: an Ogg stream whose Vorbis identification header is intact but
// whose next pages are garbage. libsndfile refuses it (and leaks ~6 KB inside libvorbis while
// doing so, see fuzz/audio_decode.lsan); the refusal must name the input.
TEST(Decode, OggWithBrokenVorbisHeadersIsRefused) {
  TempDir dir;
  const auto s = sine(44100, 2, 0.2, 440, 0.5f);
  ASSERT_TRUE(write_sound(dir / "v.ogg", 44100, 2, SF_FORMAT_OGG | SF_FORMAT_VORBIS, s));
  std::string ogg = slurp(dir / "v.ogg");
  const std::size_t second_page = ogg.find("OggS", 4);
  ASSERT_NE(second_page, std::string::npos);
  ASSERT_GT(ogg.size(), second_page + 100);
  // Keep the first page and the second page's capture pattern; overwrite its header fields.
  for (std::size_t i = second_page + 6; i < second_page + 40; ++i) ogg[i] = static_cast<char>(0xff);
  const std::string e = error_of([&] { decode_memory(ogg, "broken.ogg"); });
  EXPECT_EQ(e.rfind("broken.ogg: not a readable sound file: ", 0), 0u) << e;
}

TEST(Decode, ZeroFramesAreRefused) {
  TempDir dir;
  ASSERT_TRUE(write_sound(dir / "silent.wav", 16000, 2, SF_FORMAT_WAV | SF_FORMAT_PCM_16, {}));
  const std::string e = error_of([&] { decode_file(dir / "silent.wav"); });
  EXPECT_NE(e.find("silent.wav: holds no audio frames"), std::string::npos) << e;
}

TEST(Decode, LyingHeaderDoesNotReserveWhatItClaims) {
  TempDir dir;
  const auto s = sine(16000, 1, 0.1, 440, 0.5f);
  std::string wav = wav16(dir, 16000, 1, s);
  ASSERT_EQ(wav.substr(36, 4), "data");
  // RIFF and data sizes claim 4 GiB; only 1600 frames follow.
  put_u32le(wav, 4, 0xfffffff0u);
  put_u32le(wav, 40, 0xffffffe0u);
  const AudioBuffer b = decode_memory(wav, "liar.wav");
  EXPECT_EQ(b.frames(), s.size());
  EXPECT_LE(b.samples.capacity(), std::size_t{1} << 22);
}

TEST(Decode, CapsTheDecodedSampleCount) {
  TempDir dir;
  const auto s = sine(16000, 2, 0.0625, 440, 0.5f);  // 1000 frames, 2000 samples
  const std::string wav = wav16(dir, 16000, 2, s);
  EXPECT_EQ(decode_memory(wav, "ok.wav", 2000).samples.size(), 2000u);
  const std::string e = error_of([&] { decode_memory(wav, "long.wav", 1999); });
  EXPECT_EQ(e, "long.wav: decodes to more than 1999 samples; longer inputs are refused");
}

TEST(Decode, SharedRecordings) {
  struct Case {
    const char* file;
    int rate;
    int channels;
    std::size_t frames;
  };
  // Frame counts are what libsndfile 1.2.0 decodes (the FLAC, Vorbis and speech counts
  // match soxi). The MP3 headers' estimates run high: the metal riff claims 303051 frames
  // but holds 293760 (6.66 s, as tempo.csv says), so only decoded frames are trusted.
  const Case cases[] = {
      {"audio-examples/latin_samba_brid_M4-01-SA.flac", 44100, 2, 251491},
      {"audio-examples/loop_sorohan_trumpet_90bpm.ogg", 44100, 2, 235201},
      {"audio-examples/pop_slow_motion_dream_excerpt.mp3", 44100, 2, 479832},
      {"audio-examples/rock_vandonsel_quick_metal_riff1.mp3", 44100, 2, 293760},
      {"speech/de_picovoice_test.flac", 16000, 1, 84096},
      {"speech/en_librispeech_198-209-0000.ogg", 16000, 1, 222561},
  };
  for (const Case& c : cases) {
    const fs::path p = kData / c.file;
    if (!fs::exists(p)) {
      GTEST_SKIP() << p << " is absent";
    }
    AudioBuffer b = decode_file(p);
    EXPECT_EQ(b.sample_rate, c.rate) << c.file;
    EXPECT_EQ(b.channels, c.channels) << c.file;
    EXPECT_EQ(b.frames(), c.frames) << c.file;
    // Real music and speech: audible, and (after sanitizing) in range.
    const double level = rms(b.samples);
    EXPECT_GT(level, 0.01) << c.file;
    EXPECT_LT(level, 0.5) << c.file;
  }
}

}  // namespace
}  // namespace dancecraft::audio
