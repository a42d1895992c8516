#include "bench/io/rt_scheduling.hpp"

#include <gtest/gtest.h>

#include <alloca.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <functional>
#include <stdexcept>
#include <string>

#include "bench/io/firmware_process.hpp"
#include "bench/io/schedstat.hpp"

namespace hil::bench {
namespace {

TEST(RtScheduling, ParsesCpuListsAsTasksetWritesThem) {
  EXPECT_EQ(parse_cpu_list("0"), (std::vector<int>{0}));
  EXPECT_EQ(parse_cpu_list("0,2-3"), (std::vector<int>{0, 2, 3}));
  EXPECT_EQ(parse_cpu_list("1-1,5"), (std::vector<int>{1, 5}));
  for (const char* bad : {"", "a", "3-1", "1,", ",1", "1-", "-1", "0x1"}) {
    EXPECT_THROW(parse_cpu_list(bad), std::invalid_argument) << bad;
  }
  try {
    parse_cpu_list("2,99999");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "CPU list '2,99999': CPU 99999 beyond 1023");
  }
}

TEST(RtScheduling, ParsesPoliciesAndDescribesARequest) {
  EXPECT_EQ(parse_rt_policy("fifo"), RtPolicy::fifo);
  EXPECT_EQ(parse_rt_policy("rr"), RtPolicy::rr);
  EXPECT_EQ(parse_rt_policy("other"), RtPolicy::other);
  EXPECT_THROW(parse_rt_policy("FIFO"), std::invalid_argument);
  RtRequest r;
  r.policy = RtPolicy::rr;
  r.priority = 20;
  r.lock_memory = true;
  r.cpus = {1};
  r.firmware_cpus = {0, 1};
  EXPECT_EQ(r.describe(), "SCHED_RR priority 20 (firmware 21), mlockall, CPUs 1, firmware CPUs 0,1, timer slack 1 ns");
  r.priority = 99;
  EXPECT_EQ(r.firmware_priority(), 99);
  EXPECT_EQ(RtRequest{}.describe(), "timer slack 1 ns");
}

// Runs `body` in a child process (scheduling changes stay there) and returns what it
// wrote, one line per result.
std::string in_child(const std::function<std::string()>& body) {
  int fds[2];
  if (::pipe(fds) != 0) throw std::runtime_error(std::strerror(errno));
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(std::strerror(errno));
  if (pid == 0) {
    ::close(fds[0]);
    const std::string out = body();
    const bool written = ::write(fds[1], out.data(), out.size()) == static_cast<ssize_t>(out.size());
    ::_exit(written ? 0 : 1);
  }
  ::close(fds[1]);
  std::string out;
  char buf[512];
  ssize_t n = 0;
  while ((n = ::read(fds[0], buf, sizeof buf)) > 0 || (n < 0 && errno == EINTR)) {
    if (n > 0) out.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  return out;
}

RtRequest fifo_on_cpu0() {
  RtRequest r;
  r.policy = RtPolicy::fifo;
  r.priority = 10;
  r.cpus = {0};
  return r;
}

// Where the kernel grants it (root, or RLIMIT_RTPRIO >= 10): the policy and the CPU are
// obtained, nothing is reported refused, and the kernel shows them.
TEST(RtScheduling, ObtainsFifoAndAffinityWhereGranted) {
  rlimit r{};
  ASSERT_EQ(::getrlimit(RLIMIT_RTPRIO, &r), 0);
  if (::geteuid() != 0 && r.rlim_cur != RLIM_INFINITY && r.rlim_cur < 10) {
    GTEST_SKIP() << "not permitted here (not root, RLIMIT_RTPRIO " << r.rlim_cur << "): the refusal test covers this";
  }
  const std::string out = in_child([] {
    const RtOutcome o = apply_realtime(fifo_on_cpu0());
    std::string s = std::to_string(o.refused.size()) + "\n" + scheduling_of(0) + "\n";
    for (const auto& x : o.refused) s += x + "\n";
    return s;
  });
  EXPECT_EQ(out.substr(0, 2), "0\n") << out;
  EXPECT_NE(out.find("\nSCHED_FIFO priority 10, CPUs 0 (1)"), std::string::npos) << out;
}

// Refusal forced as an unprivileged process with RLIMIT_RTPRIO 0 and RLIMIT_MEMLOCK
// 64 KiB: the run goes on under SCHED_OTHER, each refusal names errno and the cause.
TEST(RtScheduling, ReportsARefusalWithItsCauseAndGoesOn) {
  const std::string out = in_child([] {
    rlimit zero{0, 0}, small{64 * 1024, 64 * 1024};
    if (::setrlimit(RLIMIT_RTPRIO, &zero) != 0 || ::setrlimit(RLIMIT_MEMLOCK, &small) != 0) return std::string("setrlimit failed\n");
    if (::geteuid() == 0 && (::setgid(65534) != 0 || ::setuid(65534) != 0)) return std::string("setuid failed\n");
    RtRequest req;
    req.policy = RtPolicy::fifo;
    req.priority = 10;
    req.lock_memory = true;
    const RtOutcome o = apply_realtime(req);
    std::string s = scheduling_of(0) + "\n";
    for (const auto& x : o.refused) s += x + "\n";
    return s;
  });
  EXPECT_EQ(out.substr(0, 11), "SCHED_OTHER") << out;
  EXPECT_NE(out.find("\nSCHED_FIFO priority 10: sched_setscheduler: Operation not permitted (RLIMIT_RTPRIO is 0, "
                     "priority 10 needs at least 10, and the process lacks CAP_SYS_NICE)\n"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("\nmlockall: "), std::string::npos) << out;
#if !defined(__SANITIZE_ADDRESS__)
  EXPECT_NE(out.find("\nmlockall: not attempted: RLIMIT_MEMLOCK is 64 KiB and the process lacks CAP_IPC_LOCK"),
            std::string::npos)
      << out;
#endif
}

/// Uses `bytes` of stack below the caller's frame; returns the page faults that took.
[[gnu::noinline]] long faults_to_use_stack(std::size_t bytes) {
  rusage before{}, after{};
  if (::getrusage(RUSAGE_SELF, &before) != 0) return -1;
  auto* p = static_cast<volatile unsigned char*>(alloca(bytes));
  for (std::size_t i = 0; i < bytes; i += 4096) p[i] = 1;
  if (::getrusage(RUSAGE_SELF, &after) != 0) return -1;
  return after.ru_minflt - before.ru_minflt;
}

// With the memory locked, the stack is prefaulted: 2 MiB of it used afterwards takes no
// page fault (PASS); without the prefault the same use faults in its pages (FAIL), as
// mlockall(MCL_CURRENT) locks only the stack there is so far.
TEST(RtScheduling, PrefaultsTheStackOnceMemoryIsLocked) {
  const auto faults_after = [](std::size_t prefault) {
    return in_child([prefault] {
      RtRequest req;
      req.lock_memory = true;
      req.prefault_stack_bytes = prefault;
      const RtOutcome o = apply_realtime(req);
      if (!o.memory_locked) return std::string("not locked: ") + (o.refused.empty() ? "" : o.refused.front());
      return std::to_string(o.stack_prefaulted_bytes) + " " + std::to_string(faults_to_use_stack(2 << 20));
    });
  };
  const std::string with = faults_after(4 << 20);
  if (with.rfind("not locked", 0) == 0) GTEST_SKIP() << with;
  EXPECT_EQ(with, std::to_string(4 << 20) + " 0");
  const std::string without = faults_after(0);
  ASSERT_EQ(without.rfind("0 ", 0), 0U) << without;
  EXPECT_GT(std::stol(without.substr(2)), 0) << without;
}

// A firmware process gets the policy, one priority above the bench, and its own CPUs; a
// process that is gone is a refusal naming it, not an exception.
TEST(RtScheduling, GivesAFirmwareProcessItsPolicyAndCpus) {
  RtRequest req = fifo_on_cpu0();
  req.cpus.clear();
  req.firmware_cpus = {0};
  FirmwareProcess p({"sleep", "5"});
  rlimit r{};
  ASSERT_EQ(::getrlimit(RLIMIT_RTPRIO, &r), 0);
  const bool granted = ::geteuid() == 0 || r.rlim_cur == RLIM_INFINITY || r.rlim_cur >= 10;
  const std::vector<std::string> refused = apply_realtime_to(p.pid(), req);
  if (granted) {
    EXPECT_TRUE(refused.empty()) << refused.front();
    // One above the bench's 10, so a bench behind real time cannot keep it waiting.
    EXPECT_EQ(scheduling_of(p.pid()).rfind("SCHED_FIFO priority 11, CPUs 0 (1)", 0), 0U) << scheduling_of(p.pid());
  } else {
    ASSERT_FALSE(refused.empty());
  }
  p.stop();
  const std::vector<std::string> gone = apply_realtime_to(p.pid(), req);
  ASSERT_EQ(gone.size(), 2U);
  EXPECT_EQ(gone[0], "firmware (pid " + std::to_string(p.pid()) +
                         "): SCHED_FIFO priority 11: sched_setscheduler: No such process");
}

}  // namespace
}  // namespace hil::bench
