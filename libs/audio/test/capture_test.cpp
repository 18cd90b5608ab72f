#include "dancecraft/audio/capture.hpp"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <chrono>
#include <string>

#include "dancecraft/core/error.hpp"
#include "test_files.hpp"

namespace dancecraft::audio {
namespace {

// Points libpulse at a socket that does not exist. With an explicit server libpulse neither
// tries the default ones nor autospawns a daemon, so opening fails at once even on a
// desktop where a sound server runs; a client.conf with autospawn off backs that up.
class NoSoundServer {
 public:
  NoSoundServer() {
    const std::string conf = (dir_ / "client.conf").string();
    testing::spit(conf, "autospawn = no\n");
    const std::string server = "unix:" + (dir_ / "no-such-socket").string();
    ::setenv("PULSE_SERVER", server.c_str(), 1);
    ::setenv("PULSE_CLIENTCONFIG", conf.c_str(), 1);
  }
  ~NoSoundServer() {
    ::unsetenv("PULSE_SERVER");
    ::unsetenv("PULSE_CLIENTCONFIG");
  }

 private:
  testing::TempDir dir_;
};

std::string open_error(int rate, const std::string& device) {
  try {
    DeviceCapture c(rate, device);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(DeviceCapture, WithoutAServerFailsFastNamingTheDevice) {
  NoSoundServer none;
  const auto start = std::chrono::steady_clock::now();
  const std::string named = open_error(16000, "alsa_input.test_mic");
  const std::string fallback = open_error(16000, "");
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 2.0);
  EXPECT_EQ(named.rfind("sound device 'alsa_input.test_mic': ", 0), 0u) << named;
  EXPECT_EQ(fallback.rfind("sound device 'default source': ", 0), 0u) << fallback;
  if (device_capture_available()) {
    EXPECT_NE(named.find("cannot open for capture through PulseAudio"), std::string::npos) << named;
  } else {
    EXPECT_NE(named.find("built without PulseAudio"), std::string::npos) << named;
  }
}

TEST(DeviceCapture, RefusesRatesOutsideTheLimits) {
  NoSoundServer none;
  const std::string e = open_error(1000, "mic");
  if (device_capture_available()) {
    EXPECT_EQ(e, "sound device 'mic': capture rate 1000 Hz is outside 8000..192000 Hz");
  } else {
    EXPECT_NE(e.find("built without PulseAudio"), std::string::npos) << e;
  }
}

}  // namespace
}  // namespace dancecraft::audio
