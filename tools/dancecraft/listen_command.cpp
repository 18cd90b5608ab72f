// dancecraft listen [--device NAME] [--seconds N] [--json]: the analyzer on the machine's
// sound device (PulseAudio), printing each descriptor as it is made.
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>

#include "commands.hpp"
#include "dancecraft/analysis/analyzer.hpp"
#include "dancecraft/audio/capture.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"

namespace dancecraft::cli {

void add_listen_command(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "listen", "Analyse the sound device live (PulseAudio), one line per 0.3 s hop");
  static std::string device;
  static std::optional<std::string> models;
  static double seconds = 0;
  static int rate = 48000;
  cmd->add_option("--device", device, "PulseAudio source (default: the server's default source)");
  cmd->add_option("--seconds", seconds, "Stop after this long (default: run until interrupted)");
  cmd->add_option("--rate", rate, "Capture rate in Hz")->check(CLI::Range(8000, 192000));
  cmd->add_option("--models", models, "Pretrained weights folder");
  cmd->callback([] {
    if (!audio::device_capture_available())
      fail("listen", "this build has no sound-device capture (needs libpulse-dev)");
    audio::DeviceCapture capture(rate, device);
    analysis::Analyzer analyzer(analysis::load_analyzer_models(core::resolve_models_dir(models)),
                                rate);
    std::vector<float> block(static_cast<std::size_t>(rate / 50));  // 20 ms
    std::vector<analysis::Descriptor> hops;
    std::fprintf(stderr, "listening on %s at %d Hz\n", capture.device().c_str(), rate);
    while (seconds <= 0 || analyzer.time_s() < seconds) {
      capture.read(block);
      hops.clear();
      analyzer.push(block, hops);
      for (const auto& d : hops)
        std::printf("%8.2f s  energy %.3f  %6.1f LUFS  %6.1f BPM (%.2f)  %-4s %-8s\n", d.time_s,
                    d.energy, d.loudness_lufs, d.tempo_bpm, d.tempo_confidence,
                    std::string(analysis::to_string(d.type)).c_str(),
                    std::string(analysis::to_string(d.reason)).c_str());
      std::fflush(stdout);
    }
  });
}

}  // namespace dancecraft::cli
