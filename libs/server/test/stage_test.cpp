#include "dancecraft/server/stage.hpp"

#include <gtest/gtest.h>

#include <filesystem>

#include "../../synth/test/synth_test_clips.hpp"
#include "dancecraft/audio/audio_buffer.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/core/data_path.hpp"

namespace dancecraft::server {
namespace {

namespace fs = std::filesystem;
using motion::ClipKind;

const fs::path kTango = fs::path(DANCECRAFT_TEST_DATA) / "audio-examples" /
                        "latin_tango_macleod_tango_de_manzana_first120s.ogg";

// The live path: audio arriving in real time, one frame's worth per frame, the song located
// by the stage and its routine played.
TEST(Stage, PlaysARoutineWhenTheLiveInputReachesItsRange) {
  motion::Library lib;
  lib.clips.push_back(synth::test::clip("d/a", ClipKind::kDance, "salsa",
                                        synth::test::flapping(0.5f, 20.0f, 1.4f)));
  lib.clips.push_back(
      synth::test::clip("i/stand", ClipKind::kIdle, "idle", synth::test::flapping(0.0f, 10.0f)));
  const std::vector<synth::Segment> segments = synth::cut_segments(lib);
  lib.clips.push_back(synth::test::clip("r/steps", ClipKind::kDance, "tango",
                                        synth::test::flapping(0.7f, 20.0f, 1.0f)));
  const audio::AudioBuffer b = audio::decode_file(kTango);
  const std::vector<float> mono = audio::to_mono(b);
  StageOptions o;
  o.routines.tracks.push_back(analysis::reference_track("tango", mono, b.sample_rate));
  o.routines.routines.push_back(
      {.name = "steps", .track = 0, .start_s = 33, .end_s = 40, .clip = 2, .clip_start_s = 1});
  Stage stage(lib, segments,
              std::make_shared<inbetween::TransitionGenerator>("/nonexistent/weights.safetensors"),
              analysis::load_analyzer_models(core::resolve_models_dir(std::nullopt)), b.sample_rate,
              o);
  // The tango from 24 s on: its 33 s come 9 s into the input.
  const double from = 24.0;
  const auto per_frame = static_cast<std::size_t>(b.sample_rate / 30);
  auto start = static_cast<std::size_t>(from * b.sample_rate);
  int inside = 0, routine_frames = 0;
  for (int f = 0; f < 20 * 30; ++f, start += per_frame) {
    stage.push_audio(std::span(mono).subspan(start, per_frame));
    (void)stage.next_frame();
    const StageStatus s = stage.status();
    const double song = from + (f + 1) / 30.0;
    if (s.clip == "r/steps") {
      ++routine_frames;
      EXPECT_GT(song, 32.9);
      EXPECT_LT(song, 40.1);
      EXPECT_EQ(s.routine, "steps");
    }
    if (song > 33.1 && song < 39.9) {
      ++inside;
      EXPECT_EQ(s.clip, "r/steps") << song;
    }
  }
  EXPECT_GT(inside, 200);
  EXPECT_GE(routine_frames, inside);
  EXPECT_EQ(stage.status().routine, "");
}

}  // namespace
}  // namespace dancecraft::server
