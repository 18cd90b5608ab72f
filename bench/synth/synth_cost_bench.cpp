// Cost of the synthesizer on one core: next_frame() per 30 fps frame and update() per 0.3 s
// hop, over a minute of music with tempo changes, silence and restarts, with the transition
// network (when its weights are there) and with the SLERP fallback, side by side. "plan" is
// the calls of either kind that planned a transition (sampled its frames, queued the job).
// Usage: bench_synth_cost [--library build/library.dclib] [--seconds S] [--json]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "common/harness.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/synth/synthesizer.hpp"

using namespace dancecraft;
using Clock = std::chrono::steady_clock;

namespace {

struct Result {
  std::string method;
  double frame_median_us = 0, frame_p99_us = 0, frame_max_us = 0, update_median_us = 0,
         update_max_us = 0;
  // The calls (update() or next_frame()) that planned a transition: the costly ones.
  double plan_median_us = 0, plan_max_us = 0;
  std::size_t transitions = 0;
  int late = 0;  // switches whose worker was late (the bench's clock runs 66x fast)
};

double pct(std::vector<double>& v, double p) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[std::min(v.size() - 1, static_cast<std::size_t>(p * v.size()))];
}

Result run(const motion::Library& lib, const std::vector<synth::Segment>& segments,
           std::shared_ptr<const inbetween::TransitionGenerator> g, double seconds,
           std::string name) {
  synth::SynthOptions o;
  o.wait_for_worker = false;  // live mode: the frame clock never waits
  synth::Synthesizer s(lib, segments, g, o);
  std::vector<double> frame_us, update_us, plan_us;
  const int hops = static_cast<int>(seconds / 0.3);
  for (int h = 0; h < hops; ++h) {
    analysis::Descriptor d;
    const double t = h * 0.3;
    // 10 s silence, then music whose tempo steps every 15 s, a 5 s pause at 40 s.
    const bool music = t >= 10 && !(t >= 40 && t < 45);
    d.type = music ? analysis::MusicType::kFast : analysis::MusicType::kNone;
    d.tempo_bpm = music ? static_cast<float>(90 + 15 * (static_cast<int>(t / 15) % 4)) : 0;
    d.energy = music ? 0.6f : 0;
    int plans = s.plans_made();
    auto t0 = Clock::now();
    s.update(d);
    update_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    if (s.plans_made() != plans) plan_us.push_back(update_us.back());
    for (int f = 0; f < 9; ++f) {
      plans = s.plans_made();
      t0 = Clock::now();
      (void)s.next_frame();
      frame_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
      if (s.plans_made() != plans) plan_us.push_back(frame_us.back());
      // Live pacing is 33 ms a frame; a short sleep lets the worker run as it would live.
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
  }
  Result r{std::move(name)};
  r.frame_median_us = pct(frame_us, 0.5);
  r.frame_p99_us = pct(frame_us, 0.99);
  r.frame_max_us = frame_us.empty() ? 0 : frame_us.back();
  r.update_median_us = pct(update_us, 0.5);
  r.update_max_us = update_us.empty() ? 0 : update_us.back();
  r.plan_median_us = pct(plan_us, 0.5);
  r.plan_max_us = plan_us.empty() ? 0 : plan_us.back();
  r.transitions = s.transitions().size();
  r.late = s.late_switches();
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  bench::Cli cli("bench_synth_cost", "The synthesizer's cost per frame and per hop, live mode");
  std::string library = "build/library.dclib";
  double seconds = 60;
  cli.app.add_option("--library", library, "motion library");
  cli.app.add_option("--seconds", seconds, "seconds of dance per method (at least 3)");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  const bool json = cli.json;
  seconds = std::max(3.0, seconds);
  cli.start(1);
  try {
    const motion::Library lib = motion::load_library(library);
    const std::vector<synth::Segment> segments = synth::cut_segments(lib);
    std::vector<Result> results;
    auto net =
        std::make_shared<inbetween::TransitionGenerator>(inbetween::default_transition_weights());
    if (net->learned())
      results.push_back(run(lib, segments, net, seconds, "synthesizer + transition net"));
    results.push_back(run(lib, segments,
                          std::make_shared<inbetween::TransitionGenerator>("/nonexistent/slerp"),
                          seconds, "synthesizer + SLERP fallback"));
    nlohmann::json out = nlohmann::json::array();
    bench::Table table;
    table.text("method (1 core, live mode)", 32);
    for (const char* h : {"frame med us", "frame p99 us", "frame max us", "update med us",
                          "update max us", "plan med us", "plan max us"})
      table.number(h, 2);
    table.number("jumps", 0, 6).number("late", 0, 5);
    for (const Result& r : results) {
      out.push_back({{"method", r.method},
                     {"frame_median_us", r.frame_median_us},
                     {"frame_p99_us", r.frame_p99_us},
                     {"frame_max_us", r.frame_max_us},
                     {"update_median_us", r.update_median_us},
                     {"update_max_us", r.update_max_us},
                     {"plan_median_us", r.plan_median_us},
                     {"plan_max_us", r.plan_max_us},
                     {"transitions", r.transitions},
                     {"late_switches", r.late}});
      table.row({r.method, r.frame_median_us, r.frame_p99_us, r.frame_max_us, r.update_median_us,
                 r.update_max_us, r.plan_median_us, r.plan_max_us,
                 static_cast<double>(r.transitions), static_cast<double>(r.late)});
    }
    if (json)
      cli.write_json(std::move(out));
    else
      table.print();
  } catch (const Error& e) {
    std::cerr << "bench_synth_cost: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
