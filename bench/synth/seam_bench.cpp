// Seam quality: how much a transition's two seams (into the 30 generated frames, and out of
// them into the new segment) jolt the body, against the same statistic everywhere inside the
// captured dance. Per frame f: the mean over joints of the acceleration |p[f+1] - 2p[f] + p[f-1]|
// (a jump in velocity) and of the jerk (a jump in acceleration); a seam's value is the largest
// over the two frames that touch it. Foot skating: mean horizontal speed of a foot that is
// within 3 cm of the floor (the lowest toe within 1 s, not reaching across a seam), in the
// 15 frames either side of a seam and over the transition's own frames, against the mocap.
// Idle: the same number of minutes of silence, and how much the body moves (mean joint speed,
// with and without the hips' travel) in idle-to-idle transitions against the idle segments:
// a transition between two standing poses should not look like dancing.
// Usage: bench_seams [--library build/library.dclib] [--minutes M] [--json]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/harness.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"
#include "dancecraft/synth/kinematic_beats.hpp"
#include "dancecraft/synth/synthesizer.hpp"

using namespace dancecraft;
namespace canon = motion::canonical;

namespace {

constexpr int J = canon::kJointCount;
constexpr int kFloorHalf = 30;  // frames either side of a frame that give its floor

struct Curves {
  std::vector<double> accel, jerk, skate;  // per frame (skate: NaN where no foot is planted)
};

// Per-frame statistics of a motion given as world joint positions (frames x J), 30 fps.
// `seams`: sorted frames where a new piece of motion starts (a transition's first frame, the
// segment after it); the floor window does not reach across them, so a source whose toes sit
// higher than its neighbour's still has contacts next to a seam.
Curves curves(const std::vector<Vec3>& p, int frames, const std::vector<int>& seams = {}) {
  Curves c;
  c.accel.assign(static_cast<std::size_t>(frames), 0.0);
  c.jerk.assign(static_cast<std::size_t>(frames), 0.0);
  c.skate.assign(static_cast<std::size_t>(frames), std::nan(""));
  const double fps = 30.0;
  auto at = [&](int f, int j) -> const Vec3& {
    return p[static_cast<std::size_t>(f) * J + static_cast<std::size_t>(j)];
  };
  for (int f = 1; f + 1 < frames; ++f) {
    double a = 0;
    for (int j = 0; j < J; ++j) a += (at(f + 1, j) - 2 * at(f, j) + at(f - 1, j)).norm();
    c.accel[static_cast<std::size_t>(f)] = a / J * fps * fps;
  }
  for (int f = 2; f + 1 < frames; ++f)
    c.jerk[static_cast<std::size_t>(f)] =
        std::abs(c.accel[static_cast<std::size_t>(f)] - c.accel[static_cast<std::size_t>(f - 1)]) *
        fps;
  // Foot contact: the toe within 3 cm of the floor, where the floor is the lowest toe (either
  // foot) within 1 s of the frame. One floor for a whole clip or a whole dance was used
  // before: toe joints sit 1-7 cm above the sole depending on the source, so a single low
  // frame anywhere (a DWM dip 5 cm below its floor) decided which contacts a 10-minute dance
  // had, and the figure moved by 2x between a 3- and a 10-minute run.
  std::vector<float> floor(static_cast<std::size_t>(frames), 1e9f);
  for (int f = 0; f < frames; ++f) {
    const auto next = std::upper_bound(seams.begin(), seams.end(), f);
    const int piece_begin = next == seams.begin() ? 0 : *(next - 1);
    const int piece_end = next == seams.end() ? frames : *next;
    const int lo = std::max({0, f - kFloorHalf, piece_begin}),
              hi = std::min({frames, f + kFloorHalf + 1, piece_end});
    for (int g = lo; g < hi; ++g)
      floor[static_cast<std::size_t>(f)] =
          std::min({floor[static_cast<std::size_t>(f)], at(g, canon::kLeftToes).y(),
                    at(g, canon::kRightToes).y()});
  }
  for (int toe : {canon::kLeftToes, canon::kRightToes}) {
    for (int f = 1; f < frames; ++f) {
      if (at(f, toe).y() > floor[static_cast<std::size_t>(f)] + 0.03f) continue;
      Vec3 d = at(f, toe) - at(f - 1, toe);
      d.y() = 0;
      const double v = d.norm() * fps;
      double& s = c.skate[static_cast<std::size_t>(f)];
      s = std::isnan(s) ? v : std::max(s, v);
    }
  }
  return c;
}

std::vector<Vec3> positions(const motion::Motion& m) {
  return motion::joint_positions(canon::skeleton(), m);
}

double percentile(std::vector<double> v, double q) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

double mean_of(const std::vector<double>& v) {
  double s = 0;
  std::size_t n = 0;
  for (double x : v)
    if (!std::isnan(x)) s += x, ++n;
  return n ? s / static_cast<double>(n) : 0;
}

}  // namespace

