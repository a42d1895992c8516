#pragma once
// Sensor physics: what each of the vehicle's sensors measures, with noise drawn from the
// run's seeded generator (passed in; nothing here seeds or owns one). Geometry that needs
// the scene (laser, ultrasonic) goes through a ray function so that these stay free of
// Bullet; the plant passes World::ray_distance_m.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "plant/world_file.hpp"

namespace hil::plant {

/// Distance along a ray from `from` to `to` to the first hit [m], negative when none.
using RayFunction = std::function<double(const Eigen::Vector3d& from, const Eigen::Vector3d& to)>;

/// Rigid-body motion of the chassis in the world frame, as the sensors need it.
struct BodyMotion {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();       // centre of mass
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();     // body -> world
  Eigen::Vector3d velocity_m_s = Eigen::Vector3d::Zero();     // of the centre of mass
  Eigen::Vector3d omega_rad_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_m_s2 = Eigen::Vector3d::Zero();       // of the centre of mass
  Eigen::Vector3d alpha_rad_s2 = Eigen::Vector3d::Zero();     // angular acceleration
};

// ---- IMU (node 5) -------------------------------------------------------------------
struct ImuParams {
  Eigen::Vector3d position_body_m{0.0, 0.0, 0.10};
  Eigen::Vector3d accel_bias_m_s2{0.02, -0.015, 0.0};
  double gyro_bias_rad_s = 0.002;  // about body z
  double accel_noise_m_s2 = 0.02;  // standard deviation per sample
  double gyro_noise_rad_s = 0.001;
};

struct ImuSample {
  Eigen::Vector3d specific_force_m_s2 = Eigen::Vector3d::Zero();  // body frame, what an accelerometer reads
  Eigen::Vector3d rate_rad_s = Eigen::Vector3d::Zero();           // body frame
};

/// Noise-free specific force at the IMU in the body frame: R^T (a_com + alpha x p +
/// omega x (omega x p) - g), p the IMU offset in the world frame (centripetal terms).
ImuSample imu_truth(const ImuParams& p, const BodyMotion& m);
/// imu_truth plus bias and white noise.
ImuSample imu_measure(const ImuParams& p, const BodyMotion& m, std::mt19937_64& rng);

// ---- SICK LMS291 (node 6) -----------------------------------------------------------
enum class LmsRange { k8mMillimetre, k80mCentimetre };

struct LaserConfig {
  int field_deg = 180;          // 180 or 100
  int resolution_qdeg = 4;      // angular step in quarter degrees: 4 (1 deg), 2 (0.5), 1 (0.25)
  LmsRange range = LmsRange::k8mMillimetre;
  double mirror_hz = 75.0;
  Eigen::Vector3d position_body_m{0.42, 0.0, 0.20};  // front of the chassis, beams level
  double noise_m = 0.01;        // standard deviation of the range
};

/// Reserved distance codes of the LMS2xx in the default measuring mode (13-bit values).
inline constexpr std::uint16_t kLmsInvalid = 8191;
inline constexpr std::uint16_t kLmsDazzle = 8190;
inline constexpr std::uint16_t kLmsOverflow = 8189;  // beyond range or no echo

struct LaserScan {
  std::int64_t completed_ns = -1;  // time the last beam of the scan fired; -1 = none yet
  std::uint64_t scan_count = 0;
  std::vector<std::uint16_t> values;  // right to left (LMS order), in the configured unit
};

/// Where the scanner stood while some of a scan's beams fired: beams first_beam,
/// first_beam + interleave, ..., last_beam, all in one step, from `origin_m` (world frame)
/// with the chassis' `rotation` (body -> world).
struct LaserBeamPose {
  int first_beam = 0;
  int last_beam = 0;
  Eigen::Vector3d origin_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
};

/// Range noise of beam `beam` in scan `scan` [standard normal], a pure function of the
/// key, the scan and the beam: a scan measured when it is read gets the same noise
/// whenever, and however often, it is read. The key is drawn once from the run's
/// generator (Plant). SplitMix64's finaliser of (key, scan, beam pair) gives two 32-bit
/// uniforms, Box-Muller two normals: the pair's even beam takes the cosine, the odd one
/// the sine.
double laser_beam_noise(std::uint64_t key, std::uint64_t scan, int beam);
/// Both normals of beam pair `pair` (beams 2 pair and 2 pair + 1) at once: what
/// laser_beam_noise gives for each, from one hash and one logarithm.
std::array<double, 2> laser_beam_noise_pair(std::uint64_t key, std::uint64_t scan, int pair);

/// The mirror and its beams. Beam i is at scanner angle start + i * step (0 deg = right,
/// 90 deg = straight ahead); in one mirror turn every (step/1 deg)-th beam fires, at the
/// time the mirror passes its angle, so 0.5 and 0.25 deg scans interleave 2 and 4 turns.
class LmsScanner {
 public:
  explicit LmsScanner(const LaserConfig& config);  // throws std::invalid_argument

