// The timing criteria's uncertainty and verdict with a host's delays injected
// (criteria/uncertainty.hpp, docs/verdicts.md): for jitter_max and cycle_time one case
// that must PASS, one that must FAIL and one where the host's delay makes it INCONCLUSIVE
// rather than FAIL.
#include "bench/campaign/criteria/uncertainty.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "analyzer/verdict.hpp"

namespace hil::bench {
namespace {

using hil::Verdict;
namespace u = criteria::uncertainty;

HostTiming idle_host() {
  HostTiming h;
  h.slices = 150;
  h.delay_rms_ms = 0.05;
  h.delay_max_ms = 0.4;
  return h;
}

// The busy host of the issue: firmware kept off the CPU up to 30 ms in a slice.
HostTiming busy_host() {
  HostTiming h;
  h.slices = 150;
  h.delay_rms_ms = 12.0;
  h.delay_max_ms = 30.0;
  return h;
}

TEST(Uncertainty, JitterPassesOnAnIdleHost) {
  EXPECT_EQ(hil::decide_at_most(5.12, u::jitter_ms(idle_host()), 8.0), Verdict::pass);
}

TEST(Uncertainty, JitterFailsWhenTheHostCannotExplainIt) {
  EXPECT_EQ(hil::decide_at_most(12.0, u::jitter_ms(idle_host()), 8.0), Verdict::fail);
}

TEST(Uncertainty, JitterIsInconclusiveWhenTheHostsDelayCouldExplainIt) {
  // 10.81 ms measured against 8 ms: a FAIL without U; the host's delays give U = 9.8 ms.
  const double U = u::jitter_ms(busy_host());
  EXPECT_NEAR(U, 2.0 * 12.0 / std::sqrt(6.0), 1e-9);
  EXPECT_EQ(hil::decide_at_most(10.81, U, 8.0), Verdict::inconclusive);
  EXPECT_EQ(hil::decide_at_most(10.81, 0.0, 8.0), Verdict::fail);
}

TEST(Uncertainty, CycleTimePassesAndFailsWhateverTheHost) {
  // 600 periods of 25 ms: 30 ms of delay moves the mean by 0.2 %.
  EXPECT_NEAR(u::cycle_pct(busy_host(), 600, 25.0), 0.2, 1e-9);
  EXPECT_EQ(hil::decide_at_most(1.0, u::cycle_pct(busy_host(), 600, 25.0), 5.0), Verdict::pass);
  EXPECT_EQ(hil::decide_at_most(24.6, u::cycle_pct(busy_host(), 600, 25.0), 5.0), Verdict::fail);
}

TEST(Uncertainty, CycleTimeIsInconclusiveWhenAFewPeriodsMeetALongDelay) {
  // 10 periods of 25 ms and a 30 ms delay: U = 12 %; a +6 % mean cannot be judged.
  EXPECT_EQ(hil::decide_at_most(6.0, u::cycle_pct(busy_host(), 10, 25.0), 5.0), Verdict::inconclusive);
}

TEST(Uncertainty, NotMeasuredMeansNoUncertainty) {
  EXPECT_EQ(u::jitter_ms(HostTiming{}), 0.0);
  EXPECT_EQ(u::cycle_pct(HostTiming{}, 600, 25.0), 0.0);
}

// A slice's host delay D_j: the firmware's run-queue wait plus the larger of the bench's
// lateness and the socket-arrival-to-stamp delay of the frames it read (bridge,
// SO_TIMESTAMPNS). A stamp delay the lateness does not show still widens U: the same
// jitter that passes with frames read on time is inconclusive when they waited.
HostTiming host_of_slices(const std::vector<double>& d_ms) {
  HostTiming h;
  h.slices = static_cast<int>(d_ms.size());
  double sq = 0;
  for (const double d : d_ms) {
    sq += d * d;
    h.delay_max_ms = std::max(h.delay_max_ms, d);
  }
  h.delay_rms_ms = std::sqrt(sq / h.slices);
  return h;
}

TEST(Uncertainty, SliceDelayTakesTheLargerOfLatenessAndArrivalToStampDelay) {
  EXPECT_DOUBLE_EQ(u::slice_delay_ms(2.0, 0.5, 0.1), 2.5);
  EXPECT_DOUBLE_EQ(u::slice_delay_ms(2.0, 0.5, 7.0), 9.0);
  EXPECT_DOUBLE_EQ(u::slice_delay_ms(0.0, 0.0, 0.0), 0.0);
  const std::vector<double> read_on_time(150, u::slice_delay_ms(0.05, 0.05, 0.02));
  const std::vector<double> waited_in_socket(150, u::slice_delay_ms(0.05, 0.05, 6.0));
  EXPECT_EQ(hil::decide_at_most(7.0, u::jitter_ms(host_of_slices(read_on_time)), 8.0), Verdict::pass);
  EXPECT_EQ(hil::decide_at_most(7.0, u::jitter_ms(host_of_slices(waited_in_socket)), 8.0), Verdict::inconclusive);
  EXPECT_EQ(hil::decide_at_most(9.0, u::jitter_ms(host_of_slices(read_on_time)), 8.0), Verdict::fail);
}

}  // namespace
}  // namespace hil::bench
