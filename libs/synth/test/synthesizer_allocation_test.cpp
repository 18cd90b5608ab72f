// Synthesizer::next_frame() allocates nothing once warm: not while a segment plays, not at a
// switch, not through a transition's frames, nor when a late worker's transition is rejoined
// (live). A frame that plans a transition allocates in one call only, the hand-off of its job
// to the worker (TransitionWorker::submit: the std::function holding the job, the
// packaged_task's state); the job's own frames are computed on the worker's thread.
//
// This file replaces the global operator new and delete for the whole synth_test binary. They
// only count while the calling thread asks (a thread_local flag, set around one next_frame()
// call), so the other tests, GoogleTest itself and the worker's thread are not counted.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <memory>
#include <new>
#include <thread>
#include <vector>

#include "dancecraft/synth/synthesizer.hpp"
#include "dancecraft/synth/transition_worker.hpp"
#include "synth_test_clips.hpp"
#include "synth_test_world.hpp"

namespace {

thread_local bool t_counting = false;
thread_local long t_allocations = 0;

void* allocate(std::size_t n) {
  if (t_counting) ++t_allocations;
  if (void* p = std::malloc(std::max<std::size_t>(n, 1))) return p;
  throw std::bad_alloc();
}

void* allocate(std::size_t n, std::align_val_t alignment) {
  if (t_counting) ++t_allocations;
  const auto a = static_cast<std::size_t>(alignment);
  // aligned_alloc wants a size that is a multiple of the alignment.
  if (void* p = std::aligned_alloc(a, (std::max<std::size_t>(n, 1) + a - 1) / a * a)) return p;
  throw std::bad_alloc();
}

}  // namespace

