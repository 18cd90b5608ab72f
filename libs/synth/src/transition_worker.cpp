#include "dancecraft/synth/transition_worker.hpp"

#include <utility>

#ifdef __linux__
#include <pthread.h>
#include <sched.h>
#endif

namespace dancecraft::synth {

TransitionWorker::TransitionWorker() {
  jobs_.reserve(16);
  thread_ = std::thread([this] { loop(); });
}

TransitionWorker::~TransitionWorker() {
  {
    const std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_one();
  thread_.join();
}

std::future<motion::Motion> TransitionWorker::submit(std::function<motion::Motion()> job) {
  std::packaged_task<motion::Motion()> task(std::move(job));
  std::future<motion::Motion> result = task.get_future();
  {
    const std::lock_guard lock(mutex_);
    jobs_.push_back(std::move(task));
  }
  wake_.notify_one();
  return result;
}

void TransitionWorker::loop() {
#ifdef __linux__
  // A batch thread does not preempt the thread that woke it: the frame clock's thread, which
  // hands a job over and has the rest of its frame to finish (bench_synth_cost: without this,
  // planning frames of up to 0.5 ms, the worker's job running inside them).
  const sched_param batch{.sched_priority = 0};
  pthread_setschedparam(pthread_self(), SCHED_BATCH, &batch);
#endif
  for (;;) {
    std::packaged_task<motion::Motion()> task;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [this] { return stopping_ || !jobs_.empty(); });
      if (jobs_.empty()) return;  // stopping, and nothing left to finish
      task = std::move(jobs_.front());
      jobs_.erase(jobs_.begin());
    }
    task();  // an exception is stored in the task's future
  }
}

}  // namespace dancecraft::synth