int main(int argc, char** argv) {
  bench::Cli cli("bench_seams", "Acceleration and jerk at transition seams, and foot skating");
  std::string library_path = "build/library.dclib";
  double minutes = 10;
  cli.app.add_option("--library", library_path, "motion library");
  cli.app.add_option("--minutes", minutes, "minutes of dance per method (at least 0.5)");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  const bool json = cli.json;
  minutes = std::max(0.5, minutes);
  cli.start(1);
  try {
    const motion::Library lib = motion::load_library(library_path);
    const std::vector<synth::Segment> segments = synth::cut_segments(lib);
    // The mocap reference: every frame of every dance clip (max over two frames, as at seams).
    std::vector<double> ref_accel, ref_jerk, ref_skate;
    for (const motion::LibraryClip& clip : lib.clips) {
      if (clip.info.kind != motion::ClipKind::kDance || clip.motion.num_frames < 4) continue;
      const Curves c = curves(positions(clip.motion), clip.motion.num_frames);
      for (std::size_t f = 3; f + 1 < c.accel.size(); ++f) {
        ref_accel.push_back(std::max(c.accel[f - 1], c.accel[f]));
        ref_jerk.push_back(std::max(c.jerk[f - 1], c.jerk[f]));
      }
      ref_skate.insert(ref_skate.end(), c.skate.begin(), c.skate.end());
    }
    struct Method {
      std::string name;
      std::shared_ptr<const inbetween::TransitionGenerator> g;
      int seam_blend = 10;  // SynthOptions::seam_blend_frames
      bool feet = true;     // SynthOptions::plant_feet
    };
    std::vector<Method> methods;
    auto net =
        std::make_shared<inbetween::TransitionGenerator>(inbetween::default_transition_weights());
    auto slerp = std::make_shared<inbetween::TransitionGenerator>("/nonexistent/slerp");
    if (net->learned()) {
      methods.push_back({"net + blend + feet", net, 10, true});
      methods.push_back({"net + seam blend", net, 10, false});
      methods.push_back({"net, as generated", net, 0, false});
    }
    methods.push_back({"SLERP + blend + feet", slerp, 10, true});
    methods.push_back({"SLERP, as generated", slerp, 0, false});
    const double ra = percentile(ref_accel, 0.95), rj = percentile(ref_jerk, 0.95),
                 rs = mean_of(ref_skate);
    nlohmann::json out{{"mocap", {{"accel_p95", ra}, {"jerk_p95", rj}, {"skate_mean", rs}}},
                       {"methods", nlohmann::json::array()}};
    if (!json) {
      std::printf("%-20s %6s %10s %6s %9s %6s %10s %6s %10s %6s %14s %6s %13s\n", "", "seams",
                  "accel p95", "ratio", "jerk p95", "ratio", "skate m/s", "ratio", "gap skate",
                  "ratio", "in-trans accel", "ratio", "segment skate");
      std::printf("%-20s %6s %10.2f %6s %9.1f %6s %10.3f %6s %10.3f %6s %14.2f %6s %13.3f\n",
                  "mocap (every frame)", "", ra, "1", rj, "1", rs, "1", rs, "1", ra, "1", rs);
    }
    for (const Method& m : methods) {
      synth::SynthOptions o;
      o.seed = 11;
      o.seam_blend_frames = m.seam_blend;
      o.plant_feet = m.feet;
      synth::Synthesizer s(lib, segments, m.g, o);
      const int frames = static_cast<int>(minutes * 60 * 30);
      motion::Motion dance = motion::Motion::with_size(frames, J, 30.0f);
      for (int f = 0; f < frames; ++f) {
        if (f % 9 == 0) {
          analysis::Descriptor d;
          d.type = analysis::MusicType::kFast;
          const int block = f / (30 * 20);  // the tempo steps every 20 s
          d.tempo_bpm = static_cast<float>(90 + 10 * (block % 7));
          d.energy = 0.2f + 0.1f * static_cast<float>(block % 7);
          s.update(d);
        }
        synth::write_pose(s.next_frame(), dance, f);
      }
      std::vector<int> seams;
      for (const synth::TransitionEvent& e : s.transitions())
        for (std::int64_t f : {e.frame, e.frame + inbetween::TransitionGenerator::kGap})
          if (f > 0 && f < frames) seams.push_back(static_cast<int>(f));
      std::sort(seams.begin(), seams.end());
      const Curves c = curves(positions(dance), frames, seams);
      std::vector<double> accel, jerk, skate, inside, gap_skate;
      for (const synth::TransitionEvent& e : s.transitions()) {
        // Every frame of the transition and 3 either side: a seam blend must not just move
        // the jolt off the seam frames into its ease.
        for (std::int64_t f = e.frame - 3; f < e.frame + inbetween::TransitionGenerator::kGap + 3;
             ++f)
          if (f >= 1 && static_cast<std::size_t>(f) + 1 < c.accel.size())
            inside.push_back(c.accel[static_cast<std::size_t>(f)]);
        for (std::int64_t f = e.frame; f < e.frame + inbetween::TransitionGenerator::kGap; ++f)
          if (f >= 1 && static_cast<std::size_t>(f) < c.skate.size())
            gap_skate.push_back(c.skate[static_cast<std::size_t>(f)]);
        for (std::int64_t seam : {e.frame, e.frame + inbetween::TransitionGenerator::kGap}) {
          const auto f = static_cast<std::size_t>(seam);
          if (f < 3 || f + 2 >= c.accel.size()) continue;
          accel.push_back(std::max(c.accel[f - 1], c.accel[f]));
          jerk.push_back(std::max(c.jerk[f - 1], c.jerk[f]));
          for (std::size_t g = f >= 15 ? f - 15 : 0; g < std::min(c.skate.size(), f + 16); ++g)
            skate.push_back(c.skate[g]);
        }
      }
      const double a = percentile(accel, 0.95), j = percentile(jerk, 0.95), k = mean_of(skate);
      // The same dance's own segment frames, 15 or more from any transition: the skating of
      // the captured material this run happened to play, a reference with its mix of sources.
      std::vector<char> near(c.skate.size(), 0);
      for (const synth::TransitionEvent& e : s.transitions())
        for (std::int64_t f = e.frame - 15; f < e.frame + inbetween::TransitionGenerator::kGap + 15;
             ++f)
          if (f >= 0 && static_cast<std::size_t>(f) < near.size())
            near[static_cast<std::size_t>(f)] = 1;
      std::vector<double> away;
      for (std::size_t f = 0; f < c.skate.size(); ++f)
        if (!near[f]) away.push_back(c.skate[f]);
      const double in = percentile(inside, 0.95), gk = mean_of(gap_skate), ak = mean_of(away);
      out["methods"].push_back({{"method", m.name},
                                {"seams", accel.size()},
                                {"accel_p95", a},
                                {"accel_ratio", a / ra},
                                {"jerk_p95", j},
                                {"jerk_ratio", j / rj},
                                {"skate_mean", k},
                                {"skate_ratio", k / rs},
                                {"transition_accel_p95", in},
                                {"transition_accel_ratio", in / ra},
                                {"gap_skate_mean", gk},
                                {"gap_skate_ratio", gk / rs},
                                {"segment_skate_mean", ak}});
      if (!json)
        std::printf(
            "%-20s %6zu %10.2f %6.2f %9.1f %6.2f %10.3f %6.2f %10.3f %6.2f %14.2f %6.2f %13.3f\n",
            m.name.c_str(), accel.size(), a, a / ra, j, j / rj, k, k / rs, gk, gk / rs, in, in / ra,
            ak);
    }
    // --- idle ---
    out["idle"] = nlohmann::json::array();
    if (!json)
      std::printf("\n%-30s %6s %16s %16s %6s %16s %16s %6s %9s %6s\n", "idle (silence)", "trans",
                  "segment m/s", "transition m/s", "ratio", "segment body", "transition body",
                  "ratio", "segments", "clips");
    // The shipped settings for the network and SLERP, each also with idle segments picked
    // without regard to the pose (idle_pose_sigma 0, as before 2026-12-22).
    struct IdleRun {
      const Method* method;
      bool pose_match;
    };
    std::vector<IdleRun> idle_runs;
    for (const Method& m : methods)
      if (m.feet)
        for (bool match : {true, false}) idle_runs.push_back({&m, match});
    for (const auto& [method, pose_match] : idle_runs) {
      const Method& m = *method;
      const std::string name = m.name + (pose_match ? "" : ", any pose");
      synth::SynthOptions o;
      o.seed = 11;
      if (!pose_match) o.idle_pose_sigma = 0;
      synth::Synthesizer s(lib, segments, m.g, o);
      const int frames = static_cast<int>(minutes * 60 * 30);
      motion::Motion dance = motion::Motion::with_size(frames, J, 30.0f);
      for (int f = 0; f < frames; ++f) {
        if (f % 9 == 0) s.update(analysis::Descriptor{});
        synth::write_pose(s.next_frame(), dance, f);
      }
      const std::vector<float> world = synth::kinetic_speed(dance, synth::SpeedFrame::kWorld);
      const std::vector<float> body = synth::kinetic_speed(dance, synth::SpeedFrame::kBody);
      std::vector<char> in_transition(static_cast<std::size_t>(frames), 0),
          near(static_cast<std::size_t>(frames), 0);
      for (const synth::TransitionEvent& e : s.transitions()) {
        for (std::int64_t f = e.frame;
             f < e.frame + inbetween::TransitionGenerator::kGap && f < frames; ++f)
          in_transition[static_cast<std::size_t>(f)] = 1;
        for (std::int64_t f = std::max<std::int64_t>(0, e.frame - 15);
             f <
             std::min<std::int64_t>(frames, e.frame + inbetween::TransitionGenerator::kGap + 15);
             ++f)
          near[static_cast<std::size_t>(f)] = 1;
      }
      double seg_w = 0, seg_b = 0, tr_w = 0, tr_b = 0;
      int seg_n = 0, tr_n = 0;
      for (std::size_t f = 1; f < world.size(); ++f) {
        if (in_transition[f])
          tr_w += world[f], tr_b += body[f], ++tr_n;
        else if (!near[f])
          seg_w += world[f], seg_b += body[f], ++seg_n;
      }
      seg_w /= std::max(1, seg_n), seg_b /= std::max(1, seg_n), tr_w /= std::max(1, tr_n),
          tr_b /= std::max(1, tr_n);
      // Variety: the distinct idle segments and clips the run played.
      std::vector<int> played, clips;
      for (const synth::TransitionEvent& e : s.transitions()) {
        played.push_back(e.to_segment);
        clips.push_back(segments[static_cast<std::size_t>(e.to_segment)].clip);
      }
      for (auto* v : {&played, &clips}) {
        std::sort(v->begin(), v->end());
        v->erase(std::unique(v->begin(), v->end()), v->end());
      }
      out["idle"].push_back({{"method", name},
                             {"transitions", s.transitions().size()},
                             {"segment_speed", seg_w},
                             {"transition_speed", tr_w},
                             {"segment_body_speed", seg_b},
                             {"transition_body_speed", tr_b},
                             {"distinct_segments", played.size()},
                             {"distinct_clips", clips.size()}});
      if (!json)
        std::printf("%-30s %6zu %16.3f %16.3f %6.2f %16.3f %16.3f %6.2f %9zu %6zu\n", name.c_str(),
                    s.transitions().size(), seg_w, tr_w, tr_w / std::max(seg_w, 1e-9), seg_b, tr_b,
                    tr_b / std::max(seg_b, 1e-9), played.size(), clips.size());
    }
    if (json) cli.write_json(std::move(out));
  } catch (const Error& e) {
    std::cerr << "bench_seams: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
