#include "bench/io/rt_scheduling.hpp"

#include <linux/capability.h>
#include <sched.h>
#include <alloca.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>

#if defined(__SANITIZE_ADDRESS__)
#define AGV_RT_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define AGV_RT_UNDER_ASAN 1
#endif
#endif

namespace hil::bench {

namespace {

/// Whether this process holds capability `cap` in its effective set.
bool has_capability(int cap) {
  __user_cap_header_struct header{_LINUX_CAPABILITY_VERSION_3, 0};
  __user_cap_data_struct data[_LINUX_CAPABILITY_U32S_3]{};
  if (::syscall(SYS_capget, &header, data) != 0) return false;  // then none is assumed
  return (data[cap / 32].effective & (1U << (cap % 32))) != 0;
}

std::string limit_text(int resource, const char* unit, rlim_t divisor) {
  rlimit r{};
  if (::getrlimit(resource, &r) != 0) return fmt::format("unknown ({})", std::strerror(errno));
  if (r.rlim_cur == RLIM_INFINITY) return "unlimited";
  return fmt::format("{}{}", r.rlim_cur / divisor, unit);
}

std::string cpu_list_text(const std::vector<int>& cpus) {
  std::string s;
  for (const int c : cpus) s += fmt::format("{}{}", s.empty() ? "" : ",", c);
  return s;
}

/// Why the kernel refused a real-time policy with `err`.
std::string policy_refusal(int err, int priority) {
  std::string why = std::strerror(err);
  if (err == EPERM) {
    rlimit r{};
    const bool limit_ok = ::getrlimit(RLIMIT_RTPRIO, &r) == 0 &&
                          (r.rlim_cur == RLIM_INFINITY || r.rlim_cur >= static_cast<rlim_t>(priority));
    if (!has_capability(CAP_SYS_NICE) && !limit_ok) {
      why += fmt::format(" (RLIMIT_RTPRIO is {}, priority {} needs at least {}, and the process lacks CAP_SYS_NICE)",
                         limit_text(RLIMIT_RTPRIO, "", 1), priority, priority);
    } else {
      why += " (permitted by capability or limit, so the control group grants no real-time budget: "
             "cpu.rt_runtime_us)";
    }
  }
  return why;
}

std::string set_policy(pid_t pid, RtPolicy policy_kind, int priority) {
  sched_param p{};
  p.sched_priority = priority;
  const int policy = policy_kind == RtPolicy::fifo ? SCHED_FIFO : SCHED_RR;
  if (::sched_setscheduler(pid, policy, &p) == 0) return {};
  const int err = errno;
  return fmt::format("{} priority {}: sched_setscheduler: {}", rt_policy_name(policy_kind), priority,
                     policy_refusal(err, priority));
}

std::string set_cpus(pid_t pid, const std::vector<int>& cpus) {
  cpu_set_t set;
  CPU_ZERO(&set);
  for (const int c : cpus) CPU_SET(c, &set);
  if (::sched_setaffinity(pid, sizeof set, &set) == 0) return {};
  const int err = errno;
  std::string why = std::strerror(err);
  if (err == EINVAL) why += fmt::format(" (none of them is online and allowed; this machine has {} CPUs)", ::sysconf(_SC_NPROCESSORS_ONLN));
  return fmt::format("CPUs {}: sched_setaffinity: {}", cpu_list_text(cpus), why);
}

std::string lock_memory() {
#ifdef AGV_RT_UNDER_ASAN
  return "mlockall: not under AddressSanitizer (its shadow memory is terabytes of address space)";
#else
  rlimit r{};
  if (!has_capability(CAP_IPC_LOCK) && ::getrlimit(RLIMIT_MEMLOCK, &r) == 0 && r.rlim_cur != RLIM_INFINITY) {
    // MCL_FUTURE under a finite limit would make later allocations fail, not this call.
    return fmt::format("mlockall: not attempted: RLIMIT_MEMLOCK is {} and the process lacks CAP_IPC_LOCK, so "
                       "allocations beyond it would fail",
                       limit_text(RLIMIT_MEMLOCK, " KiB", 1024));
  }
  if (::mlockall(MCL_CURRENT | MCL_FUTURE) == 0) return {};
  return fmt::format("mlockall: {}", std::strerror(errno));
#endif
}

/// Touches `bytes` of stack below the caller's frame, a page at a time: with the memory
/// locked (MCL_CURRENT | MCL_FUTURE) the pages stay, so no later call that deep faults.
[[gnu::noinline]] void prefault_stack(std::size_t bytes) {
  auto* p = static_cast<volatile unsigned char*>(alloca(bytes));
  const auto page = static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
  for (std::size_t i = 0; i < bytes; i += page) p[i] = 0;
  p[bytes - 1] = 0;
}

}  // namespace

std::string rt_policy_name(RtPolicy policy) {
  switch (policy) {
    case RtPolicy::fifo: return "SCHED_FIFO";
    case RtPolicy::rr: return "SCHED_RR";
    case RtPolicy::other: return "SCHED_OTHER";
  }
  return "SCHED_OTHER";
}

RtPolicy parse_rt_policy(std::string_view text) {
  if (text == "fifo") return RtPolicy::fifo;
  if (text == "rr") return RtPolicy::rr;
  if (text == "other") return RtPolicy::other;
  throw std::invalid_argument(fmt::format("scheduling policy '{}': expected fifo, rr or other", text));
}

std::vector<int> parse_cpu_list(std::string_view text) {
  std::vector<int> cpus;
  const auto bad = [&] {
    return std::invalid_argument(fmt::format("CPU list '{}': expected CPU numbers and ranges, e.g. 0,2-3", text));
  };
  const auto number = [&](std::string_view s) {
    int v = -1;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || end != s.data() + s.size() || s.empty()) throw bad();
    if (v < 0 || v >= CPU_SETSIZE) throw std::invalid_argument(fmt::format("CPU list '{}': CPU {} beyond {}", text, v, CPU_SETSIZE - 1));
    return v;
  };
  if (text.empty()) throw bad();
  std::size_t at = 0;
  while (at <= text.size()) {
    const std::size_t comma = std::min(text.find(',', at), text.size());
    const std::string_view part = text.substr(at, comma - at);
    const std::size_t dash = part.find('-');
    const int lo = number(part.substr(0, dash));
    const int hi = dash == std::string_view::npos ? lo : number(part.substr(dash + 1));
    if (hi < lo) throw bad();
    for (int c = lo; c <= hi; ++c) cpus.push_back(c);
    at = comma + 1;
  }
  return cpus;
}

