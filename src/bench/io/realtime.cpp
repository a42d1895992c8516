#include "bench/io/realtime.hpp"

#include <fcntl.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <stdexcept>
#include <string>
#include <system_error>

#include "bench/io/schedstat.hpp"
#include "can/unique_fd.hpp"

namespace hil::bench {

namespace {

constexpr TimeNs kMsNs = 1'000'000;

TimeNs clock_ns(clockid_t clock, const char* name) {
  timespec ts{};
  if (clock_gettime(clock, &ts) != 0) {
    throw std::system_error(errno, std::generic_category(), std::string("clock_gettime(") + name + ")");
  }
  return static_cast<TimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

class SystemClock final : public PacerClock {
 public:
  TimeNs monotonic_ns() override { return clock_ns(CLOCK_MONOTONIC, "CLOCK_MONOTONIC"); }
  TimeNs realtime_ns() override { return clock_ns(CLOCK_REALTIME, "CLOCK_REALTIME"); }
  void sleep_until(TimeNs at_ns) override {
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(at_ns / 1'000'000'000);
    ts.tv_nsec = static_cast<long>(at_ns % 1'000'000'000);
    for (;;) {
      const int rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
      if (rc == 0) return;
      if (rc != EINTR) throw std::system_error(rc, std::generic_category(), "clock_nanosleep(CLOCK_MONOTONIC)");
    }
  }
  TimeNs run_delay_ns() override {
    // Opened once per thread: the file is the calling thread's.
    thread_local const can::UniqueFd fd(::open("/proc/thread-self/schedstat", O_RDONLY | O_CLOEXEC));
    if (!fd.valid()) return 0;
    char buf[128];
    ssize_t n = 0;
    do n = ::pread(fd.get(), buf, sizeof buf - 1, 0); while (n < 0 && errno == EINTR);
    if (n <= 0) return 0;
    const auto st = parse_schedstat(std::string(buf, static_cast<std::size_t>(n)));
    return st ? static_cast<TimeNs>(st->wait_ns) : 0;
  }
  void relax() override {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#elif defined(__aarch64__)
    asm volatile("yield");
#endif
  }
};

}  // namespace

PacerClock& system_pacer_clock() {
  static SystemClock clock;
  return clock;
}

PacerWait parse_pacer_wait(std::string_view text) {
  if (text == "sleep") return PacerWait::sleep;
  if (text == "hybrid") return PacerWait::hybrid;
  throw std::invalid_argument("pacer wait '" + std::string(text) + "': expected sleep or hybrid");
}

std::string pacer_wait_name(PacerWait wait) { return wait == PacerWait::hybrid ? "hybrid" : "sleep"; }

MarginRule parse_margin_rule(std::string_view text) {
  if (text == "quantile") return MarginRule::quantile;
  if (text == "mean-deviation") return MarginRule::mean_deviation;
  throw std::invalid_argument("margin rule '" + std::string(text) + "': expected quantile or mean-deviation");
}

std::string margin_rule_name(MarginRule rule) { return rule == MarginRule::quantile ? "quantile" : "mean-deviation"; }

WakeMargin::WakeMargin(TimeNs initial_ns, TimeNs floor_ns, TimeNs ceiling_ns, MarginRule rule, double quantile,
                       int window)
    : floor_(floor_ns),
      ceiling_(std::max(floor_ns, ceiling_ns)),
      margin_(std::clamp(initial_ns, floor_, ceiling_)),
      rule_(rule),
      quantile_(quantile) {
  if (rule_ != MarginRule::quantile) return;
  if (!(quantile > 0.0 && quantile <= 1.0) || window < 1) {
    throw std::invalid_argument("pacer: the margin's quantile must be in (0, 1] and its window at least 1");
  }
  const TimeNs buckets = ceiling_ / kQuantileStepNs + 1;
  if (buckets > 65535) throw std::invalid_argument("pacer: the margin's ceiling is too large for its quantile");
  ring_.assign(static_cast<std::size_t>(window), 0);
  counts_.assign(static_cast<std::size_t>(buckets), 0);
}

void WakeMargin::covered(TimeNs wait_ns) {
  if (seen_ && 2 * wait_ns >= ceiling_) observe(0);
}

TimeNs WakeMargin::quantile_margin() const {
  // The lowest bucket edge with at most (1 - q) of the window above it: walking down
  // from the top, the first bucket at which more than that share has been passed.
  const auto beyond = static_cast<std::size_t>(std::floor((1.0 - quantile_) * static_cast<double>(filled_) + 1e-9));
  std::size_t above = 0;
  for (std::size_t b = counts_.size(); b-- > 0;) {
    above += counts_[b];
    if (above > beyond) return static_cast<TimeNs>(b) * kQuantileStepNs;
  }
  return 0;
}

void WakeMargin::observe(TimeNs late_ns) {
  const TimeNs late = std::clamp<TimeNs>(late_ns, 0, ceiling_);
  if (rule_ == MarginRule::quantile) {
    // Bucket b holds lateness in ((b - 1) * step, b * step]: its upper edge covers it.
    const auto bucket = static_cast<std::uint16_t>((late + kQuantileStepNs - 1) / kQuantileStepNs);
    if (filled_ == ring_.size()) {
      --counts_[ring_[next_]];
    } else {
      ++filled_;
    }
    ring_[next_] = bucket;
    ++counts_[bucket];
    next_ = (next_ + 1) % ring_.size();
    seen_ = true;
    margin_ = std::clamp(quantile_margin(), floor_, ceiling_);
    return;
  }
  const double x = static_cast<double>(late);
  if (!seen_) {
    mean_ = x;
    dev_ = x / 2;
    seen_ = true;
  } else {
    dev_ += (std::abs(x - mean_) - dev_) / 4;
    mean_ += (x - mean_) / 8;
  }
  margin_ = std::clamp(static_cast<TimeNs>(std::ceil(mean_ + 4 * dev_)), floor_, ceiling_);
}

RealtimePacer::RealtimePacer(Scheduler& scheduler, double pace, PacerOptions options, PacerClock& clock)
    : sched_(scheduler),
      pace_(pace),
      options_(options),
      clock_(clock),
      margin_(options.margin_ns, options.adaptive ? options.min_margin_ns : options.margin_ns,
              options.adaptive ? options.max_margin_ns : options.margin_ns, options.margin_rule,
              options.margin_quantile, options.margin_window) {
  if (!(pace > 0.0) || !std::isfinite(pace)) {
    throw std::invalid_argument("pace: scheduler time per wall time must be a positive number");
  }
  if (options.margin_ns < 0 || options.min_margin_ns < 0 || options.max_margin_ns < options.min_margin_ns ||
      options.spin_idle_guard_ns < 0) {
    throw std::invalid_argument(
        "pacer: the hybrid wait's margins and guard must be >= 0, the margin's ceiling at least its floor");
  }
  if (options_.wait == PacerWait::hybrid) stats_.margin_ns = margin_.margin_ns();
}

// Deadlines round up and the wall clock rounds down, so no event runs early at any pace.
TimeNs RealtimePacer::to_wall(TimeNs scheduler_ns) const {
  if (pace_ == 1.0) return scheduler_ns;
  return static_cast<TimeNs>(std::ceil(static_cast<long double>(scheduler_ns) / pace_));
}

TimeNs RealtimePacer::to_scheduler(TimeNs wall_ns) const {
  if (pace_ == 1.0) return wall_ns;
  return static_cast<TimeNs>(std::floor(static_cast<long double>(wall_ns) * pace_));
}

void RealtimePacer::start() {
  origin_ns_ = clock_.monotonic_ns() - to_wall(sched_.now());
  started_ = true;
}

TimeNs RealtimePacer::wall_now() const { return to_scheduler(clock_.monotonic_ns() - origin_ns_); }

TimeNs RealtimePacer::scheduler_time_of_realtime(TimeNs realtime_ns) const {
  // The offset between the clocks from the tightest of three bracketed readings, so a
  // preemption between two readings does not move it.
  TimeNs realtime_minus_mono = 0, window = -1;
  for (int i = 0; i < 3; ++i) {
    const TimeNs rt0 = clock_.realtime_ns();
    const TimeNs mono = clock_.monotonic_ns();
    const TimeNs rt1 = clock_.realtime_ns();
    if (window < 0 || rt1 - rt0 < window) {
      window = rt1 - rt0;
      realtime_minus_mono = rt0 + (rt1 - rt0) / 2 - mono;
    }
  }
  return to_scheduler(realtime_ns - realtime_minus_mono - origin_ns_);
}

TimeNs RealtimePacer::timed_sleep(TimeNs at_ns) {
  const TimeNs waited_before = clock_.run_delay_ns();
  clock_.sleep_until(at_ns);
  const TimeNs now = clock_.monotonic_ns();
  // The timer's share: the lateness less what this thread then waited on a run queue.
  const TimeNs wake = std::max<TimeNs>(0, now - at_ns - (clock_.run_delay_ns() - waited_before));
  stats_.wake_max_ns = std::max(stats_.wake_max_ns, wake);
  stats_.wake_window_max_ns = std::max(stats_.wake_window_max_ns, wake);
  return now;
}

bool RealtimePacer::sleep_towards(TimeNs stop_ns, TimeNs deadline_ns) {
  if (options_.wait == PacerWait::sleep) {
    timed_sleep(stop_ns);
    return false;
  }
  // Hybrid: sleep to the margin before the deadline when it falls before the stop; the
  // caller spins the rest.
  const TimeNs wake_at = deadline_ns - margin_.margin_ns();
  if (wake_at > stop_ns) {
    timed_sleep(stop_ns);
    return false;
  }
  // The idle handler may have taken the time up to the margin: then nothing to sleep, and
  // no wake-up to measure.
  if (wake_at <= clock_.monotonic_ns()) return false;
  const TimeNs now = timed_sleep(wake_at);
  if (options_.adaptive) margin_.observe(now - wake_at);
  stats_.margin_ns = margin_.margin_ns();
  if (now >= deadline_ns) ++stats_.overslept;
  return true;
}

TimeNs RealtimePacer::spin_idle_guard() const { return std::max(options_.spin_idle_guard_ns, 2 * idle_cost_ns_); }

void RealtimePacer::spin_until(TimeNs now, TimeNs deadline_ns, TimeNs t_ns, const Idle& idle) {
  const TimeNs spin_from = now;
  const bool serve = idle && options_.serve_while_spinning;
  while (now < deadline_ns) {
    if (serve && deadline_ns - now > spin_idle_guard()) {
      // Input is stamped at the wall clock: bring now() up to it first.
      const TimeNs wall = to_scheduler(now - origin_ns_);
      if (wall > sched_.now()) sched_.run_until(wall);
      last_idle_ns_ = now;
      idle(0);
      ++stats_.spin_idle_calls;
      const TimeNs after = clock_.monotonic_ns();
      // The longest recent call: one long call (a preemption) is forgotten by 1/8 a call.
      idle_cost_ns_ = std::max(after - now, idle_cost_ns_ - idle_cost_ns_ / 8);
      now = after;
      if (sched_.next_event_time() < t_ns) break;  // the input scheduled an earlier event
      continue;
    }
    clock_.relax();
    now = clock_.monotonic_ns();
  }
  stats_.spin_ns += now - spin_from;
  ++stats_.spins;
}

void RealtimePacer::wait_until(TimeNs t_ns, const Idle& idle) {
  const TimeNs deadline = due_at(t_ns);  // CLOCK_MONOTONIC
  bool slept_to_margin = false;
  for (;;) {
    const TimeNs mono = clock_.monotonic_ns();
    const TimeNs wall = to_scheduler(mono - origin_ns_);
    if (wall >= t_ns) {
      // Behind the wall clock, events run back to back; outside input is still served
      // every millisecond, or a socket's receive queue would overflow while we catch up.
      if (idle && mono - last_idle_ns_ >= kMsNs) {
        last_idle_ns_ = mono;
        idle(0);
      }
      return;
    }
    // Nothing is due before t_ns: bring now() up to the wall clock for outside input.
    if (wall > sched_.now()) sched_.run_until(wall);
    const TimeNs remaining = deadline - mono;
    if (options_.wait == PacerWait::hybrid && remaining <= margin_.margin_ns()) {
      // Within the margin: spin the rest. A wait the margin covered whole (no sleep)
      // tells the adaptive margin that it may be too wide.
      if (!slept_to_margin && options_.adaptive) {
        margin_.covered(remaining);
        stats_.margin_ns = margin_.margin_ns();
      }
      spin_until(mono, deadline, t_ns, idle);
      return;
    }
    // The idle handler blocks (poll) only while more than a millisecond is left: a
    // poll's timeout is coarse (whole ms, timer slack), the last millisecond is slept to
    // the deadline with clock_nanosleep.
    const int timeout_ms = static_cast<int>(std::clamp<TimeNs>(remaining / kMsNs - 1, 0, 100));
    if (idle) {
      last_idle_ns_ = mono;
      idle(timeout_ms);
      // Input handled at the wall clock may have scheduled an event before t_ns: it runs
      // now, not after a sleep.
      if (sched_.next_event_time() < t_ns) return;
    }
    if (timeout_ms == 0 || !idle) {
      // Sleep to the deadline (the hybrid wait: to its margin), or at most 1 ms so the
      // idle handler is served again.
      slept_to_margin = sleep_towards(std::min(deadline, clock_.monotonic_ns() + kMsNs), deadline);
    }
  }
}

std::uint64_t RealtimePacer::run_until(TimeNs end_ns, const Idle& idle) {
  if (!started_) start();
  std::uint64_t n = 0;
  for (;;) {
    const TimeNs next = sched_.next_event_time();
    if (next > end_ns) break;
    wait_until(next, idle);
    if (sched_.next_event_time() < next) continue;  // idle input scheduled an earlier one
    const TimeNs late = std::max<TimeNs>(0, clock_.monotonic_ns() - due_at(next));
    sched_.step();
    ++n;
    ++stats_.events;
    sum_ns_ += static_cast<long double>(late);
    stats_.mean_ns = static_cast<double>(sum_ns_ / static_cast<long double>(stats_.events));
    if (late > stats_.max_ns) {
      stats_.max_ns = late;
      stats_.max_at_ns = next;
    }
    stats_.window_max_ns = std::max(stats_.window_max_ns, late);
    if (late > kMsNs) ++stats_.late_1ms;
    if (observer_) observer_(late);
  }
  wait_until(end_ns, idle);
  if (sched_.next_event_time() <= end_ns) return n + run_until(end_ns, idle);
  sched_.run_until(end_ns);
  return n;
}

}  // namespace hil::bench