void* operator new(std::size_t n) { return allocate(n); }
void* operator new[](std::size_t n) { return allocate(n); }
void* operator new(std::size_t n, std::align_val_t a) { return allocate(n, a); }
void* operator new[](std::size_t n, std::align_val_t a) { return allocate(n, a); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return allocate(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return allocate(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  try {
    return allocate(n, a);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  try {
    return allocate(n, a);
  } catch (...) {
    return nullptr;
  }
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }

namespace dancecraft::synth {
namespace {

using motion::ClipKind;

// Allocations on this thread while `f` runs.
template <typename F>
long allocations_in(F&& f) {
  t_allocations = 0;
  t_counting = true;
  f();
  t_counting = false;
  return t_allocations;
}

// What handing one job (too big for std::function's own buffer, as a transition's is) to a
// worker allocates on the caller's thread: the one call a planning frame may allocate in.
long hand_off_allocations() {
  TransitionWorker worker;
  struct Job {
    std::array<char, 256> inputs{};
    motion::Motion operator()() const { return {}; }
  };
  std::future<motion::Motion> done;
  const long n = allocations_in([&] { done = worker.submit(Job{}); });
  done.wait();
  return n;
}

using test::World;

analysis::Descriptor music(float bpm, double time_s) {
  analysis::Descriptor d;
  d.time_s = time_s;
  d.type = analysis::MusicType::kFast;
  d.type_probability = {0, 0, 1};
  d.tempo_bpm = bpm;
  d.energy = 0.5f;
  d.next_beat_s = time_s + 0.1;
  return d;
}

analysis::Descriptor silence(double time_s) {
  analysis::Descriptor d;
  d.time_s = time_s;
  d.reason = analysis::NoneReason::kSilence;
  return d;
}

// One next_frame(), counted, with what it did.
struct Frame {
  long allocations = 0;
  bool planned = false;   // it planned a transition (segment end, or a transition's end)
  bool switched = false;  // a transition's first frame
  Activity activity = Activity::kIdle;
};

Frame counted_frame(Synthesizer& s) {
  const int plans = s.plans_made();
  const std::size_t events = s.transitions().size();
  Frame f;
  f.allocations = allocations_in([&s] { (void)s.next_frame(); });
  f.planned = s.plans_made() != plans;
  f.switched = s.transitions().size() != events;
  f.activity = s.activity();
  return f;
}

// Frames that plan allocate the hand-off's allocations and nothing more; all others none.
void expect_no_allocation(const std::vector<Frame>& frames, long hand_off) {
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const Frame& f = frames[i];
    EXPECT_EQ(f.allocations, f.planned ? hand_off : 0)
        << "frame " << i << " (" << to_string(f.activity) << (f.planned ? ", planned" : "")
        << (f.switched ? ", switched" : "") << ")";
  }
}

TEST(SynthesizerAllocations, CountsOnlyWhereAsked) {
  // The counter sees an allocation of this thread when asked to, and not otherwise.
  EXPECT_EQ(allocations_in([] { auto p = std::make_unique<int>(1); }), 1);
  EXPECT_EQ(allocations_in([] {}), 0);
  // Another thread's allocations are its own: starting one costs the same whether it
  // allocates or not.
  long other = -1;
  const long idle_thread = allocations_in([] { std::thread([] {}).join(); });
  const long busy_thread = allocations_in([&other] {
    std::thread([&other] {
      other = allocations_in([] { auto p = std::make_unique<int>(1); });
    }).join();
  });
  EXPECT_EQ(busy_thread, idle_thread);
  EXPECT_EQ(other, 1);
  EXPECT_GT(hand_off_allocations(), 0);
}

// Offline (the worker waited for at the switch): idle, music, segment ends, a silence and the
// music back, counted frame by frame after a warm-up.
TEST(SynthesizerAllocations, NextFrameAllocatesNothingWhilePlayingAndThroughTransitions) {
  World w;
  SynthOptions o;
  o.presence.enabled = false;
  o.jump_probability = 0.0f;  // segments play to their ends: next_frame() plans those
  Synthesizer s(w.lib, w.segments, w.slerp, o);
  const long hand_off = hand_off_allocations();
  int hop = 0;
  const auto hops = [&](double seconds, bool with_music, std::vector<Frame>* frames) {
    for (int h = 0; h < static_cast<int>(seconds / 0.3); ++h, ++hop) {
      const double t = 0.3 * (hop + 1);
      s.update(with_music ? music(120, t) : silence(t));  // (a hop: not counted)
      for (int f = 0; f < 9; ++f) {
        if (frames)
          frames->push_back(counted_frame(s));
        else
          (void)s.next_frame();
      }
    }
  };
  // Warm-up: every path once (the first plan makes the plan record the others reuse).
  hops(3.0, false, nullptr);
  hops(20.0, true, nullptr);
  hops(4.0, false, nullptr);
  hops(4.0, true, nullptr);
  std::vector<Frame> frames;
  hops(20.0, true, &frames);
  hops(4.0, false, &frames);
  hops(6.0, true, &frames);
  ASSERT_GE(frames.size(), 850u);
  expect_no_allocation(frames, hand_off);
  // What was counted: a dance, idle, transitions (their first frames too), and plans made
  // inside next_frame().
  const auto count = [&](auto pred) { return std::count_if(frames.begin(), frames.end(), pred); };
  EXPECT_GT(count([](const Frame& f) { return f.activity == Activity::kDance; }), 100);
  EXPECT_GT(count([](const Frame& f) { return f.activity == Activity::kIdle; }), 30);
  EXPECT_GT(count([](const Frame& f) { return f.activity == Activity::kTransition; }), 60);
  EXPECT_GE(count([](const Frame& f) { return f.switched; }), 3);
  EXPECT_GE(count([](const Frame& f) { return f.planned; }), 1);
}

// Live, a late worker: the segment plays on past the switch, then the transition is rejoined
// where the dance has got (rejoin_late), all without allocating.
TEST(SynthesizerAllocations, ALateWorkerIsRejoinedWithoutAllocating) {
  World w;
  SynthOptions o;
  o.presence.enabled = false;
  o.wait_for_worker = false;
  o.jump_probability = 0.0f;
  o.worker = std::make_shared<TransitionWorker>();
  Synthesizer s(w.lib, w.segments, w.slerp, o);
  const long hand_off = hand_off_allocations();
  // Every job done: the worker's queue is empty.
  const auto drain = [&o] { o.worker->submit([] { return motion::Motion{}; }).wait(); };
  double t = 0;
  const auto hop = [&](const analysis::Descriptor& d) {
    s.update(d);
    for (int f = 0; f < 9; ++f) (void)s.next_frame();
  };
  for (int h = 0; h < 5; ++h) hop(silence(t += 0.3));
  for (int h = 0; h < 40; ++h) {
    hop(music(120, t += 0.3));
    drain();
  }
  for (int i = 0; i < 3000 && (s.activity() != Activity::kDance || s.transition_planned()); ++i) {
    drain();
    (void)s.next_frame();
  }
  ASSERT_EQ(s.activity(), Activity::kDance);
  ASSERT_FALSE(s.transition_planned());
  drain();
  // The worker is busy with another job until released (and the synthesizer, which waits for
  // its own jobs when it goes, goes first).
  std::atomic<bool> released{false};
  auto gate = o.worker->submit([&released] {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (!released && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return motion::Motion{};
  });
  struct Release {
    std::atomic<bool>& released;
    ~Release() { released = true; }
  } release{released};
  const int late_before = s.late_switches();
  s.update(silence(t += 0.3));  // silence: a transition to idle, planned at once (not counted)
  ASSERT_TRUE(s.transition_planned());
  std::vector<Frame> frames;
  for (int f = 0; f < 15; ++f) frames.push_back(counted_frame(s));  // 12 frames past the switch
  EXPECT_EQ(s.activity(), Activity::kDance);
  released = true;
  gate.wait();
  for (int i = 0; i < 5000 && s.activity() != Activity::kTransition; ++i) {
    frames.push_back(counted_frame(s));
    if (s.activity() != Activity::kTransition)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_EQ(s.activity(), Activity::kTransition);
  EXPECT_EQ(s.late_switches(), late_before + 1);
  EXPECT_TRUE(frames.back().switched);
  for (int f = 0; f < 40; ++f) frames.push_back(counted_frame(s));  // the transition, then idle
  expect_no_allocation(frames, hand_off);
}

}  // namespace
}  // namespace dancecraft::synth