std::string RtRequest::describe() const {
  std::vector<std::string> parts;
  if (policy != RtPolicy::other) {
    parts.push_back(fmt::format("{} priority {} (firmware {})", rt_policy_name(policy), priority, firmware_priority()));
  }
  if (lock_memory) parts.push_back("mlockall");
  if (!cpus.empty()) parts.push_back("CPUs " + cpu_list_text(cpus));
  if (!firmware_cpus.empty()) parts.push_back("firmware CPUs " + cpu_list_text(firmware_cpus));
  parts.push_back("timer slack 1 ns");
  std::string s;
  for (const auto& p : parts) s += (s.empty() ? "" : ", ") + p;
  return s;
}

RtOutcome apply_realtime(const RtRequest& request) {
  RtOutcome o;
  o.requested = request.describe();
  if (request.policy != RtPolicy::other) {
    if (std::string r = set_policy(0, request.policy, request.priority); !r.empty()) o.refused.push_back(std::move(r));
  }
  if (!request.cpus.empty()) {
    if (std::string r = set_cpus(0, request.cpus); !r.empty()) o.refused.push_back(std::move(r));
  }
  if (request.lock_memory) {
    std::string r = lock_memory();
    o.memory_locked = r.empty();
    if (!r.empty()) o.refused.push_back(std::move(r));
    if (o.memory_locked && request.prefault_stack_bytes > 0) {
      prefault_stack(request.prefault_stack_bytes);
      o.stack_prefaulted_bytes = request.prefault_stack_bytes;
    }
  }
  if (::prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL) != 0) {
    o.refused.push_back(fmt::format("timer slack 1 ns: prctl(PR_SET_TIMERSLACK): {}", std::strerror(errno)));
  }
  return o;
}

std::vector<std::string> apply_realtime_to(pid_t pid, const RtRequest& request) {
  std::vector<std::string> refused;
  if (request.policy != RtPolicy::other) {
    if (std::string r = set_policy(pid, request.policy, request.firmware_priority()); !r.empty()) {
      refused.push_back(fmt::format("firmware (pid {}): {}", pid, r));
    }
  }
  if (!request.firmware_cpus.empty()) {
    if (std::string r = set_cpus(pid, request.firmware_cpus); !r.empty()) {
      refused.push_back(fmt::format("firmware (pid {}): {}", pid, r));
    }
  }
  return refused;
}

}  // namespace hil::bench
