#include "plant/sensors.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

namespace hil::plant {
namespace {

// ---- LMS291 -------------------------------------------------------------------------
TEST(Lms, BeamCountsOfTheFiveConfigurations) {
  auto count = [](int field, int qdeg) {
    LaserConfig c;
    c.field_deg = field;
    c.resolution_qdeg = qdeg;
    return LmsScanner(c).beam_count();
  };
  EXPECT_EQ(count(180, 4), 181);
  EXPECT_EQ(count(180, 2), 361);
  EXPECT_EQ(count(100, 4), 101);
  EXPECT_EQ(count(100, 2), 201);
  EXPECT_EQ(count(100, 1), 401);
  EXPECT_THROW(count(180, 1), std::invalid_argument);  // 0.25 deg only at 100 deg
  EXPECT_THROW(count(90, 4), std::invalid_argument);
  EXPECT_THROW(count(180, 3), std::invalid_argument);
}

TEST(Lms, BearingsRightToLeft) {
  LmsScanner wide{LaserConfig{}};
  EXPECT_NEAR(wide.beam_bearing_rad(0), -M_PI / 2, 1e-12);  // LMS value 0 looks right
  EXPECT_NEAR(wide.beam_bearing_rad(90), 0.0, 1e-12);
  EXPECT_NEAR(wide.beam_bearing_rad(180), M_PI / 2, 1e-12);
  LaserConfig narrow;
  narrow.field_deg = 100;
  EXPECT_NEAR(LmsScanner(narrow).beam_bearing_rad(0), -50 * M_PI / 180, 1e-12);
}

TEST(Lms, EncodesUnitsAndReservedCodes) {
  LmsScanner mm{LaserConfig{}};
  EXPECT_EQ(mm.encode(1.2344), 1234);
  EXPECT_EQ(mm.encode(1.2346), 1235);
  EXPECT_EQ(mm.encode(8.0), 8000);
  EXPECT_EQ(mm.encode(8.001), kLmsOverflow);  // beyond the 8 m range
  EXPECT_EQ(mm.encode(-1.0), kLmsOverflow);   // no echo
  LaserConfig c;
  c.range = LmsRange::k80mCentimetre;
  LmsScanner cm(c);
  EXPECT_EQ(cm.encode(12.344), 1234);
  EXPECT_EQ(cm.encode(79.99), 7999);
  EXPECT_EQ(cm.encode(80.5), kLmsOverflow);
}

// The mirror turns at 75 Hz (period T = 13.333 ms); the 180 deg field is the first half of
// a turn, so a 1 deg scan completes at T/2 + k T: 75 scans in the first second, the first
// at floor(T/2) = 6666666 ns. At 0.5 deg two turns interleave: (2j+1) T + T/2 <= 1 s
// gives 37 scans. At 0.25 deg (100 deg field, 40..140 deg) four turns:
// (4j+3) T + 140/360 T <= 75 T gives j <= 17, 18 scans.
struct ScanTiming {
  int field;
  int qdeg;
  std::uint64_t scans_in_1s;
};

class LmsTiming : public ::testing::TestWithParam<ScanTiming> {};

TEST_P(LmsTiming, ScansPerSecondAndEveryBeamFilled) {
  LaserConfig c;
  c.field_deg = GetParam().field;
  c.resolution_qdeg = GetParam().qdeg;
  LmsScanner s(c);
  std::vector<int> fired(static_cast<std::size_t>(s.beam_count()), 0);
  for (std::int64_t t = 0; t < 1'000'000'000; t += 1'000'000) {
    s.advance(t, t + 1'000'000, [&](int beam) {
      ++fired[static_cast<std::size_t>(beam)];
      return 0.01 * beam;  // beam i "sees" i cm
    });
  }
  EXPECT_EQ(s.latest().scan_count, GetParam().scans_in_1s);
  for (int b = 0; b < s.beam_count(); ++b) EXPECT_EQ(s.latest().values[b], 10 * b);  // mm
  // Each beam fires once per complete scan (plus possibly once in the scan under way).
  for (int f : fired) EXPECT_GE(f, static_cast<int>(GetParam().scans_in_1s));
}

TEST_P(LmsTiming, EachBeamFiresOnceInTheStepHoldingItsTime) {
  // Beam i of turn k fires at floor(k T) + floor(angle_i / 360 deg T) (T = 1 s / 75, angle
  // from the scanner's 0 deg, the beams of turn k those with i = k mod interleave), derived
  // here independently; whatever the step lengths, the scanner fires exactly these, in
  // order, each in the step (t0, t1] that holds its time.
  LaserConfig c;
  c.field_deg = GetParam().field;
  c.resolution_qdeg = GetParam().qdeg;
  LmsScanner s(c);
  const double period = 1e9 / c.mirror_hz;
  const int interleave = 4 / c.resolution_qdeg;
  const int start_qdeg = (180 - c.field_deg) * 2;
  const std::int64_t end = 1'000'000'000;
  std::vector<std::pair<std::int64_t, int>> expected;  // (time, beam)
  for (std::int64_t k = 0;; ++k) {
    const auto turn = static_cast<std::int64_t>(std::floor(static_cast<double>(k) * period));
    if (turn > end) break;
    for (int b = static_cast<int>(k % interleave); b < s.beam_count(); b += interleave) {
      const auto at = turn + static_cast<std::int64_t>(std::floor((start_qdeg + b * c.resolution_qdeg) / 1440.0 * period));
      if (at > 0 && at <= end) expected.emplace_back(at, b);
    }
  }
  std::mt19937_64 rng(17);
  std::uniform_int_distribution<std::int64_t> step(1, 2'700'000);  // 1 ns to 2.7 ms
  std::vector<std::pair<std::int64_t, int>> fired;
  std::size_t misplaced = 0;
  for (std::int64_t t = 0; t < end;) {
    const std::int64_t t1 = std::min(end, t + step(rng));
    s.advance(t, t1, [&](int beam) {
      const std::size_t i = fired.size();
      if (i >= expected.size() || expected[i].first <= t || expected[i].first > t1) ++misplaced;
      fired.emplace_back(i < expected.size() ? expected[i].first : -1, beam);
      return 1.0;
    });
    t = t1;
  }
  ASSERT_EQ(fired.size(), expected.size());
  for (std::size_t i = 0; i < fired.size(); ++i) ASSERT_EQ(fired[i].second, expected[i].second) << "beam call " << i;
  EXPECT_EQ(misplaced, 0U);
}

INSTANTIATE_TEST_SUITE_P(Configs, LmsTiming,
                         ::testing::Values(ScanTiming{180, 4, 75}, ScanTiming{180, 2, 37},
                                           ScanTiming{100, 1, 18}));

TEST_P(LmsTiming, RecordedPosesHoldEachBeamOnceWithThePoseOfItsStep) {
  // record() beside advance() on the same random steps: the same scan counts and times,
  // and each complete scan's poses hold every beam exactly once, in firing order, with
  // the pose passed for the step that advance() fired it in.
  LaserConfig c;
  c.field_deg = GetParam().field;
  c.resolution_qdeg = GetParam().qdeg;
  LmsScanner fired(c);
  LmsScanner recorded(c);
  std::vector<int> step_of(static_cast<std::size_t>(fired.beam_count()), -1);  // scan under way
  std::vector<int> latest_step_of = step_of;                                   // latest complete scan
  std::mt19937_64 rng(19);
  std::uniform_int_distribution<std::int64_t> length(1, 2'700'000);
  int step = 0;
  int scans = 0;
  for (std::int64_t t = 0; t < 1'000'000'000; ++step) {
    const std::int64_t t1 = t + length(rng);
    const std::uint64_t before = fired.latest().scan_count;
    fired.advance(t, t1, [&](int beam) {
      // A scan completing in this step is complete at its last beam: keep its steps.
      step_of[static_cast<std::size_t>(beam)] = step;
      return 1.0;
    });
    if (fired.latest().scan_count != before) latest_step_of = step_of;
    recorded.record(t, t1, Eigen::Vector3d(step, 0, 0), Eigen::Matrix3d::Identity() * (step + 1.0));
    t = t1;
    ASSERT_EQ(recorded.latest().scan_count, fired.latest().scan_count) << "step " << step;
    ASSERT_EQ(recorded.latest().completed_ns, fired.latest().completed_ns);
    if (fired.latest().scan_count == before || fired.latest().scan_count == 0) continue;
    // A scan completed at this step (the next turn's beams start half a turn later, after
    // this step: step_of holds the completed scan's steps).
    ++scans;
    std::vector<int> seen(static_cast<std::size_t>(fired.beam_count()), 0);
    std::int64_t previous_step = -1;
    for (const LaserBeamPose& p : recorded.latest_poses()) {
      const int pose_step = static_cast<int>(p.origin_m.x());
      EXPECT_EQ(p.rotation(0, 0), pose_step + 1.0);
      EXPECT_GE(pose_step, previous_step);
      previous_step = pose_step;
      for (int b = p.first_beam; b <= p.last_beam; b += recorded.interleave()) {
        ++seen[static_cast<std::size_t>(b)];
        EXPECT_EQ(pose_step, latest_step_of[static_cast<std::size_t>(b)]) << "beam " << b;
      }
    }
    // The first scan has no beam 0: it is due at time 0, before the first step.
    for (int b = fired.latest().scan_count == 1 ? 1 : 0; b < fired.beam_count(); ++b)
      ASSERT_EQ(seen[static_cast<std::size_t>(b)], 1) << "scan " << fired.latest().scan_count << " beam " << b;
    EXPECT_LE(recorded.latest_poses().size(), static_cast<std::size_t>(fired.beam_count()));
  }
  EXPECT_EQ(static_cast<std::uint64_t>(scans), GetParam().scans_in_1s);
}

TEST(Lms, AStepOfSomeTurnsRecordsOnePosePerTurn) {
  // One step of 95 ms holds several mirror turns: the latest complete scan's poses are
  // its own turn's, one entry for its run of beams, not the earlier turns' of that step.
  LmsScanner s{LaserConfig{}};
  s.record(0, 95'000'000, Eigen::Vector3d(1, 2, 3), Eigen::Matrix3d::Identity());
  ASSERT_EQ(s.latest().scan_count, 7U);  // turns 0..6 complete by 95 ms (6 T + T/2 = 86.7 ms), turn 7 under way
  ASSERT_EQ(s.latest_poses().size(), 1U);
  EXPECT_EQ(s.latest_poses()[0].first_beam, 0);
  EXPECT_EQ(s.latest_poses()[0].last_beam, 180);
  EXPECT_EQ(s.latest_poses()[0].origin_m, Eigen::Vector3d(1, 2, 3));
}

// Mean, standard deviation and share beyond two standard deviations of a series.
struct NormalCheck {
  double mean, sd, beyond_2;
};
NormalCheck normal_check(const std::vector<double>& x) {
  double sum = 0, sq = 0;
  int beyond = 0;
  for (double v : x) {
    sum += v;
    sq += v * v;
    beyond += std::abs(v) > 2.0 ? 1 : 0;
  }
  const double n = static_cast<double>(x.size());
  const double mean = sum / n;
  return {mean, std::sqrt(sq / n - mean * mean), beyond / n};
}
// A standard normal within the sampling error of 181 000 values (the standard error of
// the mean 0.0024, of the share beyond 2 sigma 0.0005; bounds at about 4 of them).
bool standard_normal(const NormalCheck& c) {
  return std::abs(c.mean) < 0.01 && std::abs(c.sd - 1.0) < 0.01 && std::abs(c.beyond_2 - 0.0455) < 0.002;
}

TEST(Lms, BeamNoiseIsStandardNormalIndependentAndAFunctionOfKeyScanAndBeam) {
  const std::uint64_t key = 0x243f6a8885a308d3ULL;
  std::vector<double> all;
  double pair = 0, next_scan = 0, next_beam = 0;  // products for the correlations
  for (std::uint64_t scan = 1; scan <= 1000; ++scan) {
    for (int beam = 0; beam < 181; ++beam) {
      const double v = laser_beam_noise(key, scan, beam);
      all.push_back(v);
      if (beam % 2 == 0) pair += v * laser_beam_noise(key, scan, beam + 1);  // the pair's sine
      next_scan += v * laser_beam_noise(key, scan + 1, beam);
      next_beam += v * laser_beam_noise(key, scan, beam + 2);
      ASSERT_EQ(v, laser_beam_noise(key, scan, beam));  // a function: the same again
      ASSERT_EQ(v, laser_beam_noise_pair(key, scan, beam / 2)[static_cast<std::size_t>(beam % 2)]);  // the pair's
    }
  }
  const NormalCheck c = normal_check(all);
  std::printf("mean %.4f, sd %.4f, beyond 2 sd %.4f\n", c.mean, c.sd, c.beyond_2);
  EXPECT_TRUE(standard_normal(c));
  const double n = static_cast<double>(all.size());
  EXPECT_LT(std::abs(pair / (n / 2)), 0.015);  // 4.5 standard errors of 90 500 products
  EXPECT_LT(std::abs(next_scan / n), 0.01);
  EXPECT_LT(std::abs(next_beam / n), 0.01);
  // Another key (another run's seed) gives other noise; so does another scan.
  int same_other_key = 0;
  int same_other_scan = 0;
  for (int beam = 0; beam < 181; ++beam) {
    same_other_key += laser_beam_noise(key, 7, beam) == laser_beam_noise(key + 1, 7, beam) ? 1 : 0;
    same_other_scan += laser_beam_noise(key, 7, beam) == laser_beam_noise(key, 8, beam) ? 1 : 0;
  }
  EXPECT_EQ(same_other_key, 0);
  EXPECT_EQ(same_other_scan, 0);
}

TEST(Lms, TheNormalCheckRejectsAUniformSeriesOfTheSameSpread) {
  // The failing side of the check above: a uniform series scaled to mean 0 and standard
  // deviation 1 (sqrt 3 times [-1, 1]) has no values beyond 2 sigma (1.73 at most).
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-std::sqrt(3.0), std::sqrt(3.0));
  std::vector<double> x(181000);
  for (double& v : x) v = u(rng);
  const NormalCheck c = normal_check(x);
  EXPECT_LT(std::abs(c.sd - 1.0), 0.01);
  EXPECT_FALSE(standard_normal(c));
}

TEST(Lms, FirstScanCompletesHalfATurnIn) {
  LmsScanner s{LaserConfig{}};
  s.advance(0, 6'666'665, [](int) { return 1.0; });
  EXPECT_EQ(s.latest().scan_count, 0U);
  s.advance(6'666'665, 6'666'666, [](int) { return 1.0; });
  EXPECT_EQ(s.latest().scan_count, 1U);
  EXPECT_EQ(s.latest().completed_ns, 6'666'666);
}

// ---- IMU ----------------------------------------------------------------------------
TEST(Imu, CentripetalAndTangentialTermsInTheBodyFrame) {
  ImuParams p;
  p.position_body_m = {0.5, 0.0, 0.0};
  BodyMotion m;
  // Yaw 90 deg: body x is world +y. Turning at 2 rad/s with 1 rad/s^2, centre at rest.
  m.rotation = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  m.omega_rad_s = {0, 0, 2};
  m.alpha_rad_s2 = {0, 0, 1};
  // Body frame: centripetal -w^2 r = -4 * 0.5 = -2 along x; tangential alpha r = 0.5
  // along y; the accelerometer reads a - g, so +9.81 along z.
  const ImuSample s = imu_truth(p, m);
  EXPECT_NEAR(s.specific_force_m_s2.x(), -2.0, 1e-12);
  EXPECT_NEAR(s.specific_force_m_s2.y(), 0.5, 1e-12);
  EXPECT_NEAR(s.specific_force_m_s2.z(), 9.81, 1e-12);
  EXPECT_NEAR(s.rate_rad_s.z(), 2.0, 1e-12);
}

TEST(Imu, NoiseHasTheStatedBiasAndSpread) {
  ImuParams p;  // bias (0.02, -0.015, 0), gyro bias 0.002, sigma 0.02 and 0.001
  BodyMotion m;
  std::mt19937_64 rng(3);
  const int n = 20000;
  double sum = 0, sum2 = 0, gyro = 0;
  for (int k = 0; k < n; ++k) {
    const ImuSample s = imu_measure(p, m, rng);
    sum += s.specific_force_m_s2.x();
    sum2 += s.specific_force_m_s2.x() * s.specific_force_m_s2.x();
    gyro += s.rate_rad_s.z();
  }
  const double mean = sum / n;
  const double sd = std::sqrt(sum2 / n - mean * mean);
  // Standard error of the mean: 0.02 / sqrt(20000) = 1.4e-4; allow 5 of them.
  EXPECT_NEAR(mean, 0.02, 7e-4);
  EXPECT_NEAR(sd, 0.02, 0.001);
  EXPECT_NEAR(gyro / n, 0.002, 5 * 0.001 / std::sqrt(n));
}

// ---- Ultrasonic ---------------------------------------------------------------------
// Vehicle at the origin facing +x; sensor 0.41 m ahead at 0.15 m height.
double wall_at_x(double x_wall, const Eigen::Vector3d& f, const Eigen::Vector3d& t) {
  if (t.x() <= x_wall || f.x() >= x_wall) return -1.0;
  const double s = (x_wall - f.x()) / (t.x() - f.x());
  return s * (t - f).norm();
}

TEST(Ultrasonic, NearestEchoAndRangeLimits) {
  UltrasonicParams p;
  p.noise_m = 0.0;
  BodyMotion m;
  std::mt19937_64 rng(4);
  // Wall at x = 2: the axial ray is the nearest, 2 - 0.41 = 1.59 m.
  auto near = ultrasonic_measure(p, m, [](auto& f, auto& t) { return wall_at_x(2.0, f, t); }, rng);
  EXPECT_TRUE(near.echo);
  EXPECT_NEAR(near.range_m, 1.59, 1e-12);
  // Wall at 10 m: beyond the 4 m range, no echo.
  auto far = ultrasonic_measure(p, m, [](auto& f, auto& t) { return wall_at_x(10.0, f, t); }, rng);
  EXPECT_FALSE(far.echo);
  // Wall 0.09 m ahead: inside the blind zone, reported at the 0.15 m minimum.
  auto blind = ultrasonic_measure(p, m, [](auto& f, auto& t) { return wall_at_x(0.5, f, t); }, rng);
  EXPECT_TRUE(blind.echo);
  EXPECT_DOUBLE_EQ(blind.range_m, 0.15);
  // Something only seen by rays more than 10 deg to the left, at 1 m: inside the 15 deg
  // cone, so it echoes; something only beyond 20 deg does not.
  auto side = [](double min_deg) {
    return [min_deg](const Eigen::Vector3d& f, const Eigen::Vector3d& t) {
      const Eigen::Vector3d d = (t - f).normalized();
      return std::atan2(d.y(), d.x()) > min_deg * M_PI / 180 + 1e-9 ? 1.0 : -1.0;
    };
  };
  EXPECT_TRUE(ultrasonic_measure(p, m, side(10), rng).echo);
  EXPECT_FALSE(ultrasonic_measure(p, m, side(20), rng).echo);
}

// ---- RF guide wire ------------------------------------------------------------------
TEST(RfWire, CoilAmplitudesAndOffsetByHand) {
  RfWireParams p;  // coils at +-0.15 m, 0.10 m above the wire, 2 V per A/m
  p.noise_v = 0.0;
  GuideWire wire;
  wire.current_a = 0.1;
  wire.points_m = {{-100, 0}, {100, 0}};
  BodyMotion m;
  m.position_m = {0.0, -0.05, 0.2};  // wire 0.05 m to the left of the sensor
  std::mt19937_64 rng(5);
  const RfWireReading r = rf_wire_measure(p, wire, m, rng);
  // Left coil 0.10 m from the wire: H = I h / (2 pi (0.01 + 0.01)) = 0.0795775 A/m.
  // Right coil 0.20 m: H = 0.01 / (2 pi 0.05) = 0.0318310 A/m.
  EXPECT_NEAR(r.coil_left_v, 2 * 0.01 / (2 * M_PI * 0.02), 1e-12);
  EXPECT_NEAR(r.coil_right_v, 2 * 0.01 / (2 * M_PI * 0.05), 1e-12);
  EXPECT_TRUE(r.detected);
  EXPECT_NEAR(r.lateral_offset_m, 0.05, 1e-9);
  // Heading across the wire: the coils' axis is along the wire, no pickup.
  BodyMotion across = m;
  across.rotation = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_NEAR(rf_wire_measure(p, wire, across, rng).signal_v, 0.0, 1e-12);
  // 3 m away: about 0.4 mV per coil, below the 20 mV threshold: lost.
  BodyMotion away = m;
  away.position_m.y() = -3.0;
  EXPECT_FALSE(rf_wire_measure(p, wire, away, rng).detected);
}

TEST(RfWire, OffsetInverseRoundTrips) {
  const double s = 0.15, h = 0.10;
  for (double d = -0.17; d <= 0.17; d += 0.01) {
    const double left = 1.0 / ((d - s) * (d - s) + h * h);
    const double right = 1.0 / ((d + s) * (d + s) + h * h);
    EXPECT_NEAR(rf_offset_from_coils(left, right, s, h), d, 1e-9) << d;
  }
}

}  // namespace
}  // namespace hil::plant