  const LaserConfig& config() const { return c_; }
  int beam_count() const { return beams_; }
  /// Beam angle relative to the vehicle's forward axis, counter-clockwise [rad].
  double beam_bearing_rad(int beam) const;
  /// Unit direction of beam `beam` in the scanner's (the body's) frame, level.
  const Eigen::Vector3d& beam_direction(int beam) const { return directions_[static_cast<std::size_t>(beam)]; }
  double unit_m() const { return c_.range == LmsRange::k8mMillimetre ? 0.001 : 0.01; }
  double max_range_m() const { return c_.range == LmsRange::k8mMillimetre ? 8.0 : 80.0; }
  /// Telegram value for a measured distance (negative = no echo).
  std::uint16_t encode(double distance_m) const;

  /// Fires every beam whose time is in (t0_ns, t1_ns]; `range(beam)` returns the
  /// measured distance [m] or a negative value. Completes scans into latest().
  void advance(std::int64_t t0_ns, std::int64_t t1_ns, const std::function<double(int)>& range) {
    advance_with(t0_ns, t1_ns, range);
  }
  /// The same with any callable `range` (int -> double), called directly: the plant's
  /// path, which fires about 14 beams a millisecond.
  template <class Range>
  void advance_with(std::int64_t t0_ns, std::int64_t t1_ns, Range&& range);
  const LaserScan& latest() const { return latest_; }

  int interleave() const { return interleave_; }
  /// The same mirror, measuring later (the plant's path): every beam whose time is in
  /// (t0_ns, t1_ns] fired from `origin_m` with `rotation` (the pose of that step), which
  /// is recorded, not measured. A completed scan counts in latest() (its time and count;
  /// its values stay as they are) and its poses become latest_poses(), for a reader to
  /// measure the beams from (Plant::laser_scan). Allocates nothing after construction.
  void record(std::int64_t t0_ns, std::int64_t t1_ns, const Eigen::Vector3d& origin_m,
              const Eigen::Matrix3d& rotation) {
    if (t1_ns <= t0_ns || t1_ns < next_beam_ns_) return;  // most steps: no beam due
    record_beams(t0_ns, t1_ns, origin_m, rotation);
  }
  /// The poses of latest()'s beams as recorded, in firing order; each beam of the scan
  /// is in exactly one (empty before the first scan completes).
  const std::vector<LaserBeamPose>& latest_poses() const { return latest_poses_; }

