#pragma once
// Shared timing of the benchmark programs: CPU and wall clocks, and the summary every
// benchmark prints (median of at least 5 runs, with min and max beside it; never the best
// as the figure). The shell side of the same rule is benchmarks/common/timed_runs.py.

#include <time.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <string>
#include <system_error>
#include <vector>

namespace hil::bench {

/// The least number of timed runs a benchmark figure is the median of.
inline constexpr int kMinRuns = 5;

/// CPU time of the calling thread in seconds (the figure "on one core", independent of
/// what else the machine runs).
inline double thread_cpu_s() {
  timespec ts{};
  if (::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts) != 0)
    throw std::system_error(errno, std::generic_category(), "clock_gettime(CLOCK_THREAD_CPUTIME_ID)");
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

/// CPU time of the whole process (every thread) in seconds.
inline double process_cpu_s() {
  timespec ts{};
  if (::clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts) != 0)
    throw std::system_error(errno, std::generic_category(), "clock_gettime(CLOCK_PROCESS_CPUTIME_ID)");
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

/// Monotonic wall clock in seconds.
inline double wall_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// Median, min and max of a set of runs. The median of an even count is the lower middle
/// value (a measured run, not an interpolation).
struct Stats {
  double median = 0, min = 0, max = 0;
  int runs = 0;
};

inline Stats stats_of(std::vector<double> values) {
  Stats s;
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  s.runs = static_cast<int>(values.size());
  s.median = values[(values.size() - 1) / 2];
  s.min = values.front();
  s.max = values.back();
  return s;
}

/// Rates (count / seconds) of each run: the median of the rates is count / the median time.
inline Stats rates_of(const std::vector<double>& seconds, double count) {
  std::vector<double> r;
  r.reserve(seconds.size());
  for (double s : seconds) r.push_back(s > 0 ? count / s : 0.0);
  return stats_of(std::move(r));
}

/// "median X (min A, max B, N runs)" with printf format `fmt` for each value ("%.3f").
inline std::string describe(const Stats& s, const char* fmt = "%.3f") {
  char v[3][64];
  std::snprintf(v[0], sizeof v[0], fmt, s.median);
  std::snprintf(v[1], sizeof v[1], fmt, s.min);
  std::snprintf(v[2], sizeof v[2], fmt, s.max);
  return std::string("median ") + v[0] + " (min " + v[1] + ", max " + v[2] + ", " + std::to_string(s.runs) + " runs)";
}

}  // namespace hil::bench
