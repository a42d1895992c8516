#include "bench/io/schedstat.hpp"

#include <fcntl.h>
#include <sched.h>
#include <sys/resource.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdlib>
#include <system_error>

#include <fmt/format.h>

#include "can/unique_fd.hpp"

namespace hil::bench {

std::optional<SchedStat> parse_schedstat(const std::string& text) {
  std::array<std::uint64_t, 3> v{};
  const char* p = text.c_str();
  for (auto& x : v) {
    while (*p == ' ') ++p;
    if (*p < '0' || *p > '9') return std::nullopt;
    char* end = nullptr;
    errno = 0;
    x = std::strtoull(p, &end, 10);
    if (errno != 0 || end == p) return std::nullopt;
    p = end;
  }
  while (*p == ' ' || *p == '\n') ++p;
  if (*p != '\0') return std::nullopt;
  return SchedStat{v[0], v[1], v[2]};
}

std::optional<SchedStat> read_schedstat(pid_t pid) {
  const std::string path = fmt::format("/proc/{}/schedstat", pid);
  can::UniqueFd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (!fd.valid()) {
    if (errno == ENOENT || errno == ESRCH) return std::nullopt;
    throw std::system_error(errno, std::generic_category(), fmt::format("{}: open", path));
  }
  std::array<char, 128> buf{};
  ssize_t n = 0;
  do {
    n = ::read(fd.get(), buf.data(), buf.size() - 1);
  } while (n < 0 && errno == EINTR);
  if (n < 0) {
    if (errno == ESRCH) return std::nullopt;
    throw std::system_error(errno, std::generic_category(), fmt::format("{}: read", path));
  }
  return parse_schedstat(std::string(buf.data(), static_cast<std::size_t>(n)));
}

std::string scheduling_of(pid_t pid) {
  const int policy = ::sched_getscheduler(pid);
  if (policy < 0) throw std::system_error(errno, std::generic_category(), fmt::format("sched_getscheduler({})", pid));
  std::string o;
  switch (policy & ~SCHED_RESET_ON_FORK) {
    case SCHED_FIFO: o = "SCHED_FIFO"; break;
    case SCHED_RR: o = "SCHED_RR"; break;
    case SCHED_BATCH: o = "SCHED_BATCH"; break;
    case SCHED_IDLE: o = "SCHED_IDLE"; break;
    default: o = "SCHED_OTHER"; break;
  }
  if (policy == SCHED_FIFO || policy == SCHED_RR) {
    sched_param p{};
    if (::sched_getparam(pid, &p) != 0) throw std::system_error(errno, std::generic_category(), fmt::format("sched_getparam({})", pid));
    o += fmt::format(" priority {}", p.sched_priority);
  } else {
    errno = 0;
    const int nice = ::getpriority(PRIO_PROCESS, static_cast<id_t>(pid));
    if (nice == -1 && errno != 0) throw std::system_error(errno, std::generic_category(), fmt::format("getpriority({})", pid));
    o += fmt::format(" nice {}", nice);
  }
  cpu_set_t set;
  CPU_ZERO(&set);
  if (::sched_getaffinity(pid, sizeof set, &set) != 0) {
    throw std::system_error(errno, std::generic_category(), fmt::format("sched_getaffinity({})", pid));
  }
  std::string cpus;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (CPU_ISSET(c, &set)) cpus += fmt::format("{}{}", cpus.empty() ? "" : ",", c);
  }
  o += fmt::format(", CPUs {} ({})", cpus, CPU_COUNT(&set));
  // Locked memory (mlockall): VmLck of /proc/PID/status, when the kernel shows it.
  const std::string status_path = pid == 0 ? std::string("/proc/self/status") : fmt::format("/proc/{}/status", pid);
  can::UniqueFd fd(::open(status_path.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.valid()) {
    std::string text;
    char buf[4096];
    ssize_t n = 0;
    while ((n = ::read(fd.get(), buf, sizeof buf)) > 0 || (n < 0 && errno == EINTR)) {
      if (n > 0) text.append(buf, static_cast<std::size_t>(n));
    }
    if (const auto at = text.find("\nVmLck:"); at != std::string::npos) {
      const unsigned long long kib = std::strtoull(text.c_str() + at + 8, nullptr, 10);
      o += kib > 0 ? fmt::format(", memory locked ({} KiB)", kib) : std::string(", memory not locked");
    }
  }
  return o;
}

}  // namespace hil::bench
