#pragma once
// Real-time scheduling for the bench and its firmware processes, where the kernel grants
// it (docs/verdicts.md, "Reducing U"): a real-time policy (SCHED_FIFO or SCHED_RR at a
// priority, sched_setscheduler(2)), memory locked against paging (mlockall(2)), CPU
// affinity (sched_setaffinity(2)) and a 1 ns timer slack (prctl(PR_SET_TIMERSLACK), so
// that sleeps end on time for a SCHED_OTHER process too).
//
// Each part is asked for on its own; what the kernel refuses is named with errno and the
// likely cause (RLIMIT_RTPRIO and CAP_SYS_NICE for the policy, RLIMIT_MEMLOCK and
// CAP_IPC_LOCK for the memory), and the run goes on without it. A policy set on the
// calling thread holds for the threads it starts afterwards (the scenario workers) and
// for the processes it spawns (firmware), which inherit policy and affinity.

#include <sys/types.h>

#include <cstddef>

#include <string>
#include <string_view>
#include <vector>

namespace hil::bench {

enum class RtPolicy { other, fifo, rr };

struct RtRequest {
  RtPolicy policy = RtPolicy::other;  // other: leave the policy as it is
  int priority = 10;                  // 1..99, for fifo and rr
  bool lock_memory = false;           // mlockall(MCL_CURRENT | MCL_FUTURE)
  std::size_t prefault_stack_bytes = 512 * 1024;  // once locked: this much stack touched (0: none)
  std::vector<int> cpus;              // the bench's; empty: as the process was started
  std::vector<int> firmware_cpus;     // a firmware process's; empty: the bench's (inherited)

  bool any() const { return policy != RtPolicy::other || lock_memory || !cpus.empty() || !firmware_cpus.empty(); }
  /// A firmware process runs one priority above the bench: a bench that fell behind real
  /// time runs its events back to back and would otherwise keep the firmware (whose
  /// timing is judged) from its timers on a shared CPU.
  int firmware_priority() const { return priority < 99 ? priority + 1 : 99; }
  /// "SCHED_FIFO priority 10 (firmware 11), mlockall, CPUs 1, firmware CPUs 0, timer
  /// slack 1 ns".
  std::string describe() const;
};

/// What the bench asked for and what it was refused (each refusal one line: what, errno,
/// why). What it got is read back from the kernel with scheduling_of() (schedstat.hpp).
struct RtOutcome {
  std::string requested;             // RtRequest::describe()
  std::vector<std::string> refused;  // empty: everything asked for was granted
  bool memory_locked = false;
  std::size_t stack_prefaulted_bytes = 0;  // below the caller's frame, after the lock
};

/// Applies `request` to the calling thread (policy, affinity, timer slack) and to the
/// process (memory). Never throws for a refusal: it is returned.
RtOutcome apply_realtime(const RtRequest& request);

/// Gives process `pid` (a firmware just started) the request's policy at
/// firmware_priority() and its firmware CPUs; returns the refusals. Its memory is its own: mlockall is not inherited across exec.
std::vector<std::string> apply_realtime_to(pid_t pid, const RtRequest& request);

/// "fifo", "rr" or "other"; throws std::invalid_argument naming the choices.
RtPolicy parse_rt_policy(std::string_view text);
std::string rt_policy_name(RtPolicy policy);  // "SCHED_FIFO", ...
/// A CPU list as taskset and /sys write it: "0", "0,2", "1-3,5"; throws
/// std::invalid_argument on anything else or a CPU beyond CPU_SETSIZE.
std::vector<int> parse_cpu_list(std::string_view text);

}  // namespace hil::bench
