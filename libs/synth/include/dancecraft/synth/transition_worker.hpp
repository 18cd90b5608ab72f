#pragma once
// One long-lived thread that computes the synthesizer's transitions in the order they are
// asked for. Starting a thread for each one (std::async) cost the frame that planned it far
// more (docs/CHANGES.md, 2026-12-22); handing a job to a waiting thread costs a lock and a
// wake-up.
#include <condition_variable>
#include <functional>
#include <future>
#include <mutex>
#include <thread>
#include <vector>

#include "dancecraft/motion/motion.hpp"

namespace dancecraft::synth {

class TransitionWorker {
 public:
  TransitionWorker();
  // Finishes the jobs already queued (their futures may still be waited on), then joins.
  ~TransitionWorker();
  TransitionWorker(const TransitionWorker&) = delete;
  TransitionWorker& operator=(const TransitionWorker&) = delete;

  // Queues `job`; its result, or the exception it threw, comes through the future. Unlike
  // std::async's, the future does not block when it is dropped unread. What it allocates on
  // the caller's thread: `job` held by the std::function (unless it is small), and the
  // packaged_task's state; the queue has room for a few jobs from the start.
  std::future<motion::Motion> submit(std::function<motion::Motion()> job);

 private:
  void loop();

  std::mutex mutex_;
  std::condition_variable wake_;
  // The jobs queued, oldest first: a handful at most (a synthesizer has one computing and
  // one dropped at a time), so a vector with room for them, not a deque that allocates a
  // node now and then.
  std::vector<std::packaged_task<motion::Motion()>> jobs_;
  bool stopping_ = false;
  std::thread thread_;  // last: it starts once the rest is built
};

}  // namespace dancecraft::synth
