// The reader of /proc/PID/schedstat (io/schedstat.hpp).
#include "bench/io/schedstat.hpp"

#include <unistd.h>

#include <cstdint>

#include <gtest/gtest.h>

namespace hil::bench {
namespace {

TEST(SchedStat, ParsesTheKernelsThreeNumbers) {
  const auto s = parse_schedstat("123456 7890 42\n");
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->cpu_ns, 123456U);
  EXPECT_EQ(s->wait_ns, 7890U);
  EXPECT_EQ(s->slices, 42U);
}

TEST(SchedStat, RefusesAnythingElse) {
  EXPECT_FALSE(parse_schedstat("").has_value());
  EXPECT_FALSE(parse_schedstat("1 2\n").has_value());
  EXPECT_FALSE(parse_schedstat("1 2 x\n").has_value());
  EXPECT_FALSE(parse_schedstat("1 2 3 4\n").has_value());
  EXPECT_FALSE(parse_schedstat("-1 2 3\n").has_value());
}

TEST(SchedStat, ReadsThisProcessAndNotAGoneOne) {
  // The kernel folds a task's run time into its schedstat when the task leaves the CPU, so
  // a process younger than one scheduler tick may still read 0: work a little, then sleep.
  volatile std::uint64_t sink = 0;
  for (std::uint64_t i = 0; i < 2'000'000; ++i) sink = sink + i;
  ::usleep(2000);
  const auto self = read_schedstat(::getpid());
  if (!self) GTEST_SKIP() << "kernel without schedstat";
  EXPECT_GT(self->cpu_ns, 0U);
  EXPECT_FALSE(read_schedstat(0x3fffffff).has_value());  // above pid_max: no such process
  EXPECT_NE(scheduling_of(0).find("CPUs"), std::string::npos);
}

}  // namespace
}  // namespace hil::bench
