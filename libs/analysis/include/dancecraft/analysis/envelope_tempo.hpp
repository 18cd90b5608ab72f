#pragma once
// Tempo of a recording known only by its onset-strength envelope, such as the
// Dance-with-Melody sequences whose music is absent from ../shared (each has
// music_onset_25fps.csv instead). The envelope is normalised to its 99th percentile,
// resampled to the tracker's 50 frames/s and run through the same TempoTracker the live
// analyzer uses, hop by hop; the label is the median of the hop tempos once 5 s have been
// heard, and its stability the fraction of hops within 4 % of that median.
#include <cstddef>
#include <filesystem>
#include <span>
#include <vector>

namespace dancecraft::analysis {

struct EnvelopeTempo {
  float bpm = 0;         // 0 when the envelope holds no beat
  float stability = 0;   // 0..1
  float second_bpm = 0;  // the most common hop tempo more than 4 % away from bpm, 0 if none
  std::size_t hops = 0;  // hops that voted
};

// A Dance-with-Melody music_onset_25fps.csv: a header, then "frame,onset" rows. Throws Error
// naming the file and line on a malformed row.
std::vector<float> read_onset_csv(const std::filesystem::path& file);

// `envelope`: onset strength, one value per frame at `fps`; non-finite values count as 0.
EnvelopeTempo envelope_tempo(std::span<const float> envelope, double fps);

}  // namespace dancecraft::analysis
