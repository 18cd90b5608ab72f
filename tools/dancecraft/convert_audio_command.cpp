// dancecraft convert-audio IN -o OUT.wav: an excerpt of any audio file as 16-bit WAV, with
// optional silence after it (a fake microphone for the browser tests: music, then quiet).
#include <algorithm>
#include <iostream>

#include "commands.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/audio/encode.hpp"
#include "dancecraft/core/error.hpp"

namespace dancecraft::cli {

void add_convert_audio_command(CLI::App& app) {
  struct Options {
    std::string in, out;
    double start = 0, seconds = 0, silence = 0;
  };
  auto o = std::make_shared<Options>();
  auto* cmd =
      app.add_subcommand("convert-audio", "Write an excerpt of an audio file as 16-bit WAV");
  cmd->add_option("input", o->in, "Audio file (WAV, FLAC, OGG, MP3)")->required();
  cmd->add_option("-o,--out", o->out, "WAV file to write")->required();
  cmd->add_option("--start", o->start, "Start of the excerpt, seconds")
      ->check(CLI::Range(0.0, 1e6));
  cmd->add_option("--seconds", o->seconds, "Length of the excerpt (0: to the end)")
      ->check(CLI::Range(0.0, 1e6));
  cmd->add_option("--then-silence", o->silence, "Seconds of silence appended")
      ->check(CLI::Range(0.0, 3600.0));
  cmd->callback([o] {
    audio::AudioBuffer b = audio::decode_file(o->in);
    const auto ch = static_cast<std::size_t>(b.channels);
    const std::size_t frames = b.samples.size() / ch;
    const auto first = std::min(frames, static_cast<std::size_t>(o->start * b.sample_rate));
    const auto count =
        o->seconds > 0
            ? std::min(frames - first, static_cast<std::size_t>(o->seconds * b.sample_rate))
            : frames - first;
    std::vector<float> cut(b.samples.begin() + static_cast<std::ptrdiff_t>(first * ch),
                           b.samples.begin() + static_cast<std::ptrdiff_t>((first + count) * ch));
    cut.resize(cut.size() + static_cast<std::size_t>(o->silence * b.sample_rate) * ch, 0.0f);
    b.samples = std::move(cut);
    audio::write_wav(o->out, b);
    std::cerr << "convert-audio: " << b.duration_s() << " s at " << b.sample_rate << " Hz -> "
              << o->out << "\n";
  });
}

}  // namespace dancecraft::cli
