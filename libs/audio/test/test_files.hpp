#pragma once
// Helpers shared by the audio tests: a private temporary folder per test (ctest runs the
// tests in parallel processes) and small sound files written with libsndfile.
#include <gtest/gtest.h>
#include <sndfile.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <span>
#include <string>
#include <system_error>

namespace dancecraft::audio::testing {

class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = "dancecraft-audio-" + std::to_string(::getpid());
    if (info) name += std::string("-") + info->test_suite_name() + "-" + info->name();
    path_ = std::filesystem::temp_directory_path() / name;
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// Writes interleaved samples with libsndfile; `format` is e.g. SF_FORMAT_WAV | SF_FORMAT_PCM_16.
// Returns false (and records a failure) if libsndfile refuses.
inline bool write_sound(const std::filesystem::path& path, int rate, int channels, int format,
                        std::span<const float> samples) {
  SF_INFO info{};
  info.samplerate = rate;
  info.channels = channels;
  info.format = format;
  SNDFILE* f = sf_open(path.c_str(), SFM_WRITE, &info);
  if (!f) {
    ADD_FAILURE() << "cannot write " << path << ": " << sf_strerror(nullptr);
    return false;
  }
  // Float files keep what they are given (NaN, 1.5): no clipping on write.
  sf_command(f, SFC_SET_CLIPPING, nullptr, SF_FALSE);
  const sf_count_t frames = static_cast<sf_count_t>(samples.size()) / channels;
  const sf_count_t n = frames > 0 ? sf_writef_float(f, samples.data(), frames) : 0;
  sf_close(f);
  if (n != frames) {
    ADD_FAILURE() << "short write to " << path;
    return false;
  }
  return true;
}

inline std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

inline void spit(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

}  // namespace dancecraft::audio::testing
