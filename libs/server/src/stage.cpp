#include "dancecraft/server/stage.hpp"

#include <algorithm>
#include <string>
#include <utility>

#include "dancecraft/core/error.hpp"

namespace dancecraft::server {

namespace {
void check_rate(double rate) {
  if (!(rate >= 8000 && rate <= 192000))
    fail("audio input", "sample rate " + std::to_string(rate) + " Hz is outside 8000..192000");
}
}  // namespace

Stage::Stage(const motion::Library& library, const std::vector<synth::Segment>& segments,
             std::shared_ptr<const inbetween::TransitionGenerator> transitions,
             std::shared_ptr<const analysis::AnalyzerModels> models, double input_rate,
             StageOptions options)
    : library_(&library),
      segments_(&segments),
      models_(std::move(models)),
      options_(options),
      dancer_(library, segments, std::move(transitions), options.synth) {
  check_rate(input_rate);
  rate_ = pending_rate_ = analysed_rate_ = input_rate;
  analyzer_ = std::make_unique<analysis::Analyzer>(models_, analysed_rate_, options_.analyzer);
  status_.input_rate = rate_;
  if (!options_.routines.routines.empty()) {
    dancer_.set_routines(options_.routines.routines);
    locator_ = std::make_unique<analysis::SongLocator>(options_.routines.tracks);
  }
}

void Stage::push_audio(std::span<const float> mono) {
  const std::lock_guard lock(audio_mutex_);
  samples_in_ += mono.size();
  pending_.insert(pending_.end(), mono.begin(), mono.end());
  const auto cap = static_cast<std::size_t>(options_.max_pending_s * pending_rate_);
  if (pending_.size() > cap) {
    const std::size_t drop = pending_.size() - cap;
    pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(drop));
    samples_dropped_ += drop;
  }
}

void Stage::set_input_rate(double rate) {
  check_rate(rate);
  const std::lock_guard lock(audio_mutex_);
  pending_.clear();
  pending_rate_ = rate;
}

bool Stage::has_pending_audio() const {
  const std::lock_guard lock(audio_mutex_);
  return !pending_.empty() || pending_rate_ != analysed_rate_;
}

std::size_t Stage::analyse() {
  double rate = 0;
  {
    const std::lock_guard lock(audio_mutex_);
    block_.swap(pending_);  // pending_ takes the empty block_: both buffers keep their capacity
    rate = pending_rate_;
  }
  if (rate != analysed_rate_) {
    analysed_rate_ = rate;
    analyzer_ = std::make_unique<analysis::Analyzer>(models_, analysed_rate_, options_.analyzer);
  }
  made_.clear();
  if (!block_.empty()) analyzer_->push(block_, made_);
  std::optional<analysis::SongMatch> song;
  const bool located = locator_ && !block_.empty();
  if (located) {
    locator_->push(block_, analysed_rate_);  // a new rate restarts its stream
    song = locator_->locate();
  }
  block_.clear();
  if (!made_.empty() || located) {
    const std::lock_guard lock(ready_mutex_);
    ready_.insert(ready_.end(), made_.begin(), made_.end());
    if (located) {
      ready_song_ = song;
      song_ready_ = true;
    }
  }
  return made_.size();
}

PoseFrame Stage::next_frame() {
  if (inline_analysis_) analyse();
  double rate = 0;
  std::uint64_t in = 0, dropped = 0;
  {
    const std::lock_guard lock(audio_mutex_);
    rate = pending_rate_;
    in = samples_in_;
    dropped = samples_dropped_;
  }
  rate_ = rate;
  hops_.clear();
  std::optional<analysis::SongMatch> song;
  bool song_ready = false;
  {
    const std::lock_guard lock(ready_mutex_);
    hops_.swap(ready_);
    song_ready = std::exchange(song_ready_, false);
    song = ready_song_;
  }
  if (song_ready) {
    // The song is at position_s as the newest input plays, that is now on the frame clock
    // (the analyzer's descriptors live with the same transport delay).
    if (song) song->time_s = dancer_.frames_out() / 30.0 + options_.synth.stream_offset_s;
    dancer_.set_song_position(song);
  }
  for (const analysis::Descriptor& d : hops_) dancer_.update(d);

  PoseFrame f;
  f.pose = dancer_.next_frame();
  f.sequence = sequence_++;
  f.time_s = static_cast<double>(dancer_.frames_out()) / 30.0;
  f.activity = dancer_.activity();
  {
    const std::lock_guard lock(status_mutex_);
    if (!hops_.empty()) status_.music = hops_.back();
    f.music_type = status_.music.type;
    f.tempo_bpm = status_.music.tempo_bpm;
    f.energy = status_.music.energy;
    status_.frames = sequence_;
    status_.time_s = f.time_s;
    status_.activity = f.activity;
    const int c = dancer_.shown_clip();
    status_.clip = c >= 0 ? library_->clips[static_cast<std::size_t>(c)].info.name : "";
    const int s = dancer_.current_segment();
    status_.style = s >= 0 ? (*segments_)[static_cast<std::size_t>(s)].style : "";
    status_.input_rate = rate_;
    status_.samples_in = in;
    status_.samples_dropped = dropped;
    status_.transitions = dancer_.transitions().size();
    status_.late_switches = dancer_.late_switches();
    const int r = dancer_.routine();
    status_.routine = r >= 0 ? options_.routines.routines[static_cast<std::size_t>(r)].name : "";
    recorded_.push_back(f.pose);
    if (recorded_.size() > options_.record_frames) recorded_.pop_front();
  }
  return f;
}

std::vector<synth::Pose> Stage::recorded() const {
  const std::lock_guard lock(status_mutex_);
  return {recorded_.begin(), recorded_.end()};
}

StageStatus Stage::status() const {
  const std::lock_guard lock(status_mutex_);
  return status_;
}

}  // namespace dancecraft::server
