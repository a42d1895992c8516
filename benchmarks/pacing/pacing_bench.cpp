// benchmarks/pacing: how late the real-time pacer (bench/io/realtime.hpp) runs events at
// 1 kHz, the rate of the bench's plant steps and encoder frames in a real-time run. The
// idle handler waits in poll(2) as the bridge's does. Each mode runs N times for S/N
// seconds; per run the p50, p99 and max lateness; printed as the median of the runs with
// their min and max, and the CPU the process used (of one core, its own CPU clock) and the
// share of it the hybrid wait's spins took. Modes: the plain sleep and the hybrid wait
// (sleep to an adapted margin, then spin), first under SCHED_OTHER (timer slack 1 ns, as
// the bench sets it), then under SCHED_FIFO priority 10 with mlockall where the kernel
// grants it (else the refusal). The last line is "pacing: P99 us": the median p99 of
// certify's default, SCHED_FIFO with the hybrid wait (of SCHED_OTHER's hybrid wait when
// FIFO was refused).
#include <poll.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <string>
#include <system_error>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "bench/io/realtime.hpp"
#include "bench/io/rt_scheduling.hpp"
#include "bench/io/schedstat.hpp"
#include "common/bench_stats.hpp"

namespace {

using hil::bench::TimeNs;

struct RunFigures {
  double p50_us = 0, p99_us = 0, max_us = 0;
  double cpu_pct = 0;   // process CPU time over wall time, % of one core
  double spin_pct = 0;  // wall time the hybrid wait spent spinning, % (preempted spins included)
  double margin_us = 0; // the hybrid wait's margin at the end
};



double percentile_us(std::vector<TimeNs>& v, double q) {
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return static_cast<double>(v[k]) / 1e3;
}

RunFigures one_run(double seconds, hil::bench::PacerWait wait) {
  hil::bench::Scheduler sched;
  hil::bench::PacerOptions options;
  options.wait = wait;
  hil::bench::RealtimePacer pacer(sched, 1.0, options);
  std::vector<TimeNs> late;
  const auto events = static_cast<std::size_t>(seconds * 1000.0);
  late.reserve(events + 1);
  pacer.observe([&](TimeNs l) { late.push_back(l); });
  std::function<void(TimeNs)> tick = [&](TimeNs at) { sched.schedule_at(at + 1'000'000, [&, at] { tick(at + 1'000'000); }); };
  sched.schedule_at(1'000'000, [&] { tick(1'000'000); });
  const auto idle = [](int timeout_ms) {
    if (::poll(nullptr, 0, timeout_ms) < 0 && errno != EINTR) throw std::system_error(errno, std::generic_category(), "poll");
  };
  const double cpu0 = hil::bench::process_cpu_s(), wall0 = hil::bench::wall_s();
  pacer.start();
  pacer.run_until(static_cast<TimeNs>(events) * 1'000'000, idle);
  const double wall = hil::bench::wall_s() - wall0;
  RunFigures f;
  f.cpu_pct = 100.0 * (hil::bench::process_cpu_s() - cpu0) / wall;
  f.spin_pct = 100.0 * static_cast<double>(pacer.stats().spin_ns) / 1e9 / wall;
  f.margin_us = static_cast<double>(pacer.stats().margin_ns) / 1e3;
  f.max_us = static_cast<double>(*std::max_element(late.begin(), late.end())) / 1e3;
  f.p99_us = percentile_us(late, 0.99);
  f.p50_us = percentile_us(late, 0.50);
  return f;
}

// Runs a mode; prints its figures; returns the median p99.
double mode(const std::string& name, hil::bench::PacerWait wait, int runs, double seconds) {
  std::vector<double> p50, p99, mx, cpu, spin;
  for (int i = 0; i < runs; ++i) {
    const RunFigures f = one_run(seconds / runs, wait);
    p50.push_back(f.p50_us);
    p99.push_back(f.p99_us);
    mx.push_back(f.max_us);
    cpu.push_back(f.cpu_pct);
    spin.push_back(f.spin_pct);
    fmt::print("  {} run {}: p50 {:.1f} us, p99 {:.1f} us, max {:.1f} us, CPU {:.1f} % (spin {:.1f} %){}\n", name, i + 1,
               f.p50_us, f.p99_us, f.max_us, f.cpu_pct, f.spin_pct,
               wait == hil::bench::PacerWait::hybrid ? fmt::format(", margin at the end {:.0f} us", f.margin_us) : "");
  }
  using hil::bench::stats_of;
  const hil::bench::Stats a = stats_of(p50), b = stats_of(p99), c = stats_of(mx), d = stats_of(cpu), e = stats_of(spin);
  fmt::print("{}: lateness p50 {:.1f} us [{:.1f}..{:.1f}], p99 {:.1f} us [{:.1f}..{:.1f}], max {:.1f} us [{:.1f}..{:.1f}]; "
             "CPU {:.1f} % of a core [{:.1f}..{:.1f}], spinning {:.1f} % of the time "
             "(median [min..max] of {} runs of {:.0f} s at 1 kHz; {})\n",
             name, a.median, a.min, a.max, b.median, b.min, b.max, c.median, c.min, c.max, d.median, d.min, d.max,
             e.median, runs, seconds / runs, hil::bench::scheduling_of(0));
  std::fflush(stdout);
  return b.median;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"pacing: the real-time pacer's lateness at 1 kHz, without and with SCHED_FIFO"};
  double seconds = 60;
  int runs = 5;
  app.add_option("--seconds", seconds, "Seconds per mode, split over the runs")->capture_default_str()->check(CLI::Range(1.0, 3600.0));
  app.add_option("--runs", runs, "Runs per mode (the figure is their median)")->capture_default_str()->check(CLI::Range(hil::bench::kMinRuns, 100));
  CLI11_PARSE(app, argc, argv);
  using namespace hil::bench;
  fmt::print("pacing: {} s per mode at 1 kHz on a machine that may be shared (figures vary with its load)\n", seconds);
  RtRequest other;  // timer slack only
  for (const auto& r : apply_realtime(other).refused) fmt::print("  refused: {}\n", r);
  mode("SCHED_OTHER sleep", PacerWait::sleep, runs, seconds);
  const double p99_other = mode("SCHED_OTHER hybrid", PacerWait::hybrid, runs, seconds);
  RtRequest fifo;
  fifo.policy = RtPolicy::fifo;
  fifo.priority = 10;
  fifo.lock_memory = true;
  const RtOutcome got = apply_realtime(fifo);
  bool fifo_ok = true;
  for (const auto& r : got.refused) {
    fmt::print("  refused: {}\n", r);
    if (r.rfind("SCHED_FIFO", 0) == 0) fifo_ok = false;
  }
  if (!fifo_ok) {
    fmt::print("SCHED_FIFO: not measured (refused, above); the figure is SCHED_OTHER's with the hybrid wait\n");
    fmt::print("pacing: {:.1f} us\n", p99_other);
    return 0;
  }
  mode("SCHED_FIFO sleep", PacerWait::sleep, runs, seconds);
  const double p99_fifo = mode("SCHED_FIFO hybrid", PacerWait::hybrid, runs, seconds);
  fmt::print("the figure: p99 of SCHED_FIFO with the hybrid wait (certify's default)\n");
  fmt::print("pacing: {:.1f} us\n", p99_fifo);
  return 0;
}
