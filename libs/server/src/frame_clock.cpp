// The frame clock (30 fps on its own thread: every session's next pose frame, handed to the
// network thread for its viewers) and the analysis workers it feeds with sessions that have
// new audio, so no analyzer ever holds up the beat.
#include <algorithm>
#include <iostream>

#include "server_state.hpp"
#include "viewer_session.hpp"

namespace dancecraft::server {

void Server::Impl::run_clock() {
  using Clock = std::chrono::steady_clock;
  const auto period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / options.fps));
  auto next = Clock::now();
  double owed = 0;  // looped-audio samples due, fractional
  std::size_t cursor = 0;
  std::vector<float> block;
  std::vector<SessionPtr> snapshot;
  std::uint64_t tick = 0;
  while (running) {
    {
      std::lock_guard lock(sessions_mutex);
      snapshot.clear();
      for (const auto& [name, s] : sessions) snapshot.push_back(s);
    }
    if (!looped.mono.empty() && main_session->stage) {
      owed += looped.rate / options.fps;
      const auto n = static_cast<std::size_t>(owed);
      owed -= static_cast<double>(n);
      block.resize(n);
      for (std::size_t i = 0; i < n; ++i) {
        block[i] = looped.mono[cursor];
        cursor = (cursor + 1) % looped.mono.size();
      }
      main_session->stage->push_audio(block);
    }
    for (const SessionPtr& s : snapshot)
      if (s->stage && s->stage->has_pending_audio() && !s->queued.exchange(true)) {
        const std::lock_guard lock(jobs_mutex);
        jobs.push_back(s);
        jobs_ready.notify_one();
      }
    for (SessionPtr& s : snapshot) {
      if (!s->stage) continue;  // an edge's session: frames arrive through deliver()
      const PoseFrame f = s->stage->next_frame();
      auto bytes = std::make_shared<std::array<std::byte, kPoseFrameBytes>>();
      encode_pose_frame(f, *bytes);
      if (options.frame_sink) options.frame_sink(s->name, *bytes);
      // No copy of the viewer set per frame: send() only queues and starts an asynchronous
      // write, whose failure (which erases the viewer) is handled later on this thread.
      asio::post(ioc, [self = this, s = std::move(s), sequence = f.sequence,
                       frame = Frame(std::move(bytes))] {
        s->remember(sequence, frame, self->options.recent_frames);
        for (const auto& v : s->viewers) v->send(frame);
      });
    }
    if (++tick % static_cast<std::uint64_t>(std::max(1.0, options.fps)) == 0)
      asio::post(ioc, [self = this] { self->sweep_idle_sessions(); });
    next += period;
    const auto now = Clock::now();
    if (now - next > std::chrono::seconds(1))
      next = now;  // far behind (a stall): start the beat again
    std::this_thread::sleep_until(next);
  }
}

void Server::Impl::run_analyst() {
  for (;;) {
    SessionPtr s;
    {
      std::unique_lock lock(jobs_mutex);
      jobs_ready.wait(lock, [&] { return !jobs.empty() || !running; });
      if (!running) return;
      s = std::move(jobs.front());
      jobs.pop_front();
    }
    try {
      s->stage->analyse();
    } catch (const std::exception& e) {
      std::cerr << "dancecraft serve: session " << s->name << ": analysis failed: " << e.what()
                << "\n";
    }
    s->queued = false;
  }
}

}  // namespace dancecraft::server
