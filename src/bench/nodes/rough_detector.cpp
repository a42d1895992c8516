#include "bench/nodes/rough_detector.hpp"

#include <cmath>

namespace hil::bench {

namespace {
double sd(const std::array<double, RoughDetector::kWindow>& v) {
  double s = 0, ss = 0;
  for (double x : v) s += x;
  const double mean = s / static_cast<double>(v.size());
  for (double x : v) ss += (x - mean) * (x - mean);
  return std::sqrt(ss / static_cast<double>(v.size()));
}
}  // namespace

double RoughDetector::vertical_sd_m_s2() const { return n_ < kWindow ? 0.0 : sd(z_); }

double RoughDetector::tilt_sd_rad_s() const {
  if (n_ < kWindow) return 0.0;
  const double sx = sd(gx_), sy = sd(gy_);
  return std::sqrt(sx * sx + sy * sy);
}

void RoughDetector::commanded(can::TimeNs now_ns, std::size_t wheel, double rim_speed_m_s) {
  if (wheel >= command_ref_m_s_.size()) return;
  double& ref = command_ref_m_s_[wheel];
  if (std::abs(rim_speed_m_s - ref) <= lim_.steady_band_m_s) return;
  ref = rim_speed_m_s;
  steady_since_ns_ = now_ns;
}

void RoughDetector::sample(can::TimeNs now_ns, double accel_z_m_s2, double gyro_x_rad_s,
                           double gyro_y_rad_s, double encoder_vx_m_s, double encoder_vy_m_s,
                           bool disagreement) {
  if (std::hypot(encoder_vx_m_s - steady_ref_vx_m_s_, encoder_vy_m_s - steady_ref_vy_m_s_) >
      lim_.steady_band_m_s) {
    steady_ref_vx_m_s_ = encoder_vx_m_s;
    steady_ref_vy_m_s_ = encoder_vy_m_s;
    steady_since_ns_ = now_ns;
  }
  const double encoder_speed_m_s = std::hypot(encoder_vx_m_s, encoder_vy_m_s);
  const std::size_t k = n_ % kWindow;
  z_[k] = accel_z_m_s2;
  gx_[k] = gyro_x_rad_s;
  gy_[k] = gyro_y_rad_s;
  ++n_;
  if (n_ < kWindow) return;
  if (encoder_speed_m_s < lim_.min_speed_m_s || now_ns - steady_since_ns_ < lim_.steady_ns) {
    // Standing, speeding up, braking or changing direction: hold the verdict.
    quiet_since_ns_ = -1;
    return;
  }
  const double vertical_sd = vertical_sd_m_s2(), tilt_sd = tilt_sd_rad_s();
  const bool high = vertical_sd > lim_.vertical_high_m_s2 || tilt_sd > lim_.tilt_high_rad_s;
  const bool low = vertical_sd > lim_.vertical_low_m_s2 || tilt_sd > lim_.tilt_low_rad_s;
  if (high || (low && disagreement)) {
    rough_ = true;
    quiet_since_ns_ = -1;
    return;
  }
  if (!rough_) return;
  if (low) {
    quiet_since_ns_ = -1;
    return;
  }
  if (quiet_since_ns_ < 0) quiet_since_ns_ = now_ns;
  if (now_ns - quiet_since_ns_ >= lim_.release_ns) rough_ = false;
}

}  // namespace hil::bench
