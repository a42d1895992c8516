#pragma once
// Rough-floor detection on the inertial node (node 5), from the sensors the real robot
// has: the IMU and the wheel encoders (paper, section 4: the inertial node measures the
// vehicle's motion and compares it with the encoders'). Pure logic over samples, no CAN
// and no plant; InertialNode feeds it every IMU sample.
//
// Two indicators over a sliding window of kWindow samples (400 ms at the node's 5 ms):
//  - vibration: the standard deviation of the vertical specific force, and the RMS of
//    the roll and pitch rates' deviations. Smooth floor leaves the sensor's own noise
//    (0.02 m/s^2, 0.0014 rad/s); bumps under the wheels raise both several-fold
//    (docs/plant.md, "Rough floor": 0.09-0.19 m/s^2, 0.03-0.04 rad/s);
//  - disagreement: the encoders and the IMU disagree about the motion (the node's slip
//    indicators), as they do when the Mecanum rollers are hindered by grit.
// Rough when the vibration exceeds its high limits alone, or its low limits while the
// encoders and the IMU disagree (slip on an oily but smooth floor, without vibration,
// is not rough floor). Judged only while the encoders say the vehicle moves at a steady
// velocity (its vector within steady_band_m_s for steady_ns): a standing vehicle feels no
// bumps, and speeding up, braking or changing direction pitches and rolls the chassis on
// its springs as bumps would. The vector, not the speed: a Mecanum vehicle turns its
// course from forward to sideways at an unchanged speed (the corners of the RF wire when
// homing), and that rolls the chassis as much as braking pitches it. The commands too:
// the wheel speed commands the node hears on the bus (WHEELn_CMD) restart the steady test
// when one of them leaves the same band, because the chassis answers the motors' torque
// at once, tens of milliseconds before the encoders' velocity (reported every 25 ms, and
// the wheels still speeding up) has left the band. Released
// after release_ns of such motion without vibration above the low limits, so that the
// flag holds across the area and drops on smooth floor.

#include <array>
#include <cstddef>

#include "can/frame.hpp"

namespace hil::bench {

struct RoughDetectorLimits {
  double vertical_high_m_s2 = 0.06;  // vibration alone: rough
  double tilt_high_rad_s = 0.008;
  double vertical_low_m_s2 = 0.04;   // with disagreement: rough; below for kRelease: smooth
  double tilt_low_rad_s = 0.005;
  double min_speed_m_s = 0.08;       // judged only above this encoder speed
  double steady_band_m_s = 0.03;     // ... when its velocity stayed within this band
  can::TimeNs steady_ns = 600'000'000;  // ... for this long (the window and the pitch settling)
  can::TimeNs release_ns = 1'000'000'000;
};

class RoughDetector {
 public:
  static constexpr std::size_t kWindow = 80;  // samples: 400 ms at 5 ms

  explicit RoughDetector(RoughDetectorLimits limits = {}) : lim_(limits) {}

  /// One IMU sample: specific force along body z [m/s^2], roll and pitch rates [rad/s];
  /// the encoders' velocity in the body frame [m/s]; whether encoders and IMU disagree now.
  void sample(can::TimeNs now_ns, double accel_z_m_s2, double gyro_x_rad_s, double gyro_y_rad_s,
              double encoder_vx_m_s, double encoder_vy_m_s, bool disagreement);

  /// A wheel speed command heard (WHEELn_CMD of wheel `wheel`, 0..3), as the rim speed it
  /// asks for [m/s]: a target more than steady_band_m_s from the one the band was set
  /// around restarts the steady test (class comment).
  void commanded(can::TimeNs now_ns, std::size_t wheel, double rim_speed_m_s);

  bool rough() const { return rough_; }
  /// The window's vibration figures (0 until the window is full). sample() computes them
  /// only when it judges; these compute them from the window, with the same arithmetic.
  double vertical_sd_m_s2() const;
  double tilt_sd_rad_s() const;

 private:
  RoughDetectorLimits lim_;
  std::array<double, kWindow> z_{}, gx_{}, gy_{};
  std::size_t n_ = 0;  // samples taken (ring position)
  bool rough_ = false;
  can::TimeNs quiet_since_ns_ = -1;
  double steady_ref_vx_m_s_ = 0, steady_ref_vy_m_s_ = 0;  // the velocity the steady band is around
  can::TimeNs steady_since_ns_ = 0;
  std::array<double, 4> command_ref_m_s_{};  // per wheel: the target the band is around
};

}  // namespace hil::bench
