// The timing criteria's uncertainty and verdict with a host's delays injected
// (criteria/uncertainty.hpp, docs/verdicts.md): for jitter_max and cycle_time one case
// that must PASS, one that must FAIL and one where the host's delay makes it INCONCLUSIVE
// rather than FAIL.
#include "bench/campaign/criteria/uncertainty.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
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
  // 10.81 ms measured against 8 ms: a FAIL without U; the host's delays give U = 17 ms.
  const double U = u::jitter_ms(busy_host());
  EXPECT_NEAR(U, std::sqrt(2.0) * 12.0, 1e-9);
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

TEST(Uncertainty, JitterBoundHoldsForBurstyDelays) {
  // One slice in ten kept the firmware 100 ms, the rest none: frames alternate late and on
  // time, so the host alone adds a period std-dev of up to sqrt(2 E[d^2]) = sqrt(2) D_rms.
  HostTiming bursty;
  bursty.slices = 100;
  bursty.delay_max_ms = 100.0;
  bursty.delay_rms_ms = std::sqrt(0.1 * 100.0 * 100.0);
  const double host_share = std::sqrt(2.0 * 0.1 * 100.0 * 100.0);
  EXPECT_GE(u::jitter_ms(bursty), host_share - 1e-9);
  // A firmware with no jitter of its own, measured with the host's share, is not failed.
  EXPECT_NE(hil::decide_at_most(host_share, u::jitter_ms(bursty), 8.0), Verdict::fail);
}

TEST(Uncertainty, NotMeasuredMeansNoUncertainty) {
  EXPECT_EQ(u::jitter_ms(HostTiming{}), 0.0);
  EXPECT_EQ(u::cycle_pct(HostTiming{}, 600, 25.0), 0.0);
  EXPECT_EQ(u::gap_ms(HostTiming{}), 0.0);
  EXPECT_EQ(u::loop_lag_s(HostTiming{}), 0.0);
}

// heartbeats_present: a gap between two stamps of an outside node is off by up to D_max.
TEST(Uncertainty, HeartbeatGapPassesAndFailsWhateverTheHost) {
  EXPECT_EQ(u::gap_ms(busy_host()), 30.0);
  EXPECT_EQ(hil::decide_at_most(205.0, u::gap_ms(busy_host()), 600.0), Verdict::pass);
  // A node that stopped for 2 s fails, whatever the host did.
  EXPECT_EQ(hil::decide_at_most(2000.0, u::gap_ms(busy_host()), 600.0), Verdict::fail);
}

TEST(Uncertainty, HeartbeatGapIsInconclusiveWhenTheHostCouldHaveMadeIt) {
  // 620 ms measured against 600 ms: a FAIL without U; 30 ms of host delay explains it.
  EXPECT_EQ(hil::decide_at_most(620.0, 0.0, 600.0), Verdict::fail);
  EXPECT_EQ(hil::decide_at_most(620.0, u::gap_ms(busy_host()), 600.0), Verdict::inconclusive);
}

// goal_reached: the arrival time lags by up to 2 D_max; never arriving fails.
TEST(Uncertainty, ArrivalTimeOfTheLoopThroughAnOutsideNode) {
  EXPECT_NEAR(u::loop_lag_s(busy_host()), 0.060, 1e-12);
  EXPECT_EQ(hil::decide_at_most(11.0, u::loop_lag_s(busy_host()), 12.0), Verdict::pass);
  EXPECT_EQ(hil::decide_at_most(12.03, u::loop_lag_s(busy_host()), 12.0), Verdict::inconclusive);
  EXPECT_EQ(hil::decide_at_most(12.5, u::loop_lag_s(busy_host()), 12.0), Verdict::fail);
  EXPECT_EQ(hil::decide_at_most(std::numeric_limits<double>::infinity(), u::loop_lag_s(busy_host()), 12.0),
            Verdict::fail);
}

