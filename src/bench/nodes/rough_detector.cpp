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
  vertical_sd_ = sd(z_);
  const double sx = sd(gx_), sy = sd(gy_);
  tilt_sd_ = std::sqrt(sx * sx + sy * sy);
  if (encoder_speed_m_s < lim_.min_speed_m_s || now_ns - steady_since_ns_ < lim_.steady_ns) {
    // Standing, speeding up, braking or changing direction: hold the verdict.
    quiet_since_ns_ = -1;
    return;
  }
  const bool high = vertical_sd_ > lim_.vertical_high_m_s2 || tilt_sd_ > lim_.tilt_high_rad_s;
  const bool low = vertical_sd_ > lim_.vertical_low_m_s2 || tilt_sd_ > lim_.tilt_low_rad_s;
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