 private:
  // For the beams whose time is in (t0, t1], in firing order: fire_run(first, last) for
  // each turn's run of them (beams first, first + interleave, ..., last), and
  // complete(at_ns) right after the run that ends a scan.
  template <class FireRun, class Complete>
  void sweep(std::int64_t t0, std::int64_t t1, FireRun&& fire_run, Complete&& complete);
  void record_beams(std::int64_t t0_ns, std::int64_t t1_ns, const Eigen::Vector3d& origin_m,
                    const Eigen::Matrix3d& rotation);
  void complete(std::int64_t at_ns);
  std::int64_t turn_start_ns(std::int64_t turn) const;
  std::int64_t beam_time_ns(std::int64_t turn_start_ns, int beam) const;
  LaserConfig c_;
  int beams_ = 0;
  int interleave_ = 1;       // turns per complete scan
  int start_qdeg_ = 0;       // scanner angle of beam 0, quarter degrees
  std::vector<Eigen::Vector3d> directions_;
  std::vector<std::int64_t> beam_offset_ns_;  // from the turn's start to the beam's time
  LaserScan building_;
  LaserScan latest_;
  std::int64_t next_beam_ns_ = 0;  // no beam fires before this (a step before it is skipped)
  // record(): the poses of the scan under way and of the latest complete one; both hold
  // room for one pose per beam, the most a scan can need.
  std::vector<LaserBeamPose> building_poses_;
  std::vector<LaserBeamPose> latest_poses_;
  bool pose_of_this_step_ = false;  // record(): building_poses_.back() is this step's
};

inline std::uint16_t LmsScanner::encode(double d) const {
  if (d < 0 || d > max_range_m()) return kLmsOverflow;
  const double v = std::round(d / unit_m());
  return static_cast<std::uint16_t>(std::clamp(v, 0.0, static_cast<double>(kLmsOverflow - 1)));
}

inline std::int64_t LmsScanner::beam_time_ns(std::int64_t turn_start, int beam) const {
  return turn_start + beam_offset_ns_[static_cast<std::size_t>(beam)];
}

template <class FireRun, class Complete>
void LmsScanner::sweep(std::int64_t t0, std::int64_t t1, FireRun&& fire_run, Complete&& complete) {
  if (t1 <= t0 || t1 < next_beam_ns_) return;
  const double period_ns = 1e9 / c_.mirror_hz;
  std::int64_t next = INT64_MAX;  // the first beam after t1
  std::int64_t turn = std::max<std::int64_t>(0, static_cast<std::int64_t>(std::floor(static_cast<double>(t0) / period_ns)) - 1);
  for (;; ++turn) {
    const std::int64_t start = turn_start_ns(turn);
    if (start > t1) {
      next = std::min(next, beam_time_ns(start, static_cast<int>(turn % interleave_)));
      break;
    }
    // The field lies within the first half of the mirror turn: skip turns already past.
    if (static_cast<double>(start) + period_ns / 2 + 1 < static_cast<double>(t0)) continue;
    const int sub = static_cast<int>(turn % interleave_);
    // Beams of this turn: sub, sub + interleave, ... fired as the mirror passes them. Those
    // the mirror passed a beam or more before t0 fired in an earlier step: start after them.
    int first = sub;
    const double passed_qdeg = static_cast<double>(t0 - start) * 1440.0 / period_ns;
    const double passed_beams = (passed_qdeg - start_qdeg_) / c_.resolution_qdeg;
    if (passed_beams > 1.0) {
      const int last_fired = std::min(beams_, static_cast<int>(passed_beams)) - 1;
      if (last_fired > sub) first = sub + (last_fired - sub) / interleave_ * interleave_;
    }
    while (first < beams_ && beam_time_ns(start, first) <= t0) first += interleave_;
    if (first >= beams_) continue;
    if (beam_time_ns(start, first) > t1) {
      next = std::min(next, beam_time_ns(start, first));
      continue;
    }
    // The run's last beam, the turn's last at or before t1: a beam's time grows with its
    // index, so bisect on k (beam sub + k interleave), time(k = lo) <= t1 throughout.
    int lo = (first - sub) / interleave_;
    int hi = (beams_ - 1 - sub) / interleave_;
    while (lo < hi) {
      const int mid = lo + (hi - lo + 1) / 2;
      if (beam_time_ns(start, sub + mid * interleave_) <= t1) {
        lo = mid;
      } else {
        hi = mid - 1;
      }
    }
    const int last = sub + lo * interleave_;
    fire_run(first, last);
    if (last + interleave_ < beams_) {
      next = std::min(next, beam_time_ns(start, last + interleave_));
    } else if (sub == interleave_ - 1) {
      complete(beam_time_ns(start, last));
    }
  }
  next_beam_ns_ = next;
}

template <class Range>
void LmsScanner::advance_with(std::int64_t t0, std::int64_t t1, Range&& range) {
  sweep(
      t0, t1,
      [&](int first, int last) {
        for (int beam = first; beam <= last; beam += interleave_)
          building_.values[static_cast<std::size_t>(beam)] = encode(range(beam));
      },
      [this](std::int64_t at) { complete(at); });
}

// ---- Ultrasonic (node 8) ------------------------------------------------------------
struct UltrasonicParams {
  Eigen::Vector3d position_body_m{0.41, 0.0, 0.15};
  double half_angle_deg = 15.0;  // cone
  int rays_across = 7;           // rays per cone diameter, horizontally
  int rays_up = 3;               // and vertically
  double min_range_m = 0.15;
  double max_range_m = 4.0;
  double noise_m = 0.005;
};

struct UltrasonicReading {
  bool echo = false;    // false: nothing within max range
  double range_m = 0.0; // nearest echo, clamped to min_range_m when closer
};

UltrasonicReading ultrasonic_measure(const UltrasonicParams& p, const BodyMotion& m,
                                     const RayFunction& ray, std::mt19937_64& rng);

// ---- RF guide wire (node 7) ---------------------------------------------------------
struct RfWireParams {
  Eigen::Vector3d position_body_m{0.30, 0.0, 0.0};  // sensor centre (z ignored)
  double coil_half_spacing_m = 0.15;  // coils at +-s across the vehicle
  double coil_height_m = 0.10;        // above the wire (buried at floor level)
  double gain_v_per_a_m = 2.0;        // coil amplitude per unit of field strength H [A/m]
  double noise_v = 0.0005;
  double detect_threshold_v = 0.02;
};

struct RfWireReading {
  double coil_left_v = 0.0;
  double coil_right_v = 0.0;
  double signal_v = 0.0;          // sum of the two coils
  bool detected = false;          // false: too far from the wire
  double lateral_offset_m = 0.0;  // wire relative to the sensor centre, + = to the left
};

/// Each horizontal coil (axis across the vehicle) sees the field of the nearest wire
/// segment as of an infinite straight wire: H = I h / (2 pi (x^2 + h^2)), times the
/// cosine between heading and wire. The offset comes from the ratio of the two coils,
/// unambiguous within +-sqrt(s^2 + h^2).
RfWireReading rf_wire_measure(const RfWireParams& p, const GuideWire& wire,
                              const BodyMotion& m, std::mt19937_64& rng);
/// Offset from two coil amplitudes (the inverse used by rf_wire_measure).
double rf_offset_from_coils(double left_v, double right_v, double half_spacing_m,
                            double height_m);

}  // namespace hil::plant
