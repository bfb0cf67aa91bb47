// A small pool that shares the blocks of one pass among the calling thread and a few
// helpers, built for a machine where other processes take the cores.
//
// Why not an OpenMP loop: the swarm's tracker passes end in a barrier 16 times per
// iteration, and OpenMP's barrier waits for every thread to arrive, also for one that
// the operating system has not run since the last pass. Beside two busy processes a
// 2-thread run took 30x the time of a 1-thread one. Here the caller never waits for a
// thread to arrive, only for the blocks a thread has claimed: a helper that is not
// running claims nothing, and the caller does the whole pass itself. Helpers sleep on a
// condition variable after a short spin, so waiting costs no CPU that others could use.
//
// What is left is a helper taken off its core in the middle of a block; the pool
// measures every pass and, when helpers cost more than they give, runs passes on the
// caller alone for a while before trying them again. Which thread runs a block never changes what the block computes.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <cstdint>
#include <exception>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define AGPLAN_CPU_RELAX() _mm_pause()
#else
#define AGPLAN_CPU_RELAX() std::this_thread::yield()
#endif

namespace agplan::detail {

class WorkPool {
 public:
  // `threads` counts the caller: 1 makes a pool that runs everything on the caller.
  // AGPLAN_POOL=shared shares every pass (tests and benchmarks: the same results either way).
  explicit WorkPool(int threads) {
    const char* mode = std::getenv("AGPLAN_POOL");
    always_share_ = mode && std::string(mode) == "shared";
    for (int t = 1; t < threads; ++t) helpers_.emplace_back([this, t] { helper_loop(t); });
  }
  ~WorkPool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
      epoch_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    for (auto& h : helpers_) h.join();
  }
  WorkPool(const WorkPool&) = delete;
  WorkPool& operator=(const WorkPool&) = delete;

  int threads() const { return int(helpers_.size()) + 1; }
  // Passes that ran on the caller alone because the helpers were judged not to pay.
  long solo_passes() const { return solo_passes_; }
  long passes() const { return passes_; }

  // Runs body(index, worker) for every index in [0, count); worker 0 is the caller.
  // Returns once every index has run. The first exception a body throws is rethrown.
  template <class Body>
  void run(long count, Body&& body) {
    if (count <= 0) return;
    ++passes_;
    if (helpers_.empty() || count == 1 || std::uint64_t(count) >= kClosed) {
      for (long i = 0; i < count; ++i) body(i, 0);
      return;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const auto seconds = [&] {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    };
    if (!use_helpers()) {
      ++solo_passes_;
      for (long i = 0; i < count; ++i) body(i, 0);
      return;
    }
    Task task{&invoke<std::remove_reference_t<Body>>,
              const_cast<void*>(static_cast<const void*>(std::addressof(body))), count};
    done_.store(0, std::memory_order_relaxed);
    failure_ = nullptr;
    // The epoch and the next index live in one word, so that a helper still holding the
    // previous pass can never claim an index of this one. The word is closed to the old
    // epoch before the task changes: a helper that reads the new task with the old epoch
    // (it may, it is late) then finds nothing to claim (the fence pairs with work()'s).
    const std::uint64_t epoch = epoch_.load(std::memory_order_relaxed) + 1;
    claim_.store((epoch << 32) | kClosed, std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_release);
    task_.store(task);
    claim_.store(epoch << 32, std::memory_order_release);
    epoch_.store(epoch, std::memory_order_release);
    // Either this load sees a helper that went to sleep, or that helper's check of the
    // epoch (after its increment, seq_cst) sees this pass: no wake-up is lost.
    std::atomic_thread_fence(std::memory_order_seq_cst);
    if (sleepers_.load(std::memory_order_relaxed) > 0) {
      { std::lock_guard<std::mutex> lock(mutex_); }
      wake_.notify_all();
    }
    const long mine = work(epoch, task, 0);
    const double working_s = seconds();
    // Wait for the indices others claimed: spin briefly, then give the core away.
    for (int spin = 0; done_.load(std::memory_order_acquire) < count - mine; ++spin) {
      if (spin < 2000) AGPLAN_CPU_RELAX(); else std::this_thread::yield();
    }
    judge(working_s, mine, count, seconds() - working_s);
    if (failure_) std::rethrow_exception(failure_);
  }

 private:
  static constexpr std::uint64_t kClosed = 0xffffffffu;  // no index left to claim
  using Call = void (*)(void*, long, int);
  struct Task {
    Call call = nullptr;
    void* body = nullptr;
    long count = 0;
  };
  // A helper may read the task while the caller writes the next one (it then fails to
  // claim, see work()); atomics make that read well defined.
  struct TaskSlot {
    std::atomic<Call> call{nullptr};
    std::atomic<void*> body{nullptr};
    std::atomic<long> count{0};
    void store(const Task& t) {
      call.store(t.call, std::memory_order_relaxed);
      body.store(t.body, std::memory_order_relaxed);
      count.store(t.count, std::memory_order_relaxed);
    }
    Task load() const {
      return {call.load(std::memory_order_relaxed), body.load(std::memory_order_relaxed),
              count.load(std::memory_order_relaxed)};
    }
  };
  template <class B>
  static void invoke(void* b, long i, int worker) { (*static_cast<B*>(b))(i, worker); }

  // Claims and runs indices of `epoch` until none is left; returns how many it ran.
  long work(std::uint64_t epoch, const Task& task, int worker) {
    long ran = 0;
    std::atomic_thread_fence(std::memory_order_acquire);  // the task was read before
    std::uint64_t v = claim_.load(std::memory_order_relaxed);
    for (;;) {
      // The word keeps the epoch's low 32 bits (it wraps after 2^32 passes of one pool).
      if ((v >> 32) != (epoch & 0xffffffffu) || long(v & 0xffffffffu) >= task.count) break;
      if (!claim_.compare_exchange_weak(v, v + 1, std::memory_order_acq_rel)) continue;
      const long i = long(v & 0xffffffffu);
      try {
        task.call(task.body, i, worker);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex_);
        if (!failure_) failure_ = std::current_exception();
      }
      ++ran;
      if (worker != 0) done_.fetch_add(1, std::memory_order_release);
      v = claim_.load(std::memory_order_relaxed);
    }
    return ran;
  }

