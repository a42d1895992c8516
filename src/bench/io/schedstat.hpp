#pragma once
// How long the kernel kept a process waiting: /proc/PID/schedstat (Documentation/
// scheduler/sched-stats.rst) holds three numbers, time on CPU (ns), time waiting on a run
// queue (ns) and the count of timeslices run. The bench reads it for a firmware process
// every 100 ms slice of a real-time run: the growth of the run-queue wait in a slice
// bounds how late any of the process's timers fired in it (docs/verdicts.md). Read by
// hand: three integers, no library needed.

#include <sys/types.h>

#include <cstdint>
#include <optional>
#include <string>

namespace hil::bench {

struct SchedStat {
  std::uint64_t cpu_ns = 0;
  std::uint64_t wait_ns = 0;
  std::uint64_t slices = 0;
};

/// Parses the text of a schedstat file; nullopt when it does not hold three integers.
std::optional<SchedStat> parse_schedstat(const std::string& text);

/// Reads /proc/PID/schedstat; nullopt when the process is gone or the kernel has no
/// schedstat (CONFIG_SCHED_INFO off). Other errors throw std::system_error with errno.
std::optional<SchedStat> read_schedstat(pid_t pid);

}  // namespace hil::bench

namespace hil::bench {

/// What the kernel gives `pid` (0: the calling thread): its scheduling policy and priority
/// or nice value, the CPUs it may run on, and whether the process's memory is locked
/// (VmLck of /proc/PID/status); e.g. "SCHED_OTHER nice 0, CPUs 0,1 (2), memory not
/// locked". Throws std::system_error with errno.
std::string scheduling_of(pid_t pid);

}  // namespace hil::bench
