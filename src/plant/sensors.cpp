#include "plant/sensors.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

namespace hil::plant {

namespace {
constexpr double kPi = 3.14159265358979323846;
const Eigen::Vector3d kGravity(0, 0, -9.81);

double gauss(std::mt19937_64& rng, double sigma) {
  if (sigma <= 0) return 0.0;
  std::normal_distribution<double> d(0.0, sigma);
  return d(rng);
}
}  // namespace

// ---- IMU ----------------------------------------------------------------------------
ImuSample imu_truth(const ImuParams& p, const BodyMotion& m) {
  const Eigen::Vector3d r = m.rotation * p.position_body_m;
  const Eigen::Vector3d a = m.accel_m_s2 + m.alpha_rad_s2.cross(r) +
                            m.omega_rad_s.cross(m.omega_rad_s.cross(r));
  ImuSample s;
  s.specific_force_m_s2 = m.rotation.transpose() * (a - kGravity);
  s.rate_rad_s = m.rotation.transpose() * m.omega_rad_s;
  return s;
}

ImuSample imu_measure(const ImuParams& p, const BodyMotion& m, std::mt19937_64& rng) {
  ImuSample s = imu_truth(p, m);
  for (int k = 0; k < 3; ++k) s.specific_force_m_s2[k] += p.accel_bias_m_s2[k] + gauss(rng, p.accel_noise_m_s2);
  for (int k = 0; k < 3; ++k) s.rate_rad_s[k] += gauss(rng, p.gyro_noise_rad_s);
  s.rate_rad_s.z() += p.gyro_bias_rad_s;
  return s;
}

// ---- LMS291 -------------------------------------------------------------------------
LmsScanner::LmsScanner(const LaserConfig& c) : c_(c) {
  if (c.field_deg != 180 && c.field_deg != 100)
    throw std::invalid_argument(fmt::format("LMS291 field must be 180 or 100 degrees, got {}", c.field_deg));
  if (c.resolution_qdeg != 4 && c.resolution_qdeg != 2 && c.resolution_qdeg != 1)
    throw std::invalid_argument("LMS291 resolution must be 1, 0.5 or 0.25 degrees");
  if (c.field_deg == 180 && c.resolution_qdeg == 1)
    throw std::invalid_argument("LMS291 offers 0.25 degrees only with the 100 degree field");
  if (!(c.mirror_hz > 0)) throw std::invalid_argument("LMS291 mirror rate must be positive");
  beams_ = c.field_deg * 4 / c.resolution_qdeg + 1;  // 181, 361, 101, 201, 401
  interleave_ = 4 / c.resolution_qdeg;
  start_qdeg_ = (180 - c.field_deg) / 2 * 4;  // 100 deg field spans 40..140 deg
  for (int b = 0; b < beams_; ++b)
    directions_.emplace_back(std::cos(beam_bearing_rad(b)), std::sin(beam_bearing_rad(b)), 0.0);
  for (int b = 0; b < beams_; ++b) {
    const int qdeg = start_qdeg_ + b * c_.resolution_qdeg;  // the mirror passes it this far into a turn
    beam_offset_ns_.push_back(static_cast<std::int64_t>(std::floor(qdeg / 1440.0 * (1e9 / c_.mirror_hz))));
  }
  building_.values.assign(static_cast<std::size_t>(beams_), kLmsInvalid);
  latest_.values = building_.values;
  building_poses_.reserve(static_cast<std::size_t>(beams_));
  latest_poses_.reserve(static_cast<std::size_t>(beams_));
}

double LmsScanner::beam_bearing_rad(int beam) const {
  const double deg = (start_qdeg_ + beam * c_.resolution_qdeg) / 4.0 - 90.0;
  return deg * kPi / 180.0;
}

std::int64_t LmsScanner::turn_start_ns(std::int64_t turn) const {
  return static_cast<std::int64_t>(std::floor(static_cast<double>(turn) * 1e9 / c_.mirror_hz));
}

void LmsScanner::complete(std::int64_t at_ns) {
  building_.completed_ns = at_ns;
  building_.scan_count = latest_.scan_count + 1;
  latest_.completed_ns = building_.completed_ns;
  latest_.scan_count = building_.scan_count;
  std::copy(building_.values.begin(), building_.values.end(), latest_.values.begin());  // no allocation
}

void LmsScanner::record_beams(std::int64_t t0, std::int64_t t1, const Eigen::Vector3d& origin_m,
                              const Eigen::Matrix3d& rotation) {
  pose_of_this_step_ = false;
  sweep(
      t0, t1,
      [&](int first, int last) {
        // One pose per step and turn: a run continues the last pose when that is this
        // step's and the run follows its last beam in the same turn.
        if (pose_of_this_step_ && building_poses_.back().last_beam + interleave_ == first) {
          building_poses_.back().last_beam = last;
        } else {
          building_poses_.push_back(LaserBeamPose{first, last, origin_m, rotation});  // within the reserve
          pose_of_this_step_ = true;
        }
      },
      [this](std::int64_t at) {
        latest_.completed_ns = at;
        latest_.scan_count += 1;
        std::swap(latest_poses_, building_poses_);
        building_poses_.clear();
        pose_of_this_step_ = false;
      });
}

std::array<double, 2> laser_beam_noise_pair(std::uint64_t key, std::uint64_t scan, int pair) {
  auto mix = [](std::uint64_t z) {  // SplitMix64's finaliser, a bijection of 64 bits
    z += 0x9e3779b97f4a7c15ULL;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  };
  const std::uint64_t h = mix(key ^ mix((scan << 16) ^ static_cast<std::uint64_t>(pair)));
  const double u1 = (static_cast<double>(h >> 32) + 0.5) * 0x1p-32;    // (0, 1)
  const double u2 = static_cast<double>(h & 0xffffffffULL) * 0x1p-32;  // [0, 1)
  const double r = std::sqrt(-2.0 * std::log(u1));
  return {r * std::cos(2 * kPi * u2), r * std::sin(2 * kPi * u2)};
}

double laser_beam_noise(std::uint64_t key, std::uint64_t scan, int beam) {
  return laser_beam_noise_pair(key, scan, beam >> 1)[static_cast<std::size_t>(beam & 1)];
}

// ---- Ultrasonic ---------------------------------------------------------------------
UltrasonicReading ultrasonic_measure(const UltrasonicParams& p, const BodyMotion& m,
                                     const RayFunction& ray, std::mt19937_64& rng) {
  const Eigen::Vector3d origin = m.position_m + m.rotation * p.position_body_m;
  const double half = p.half_angle_deg * kPi / 180.0;
  double nearest = std::numeric_limits<double>::infinity();
  const int nh = std::max(1, p.rays_across);
  const int nv = std::max(1, p.rays_up);
  for (int i = 0; i < nh; ++i) {
    const double az = nh == 1 ? 0.0 : -half + 2 * half * i / (nh - 1);
    for (int j = 0; j < nv; ++j) {
      const double el = nv == 1 ? 0.0 : -half + 2 * half * j / (nv - 1);
      if (az * az + el * el > half * half * (1 + 1e-9)) continue;  // inside the cone only
      const Eigen::Vector3d dir_body(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      const Eigen::Vector3d to = origin + m.rotation * dir_body * p.max_range_m;
      const double d = ray(origin, to);
      if (d >= 0) nearest = std::min(nearest, d);
    }
  }
  UltrasonicReading out;
  if (!std::isfinite(nearest)) return out;
  const double measured = nearest + gauss(rng, p.noise_m);
  if (measured > p.max_range_m) return out;
  out.echo = true;
  out.range_m = std::max(measured, p.min_range_m);
  return out;
}

// ---- RF guide wire ------------------------------------------------------------------
double rf_offset_from_coils(double left, double right, double s, double h) {
  if (left <= 0 || right <= 0) return left > right ? s : -s;
  const double q = left / right;
  // q = ((d+s)^2 + h^2) / ((d-s)^2 + h^2)  =>  (q-1) d^2 - 2 s (q+1) d + (q-1)(s^2+h^2) = 0.
  // Roots multiply to s^2 + h^2; the one of smaller magnitude is the offset.
  const double a = q - 1;
  if (std::abs(a) < 1e-12) return 0.0;
  const double b = -2 * s * (q + 1);
  const double c = a * (s * s + h * h);
  const double disc = std::max(0.0, b * b - 4 * a * c);
  // Numerically stable small root: 2c / (-b + sign(-b) sqrt(disc)).
  const double qq = -0.5 * (b + std::copysign(std::sqrt(disc), b));
  return c / qq;
}

RfWireReading rf_wire_measure(const RfWireParams& p, const GuideWire& wire,
                              const BodyMotion& m, std::mt19937_64& rng) {
  RfWireReading out;
  const Eigen::Vector2d heading = m.rotation.col(0).head<2>().normalized();
  const Eigen::Vector2d left_dir(-heading.y(), heading.x());
  const Eigen::Vector3d c3 = m.position_m + m.rotation * p.position_body_m;
  const Eigen::Vector2d centre = c3.head<2>();
  const double h = p.coil_height_m;
  auto coil = [&](double side) {
    const Eigen::Vector2d at = centre + left_dir * (side * p.coil_half_spacing_m);
    double best = std::numeric_limits<double>::infinity();
    double cosine = 0.0;
    for (std::size_t k = 1; k < wire.points_m.size(); ++k) {
      const Eigen::Vector2d a = wire.points_m[k - 1];
      const Eigen::Vector2d ab = wire.points_m[k] - a;
      const double len2 = ab.squaredNorm();
      if (len2 <= 0) continue;
      const double t = std::clamp((at - a).dot(ab) / len2, 0.0, 1.0);
      const double d2 = (a + t * ab - at).squaredNorm();
      if (d2 < best) {
        best = d2;
        cosine = std::abs(heading.dot(ab) / std::sqrt(len2));
      }
    }
    if (!std::isfinite(best)) return 0.0;
    const double field_a_m = wire.current_a * h / (2 * kPi * (best + h * h));
    return std::max(0.0, p.gain_v_per_a_m * field_a_m * cosine + gauss(rng, p.noise_v));
  };
  out.coil_left_v = coil(+1);
  out.coil_right_v = coil(-1);
  out.signal_v = out.coil_left_v + out.coil_right_v;
  out.detected = std::max(out.coil_left_v, out.coil_right_v) >= p.detect_threshold_v;
  if (out.detected)
    out.lateral_offset_m = rf_offset_from_coils(out.coil_left_v, out.coil_right_v,
                                                p.coil_half_spacing_m, h);
  return out;
}

}  // namespace hil::plant