// min_obstacle_clearance: measured >= limit, U = top speed x loop lag.
TEST(Uncertainty, ClearanceIsJudgedAtLeastWithTheLagDistance) {
  const double U = 0.5 * u::loop_lag_s(busy_host());  // 0.5 m/s: 3 cm
  EXPECT_NEAR(U, 0.03, 1e-12);
  EXPECT_EQ(hil::decide_at_least(0.40, U, 0.30), Verdict::pass);
  EXPECT_EQ(hil::decide_at_least(0.31, U, 0.30), Verdict::inconclusive);
  EXPECT_EQ(hil::decide_at_least(0.29, U, 0.30), Verdict::inconclusive);
  EXPECT_EQ(hil::decide_at_least(0.20, U, 0.30), Verdict::fail);
  EXPECT_EQ(hil::decide_at_least(0.29, 0.0, 0.30), Verdict::fail);
}

// no_collision's validity bound: an idle host's lag stays below the contact tolerance, a
// busy one's does not.
TEST(Uncertainty, ContactToleranceSeparatesAnIdleFromABusyHost) {
  EXPECT_LT(0.5 * u::loop_lag_s(idle_host()), u::kContactToleranceM);
  EXPECT_GT(0.5 * u::loop_lag_s(busy_host()), u::kContactToleranceM);
}

}  // namespace
}  // namespace hil::bench

namespace hil::bench {
namespace {

// The loop lag model's validity bound: an idle host's lag is within it, a busy one's
// (30 ms of delay: 60 ms of lag) is not, so a failed outcome there is INCONCLUSIVE.
TEST(Uncertainty, LoopLagIsValidOnAnIdleHostAndNotOnABusyOne) {
  HostTiming idle;
  idle.slices = 150;
  idle.delay_max_ms = 0.4;
  EXPECT_TRUE(criteria::uncertainty::loop_lag_valid(idle));
  HostTiming busy = idle;
  busy.delay_max_ms = 30.0;
  EXPECT_FALSE(criteria::uncertainty::loop_lag_valid(busy));
  EXPECT_TRUE(criteria::uncertainty::loop_lag_valid(HostTiming{}));  // not measured: virtual time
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
  EXPECT_DOUBLE_EQ(u::slice_delay_ms(2.0, 0.0, 0.5, 0.1), 2.5);
  EXPECT_DOUBLE_EQ(u::slice_delay_ms(2.0, 0.0, 0.5, 7.0), 9.0);
  EXPECT_DOUBLE_EQ(u::slice_delay_ms(0.0, 0.0, 0.0, 0.0), 0.0);
  const std::vector<double> read_on_time(150, u::slice_delay_ms(0.05, 0.0, 0.05, 0.02));
  const std::vector<double> waited_in_socket(150, u::slice_delay_ms(0.05, 0.0, 0.05, 6.0));
  EXPECT_EQ(hil::decide_at_most(7.0, u::jitter_ms(host_of_slices(read_on_time)), 8.0), Verdict::pass);
  EXPECT_EQ(hil::decide_at_most(7.0, u::jitter_ms(host_of_slices(waited_in_socket)), 8.0), Verdict::inconclusive);
  EXPECT_EQ(hil::decide_at_most(9.0, u::jitter_ms(host_of_slices(read_on_time)), 8.0), Verdict::fail);
}

// The timer's wake-up latency is a delay of its own: with a bench that spins to its
// deadlines (lateness about 0) it is all that shows a host whose timers fire late.
TEST(Uncertainty, SliceDelayAddsTheHostsTimerWakeUpLatency) {
  EXPECT_DOUBLE_EQ(u::slice_delay_ms(2.0, 1.5, 0.0, 0.1), 3.6);
  EXPECT_DOUBLE_EQ(u::slice_delay_ms(0.0, 4.0, 0.5, 0.0), 4.5);
  const std::vector<double> timers_on_time(150, u::slice_delay_ms(0.05, 0.1, 0.0, 0.02));
  const std::vector<double> timers_late(150, u::slice_delay_ms(0.05, 4.0, 0.0, 0.02));
  // A period std-dev of 7 ms against 8: proven with timers on time, not with timers 4 ms late.
  EXPECT_EQ(hil::decide_at_most(7.0, u::jitter_ms(host_of_slices(timers_on_time)), 8.0), Verdict::pass);
  EXPECT_EQ(hil::decide_at_most(7.0, u::jitter_ms(host_of_slices(timers_late)), 8.0), Verdict::inconclusive);
  EXPECT_EQ(hil::decide_at_most(15.0, u::jitter_ms(host_of_slices(timers_late)), 8.0), Verdict::fail);
}

}  // namespace
}  // namespace hil::bench