  void helper_loop(int worker) {
    std::uint64_t seen = 0;
    for (;;) {
      std::uint64_t e = epoch_.load(std::memory_order_acquire);
      // Between two passes the caller works alone for some microseconds (regrouping,
      // the swarm's bookkeeping): a short spin catches the next pass without a sleep.
      for (int spin = 0; e == seen && spin < 4000; ++spin) {
        AGPLAN_CPU_RELAX();
        e = epoch_.load(std::memory_order_acquire);
      }
      if (e == seen) {
        std::unique_lock<std::mutex> lock(mutex_);
        sleepers_.fetch_add(1, std::memory_order_seq_cst);
        wake_.wait(lock, [&] { return epoch_.load(std::memory_order_acquire) != seen || stop_; });
        sleepers_.fetch_sub(1, std::memory_order_acq_rel);
        e = epoch_.load(std::memory_order_acquire);
      }
      if (stop_) return;
      seen = e;
      const Task task = task_.load();
      work(e, task, worker);
    }
  }

  // Whether the helpers pay is judged within each shared pass, so that passes of
  // different sizes and costs compare fairly: the blocks the helpers ran, at the caller's
  // own wall time per block, against the time the caller then waited for them. A running
  // average below zero sends the pool solo (it starts in the helpers' favour, so that one
  // slow first pass, helpers not yet started, does not); solo, kTrial consecutive passes
  // are shared again now and then (the first pays the helpers' wake-up), at intervals that
  // double each time the try confirms the choice, from 16 passes up to 1024.
  static constexpr int kTrial = 3;
  bool use_helpers() {
    if (!solo_ || always_share_) return true;
    if (trial_left_ > 0) return true;
    if (++since_probe_ < probe_every_) return false;
    since_probe_ = 0;
    trial_left_ = kTrial;
    trial_sum_ = 0.0;
    return true;
  }
  void judge(double working_s, long mine, long count, double waiting_s) {
    const double total = working_s + waiting_s;
    if (total <= 0) return;
    const double per_block = mine > 0 ? working_s / double(mine) : total / double(count);
    const double gain = (double(count - mine) * per_block - waiting_s) / total;
    if (solo_) {
      // A try: its passes' mean gain decides, and restarts the average.
      trial_sum_ += gain;
      if (--trial_left_ > 0) return;
      gain_ = trial_sum_ / kTrial;
      solo_ = gain_ <= 0;
      probe_every_ = solo_ ? std::min(probe_every_ * 2, 1024) : 16;
      return;
    }
    gain_ = 0.8 * gain_ + 0.2 * gain;
    solo_ = gain_ < 0;
  }

  std::vector<std::thread> helpers_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::atomic<std::uint64_t> epoch_{0};
  std::atomic<std::uint64_t> claim_{0};
  std::atomic<long> done_{0};
  std::atomic<int> sleepers_{0};
  TaskSlot task_;
  std::exception_ptr failure_;
  std::atomic<bool> stop_{false};
  // The caller's judgement of the helpers (only the caller touches these).
  double gain_ = 0.2, trial_sum_ = 0.0;
  bool solo_ = false, always_share_ = false;
  int since_probe_ = 0, probe_every_ = 16, trial_left_ = 0;
  long passes_ = 0, solo_passes_ = 0;
};

}  // namespace agplan::detail
