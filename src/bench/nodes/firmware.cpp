// The node-specific firmware of the paper's eight nodes (section 4): wheel nodes 1-4,
// inertial node 5, laser node 6, RF-wire and battery node 7, ultrasonic node 8.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <Eigen/Dense>
#include <fmt/format.h>

#include "bench/nodes/lms291.hpp"
#include "bench/nodes/node.hpp"
#include "bench/nodes/rough_detector.hpp"

namespace hil::bench {

namespace {

constexpr TimeNs kMs = 1'000'000;
constexpr double kPi = std::numbers::pi;

double wrap_2pi(double a) {
  a = std::fmod(a, 2 * kPi);
  return a < 0 ? a + 2 * kPi : a;
}

// ------------------------------------------------------------------ wheel nodes 1-4

/// Speed loop on the encoder: feed-forward from the motor's back-EMF constant plus PI on
/// the wheel-rate error, every 5 ms; the motor is switched off (coasts) when no command
/// came for 100 ms (4 missed commands), as the catalogue's CmdCounter comment says.
class WheelNode final : public NodeFirmware {
 public:
  WheelNode(NodeConfig c, Scheduler& s, NodePort& p, const Catalogue& cat, WheelHw hw)
      : NodeFirmware(std::move(c), s, p, cat), hw_(std::move(hw)),
        cmd_name_(fmt::format("WHEEL{}_CMD", cfg_.node)),
        status_name_(fmt::format("WHEEL{}_STATUS", cfg_.node)) {
    // What received() does with each catalogue message, by name once, not per frame heard.
    heard_.reserve(cat.db().messages.size());
    for (const can::Message& m : cat.db().messages) {
      Heard& h = heard_.emplace_back();
      if (m.name == cmd_name_) {
        h = {Heard::command, {cat.resolve(m, "TargetSpeed"), cat.resolve(m, "Enable"), cat.resolve(m, "AccelLimit")}};
      } else if (m.name == "WHEEL_MODE_CMD") {
        h = {Heard::wheel_mode, {cat.resolve(m, "RequestedWheelSet"), nullptr, nullptr}};
      }
    }
  }

 protected:
  void start_tasks() override {
    last_counts_ = hw_.encoder_counts();
    every(kControlNs, now() + 500'000, [this] { control(); });
    every(25 * kMs, now() + 1 * kMs + cfg_.node * 200'000, [this] { status(); });
  }
  void received(const Decoded& d, TimeNs t) override {
    const Heard& h = heard_[cat_.index_of(*d.message)];
    if (h.kind == Heard::command) {
      target_rad_s_ = d.get(h.signals[0], "TargetSpeed");
      enabled_ = d.get(h.signals[1], "Enable") > 0.5;
      accel_limit_ = std::max(1.0, d.get(h.signals[2], "AccelLimit"));
      last_cmd_ns_ = t;
    } else if (h.kind == Heard::wheel_mode) {
      hw_.set_normal_wheel(d.get(h.signals[0], "RequestedWheelSet") > 0.5);
    }
  }
  void crashed_hook() override {
    // A crashed node's driver loses its drive signal: the motor coasts.
    hw_.set_voltage(0.0);
    hw_.set_powered(false);
    integral_ = 0;
    last_cmd_ns_ = -1;
  }
  int app_state() const override { return timed_out_ ? 2 : 1; }

 private:
  static constexpr TimeNs kControlNs = 5 * kMs;

  void control() {
    const double dt = static_cast<double>(kControlNs) * 1e-9;
    const std::int64_t counts = hw_.encoder_counts();
    pulse_rate_ = static_cast<double>(counts - last_counts_) / dt;
    last_counts_ = counts;
    const double rate = pulse_rate_ / cfg_.vehicle.counts_per_wheel_rad();
    measured_rad_s_ = rate;
    timed_out_ = last_cmd_ns_ < 0 || now() - last_cmd_ns_ > 100 * kMs;
    if (timed_out_ || !enabled_) {
      hw_.set_voltage(0.0);
      hw_.set_powered(false);
      integral_ = 0;
      ramped_ = rate;
      return;
    }
    const double step = accel_limit_ * dt;
    ramped_ += std::clamp(target_rad_s_ - ramped_, -step, step);
    const double err = ramped_ - rate;
    const double kff = cfg_.vehicle.motor_ke_v_s_rad * cfg_.vehicle.gear_ratio;  // V per wheel rad/s
    const double vmax = cfg_.vehicle.max_voltage_v;
    double v = kff * ramped_ + kKp * err + kKi * integral_;
    if (std::abs(v) < vmax || v * err < 0) integral_ += err * dt;  // anti-windup
    v = std::clamp(v, -vmax, vmax);
    hw_.set_powered(true);
    hw_.set_voltage(v);
  }

  void status() {
    const std::int64_t counts = hw_.encoder_counts();
    const int mode = hw_.wheel_mode();
    send(cat_.encode(status_enc_, status_name_,
                     {{"EncoderPulseRate", pulse_rate_},
                      {"EncoderCount", static_cast<double>(((counts % 65536) + 65536) % 65536)},
                      {"MotorCurrent", hw_.current_a()},
                      {"WheelSetMode", mode},
                      {"FaultCmdTimeout", timed_out_ ? 1 : 0},
                      {"StatusCounter", status_counter_++ & 0x0F},
                      {"DriveState", timed_out_ ? 0 : 1}}));
  }

  static constexpr double kKp = 3.0;  // V per rad/s of error (the plant tests' loop)
  static constexpr double kKi = 30.0;  // V per rad of integrated error
  WheelHw hw_;
  // Per catalogue message (Catalogue::index_of): this node's command, the wheel-set
  // command, or neither; with the signals received() reads, resolved once.
  struct Heard {
    enum Kind : std::uint8_t { other, command, wheel_mode } kind = other;
    std::array<const can::Signal*, 3> signals{};
  };
  std::vector<Heard> heard_;
  std::string cmd_name_, status_name_;
  EncoderCache status_enc_;
  double target_rad_s_ = 0, ramped_ = 0, accel_limit_ = 20, integral_ = 0;
  double pulse_rate_ = 0, measured_rad_s_ = 0;
  bool enabled_ = false, timed_out_ = true;
  TimeNs last_cmd_ns_ = -1;
  std::int64_t last_counts_ = 0;
  std::uint8_t status_counter_ = 0;
};

// ------------------------------------------------------------------ inertial node 5

/// Samples the IMU every 5 ms. The first second (vehicle at rest) estimates the gyro and
/// accelerometer biases. Heading integrates the corrected gyro; body velocity comes from
/// the wheel encoders (least squares over the wheels heard, the gyro as third equation),
/// and the pose integrates it. Slip, two indicators, judged with all four encoders:
///  - inertial: the accelerometer is integrated continuously (Coriolis term from the
///    encoder velocity) and the encoder velocity subtracted; without slip that
///    difference only wanders with the bias. Its change over a sliding 400 ms window
///    (each end the mean of 50 ms, against the encoders' 25 ms quantisation) is the
///    velocity the ground did not follow; above 0.01 m/s it is slip;
///  - kinematic: the least-squares residual of the four wheel rates (and the gyro)
///    against one rigid-body twist, mean over 50 ms; above 0.12 rad/s the wheels no
///    longer move together, as they do when some of them lose grip.
/// Either sets the slip flag (held 1.5 s); while slipping the pose integrates the
/// inertial velocity instead of the encoders'. Rough floor (IMU_MOTION RoughFloor): the
/// vibration of every sample against its limits, with the two slip indicators as the
/// encoder/IMU disagreement (bench/nodes/rough_detector.hpp); the wheel speed commands
/// heard on the bus restart its steady test.
/// On the normal wheels (every WHEELn_STATUS says WheelSetMode 1) the odometry is theirs:
/// a normal wheel rolls only forwards, so the encoders give the velocity along the body
/// (no Mecanum gains); the bumps the wheels are down for shake the accelerometer, so a
/// slip flag there does not hand the pose to the inertial velocity (the chassis' tilt on
/// the bumps puts g sin(tilt) into it: 0.1 m/s too fast within a second in rough-floor).
/// On the normal wheels the turns skid sideways where no encoder sees it, so the position
/// is also corrected from the laser against the map (InertialRules::laser_map_fix): each
/// LASER_OBSTACLES sector minimum is predicted from the pose of the scan's time by casting
/// the scanner's beams at the map's obstacles. A range that both show moves the position
/// along the prediction's gradient; an obstacle seen where the map puts none in that
/// sector, or missing where it puts one (the vehicle is past an obstacle's edge, or not
/// yet), moves it along the heading by the nearest shift that agrees.
class InertialNode final : public NodeFirmware {
 public:
  InertialNode(NodeConfig c, Scheduler& s, NodePort& p, const Catalogue& cat, ImuHw hw)
      : NodeFirmware(std::move(c), s, p, cat), hw_(std::move(hw)),
        j_(mecanum_jacobian(cfg_.vehicle.half_wheelbase_m, cfg_.vehicle.half_track_m,
                            cfg_.vehicle.wheel_radius_m)) {
    pose_ = cfg_.home;
    // What received() does with each catalogue message, by name once, not per frame heard.
    heard_.reserve(cat.db().messages.size());
    for (const can::Message& m : cat.db().messages) {
      Heard& h = heard_.emplace_back();
      const std::string& n = m.name;
      if (n.size() == 13 && n.starts_with("WHEEL") && n.ends_with("_STATUS")) {
        h = {Heard::status, n[5] - '1', {cat.resolve(m, "EncoderPulseRate"), cat.resolve(m, "WheelSetMode")}};
      } else if (n.size() == 10 && n.starts_with("WHEEL") && n.ends_with("_CMD")) {
        h = {Heard::command, n[5] - '1', {cat.resolve(m, agv_names::kTargetSpeed)}};
      } else if (n == "LASER_OBSTACLES") {
        h = {Heard::laser, 0, {cat.resolve(m, "LaserValid"), cat.resolve(m, "Sector1Distance"),
                               cat.resolve(m, "Sector2Distance"), cat.resolve(m, "Sector3Distance"),
                               cat.resolve(m, "Sector4Distance"), cat.resolve(m, "Sector5Distance")}};
      }
    }
  }

 protected:
  void start_tasks() override {
    calib_until_ns_ = now() + 1'000'000'000;
    every(kSampleNs, now() + 700'000, [this] { sample(); });
    every(25 * kMs, now() + 4 * kMs, [this] { send_motion(); });
    every(100 * kMs, now() + 8 * kMs, [this] { send_velocity(); });
    every(200 * kMs, now() + 12 * kMs, [this] { send_pose(); });
  }
  void received(const Decoded& d, TimeNs t) override {
    const Heard& h = heard_[cat_.index_of(*d.message)];
    const auto& sig = h.signals;
    if (h.kind == Heard::status) {  // WHEELn_STATUS
      const int w = h.wheel;
      if (w < 0 || w > 3) return;
      wheel_rate_[static_cast<std::size_t>(w)] =
          d.get(sig[0], "EncoderPulseRate") / cfg_.vehicle.counts_per_wheel_rad();
      wheel_ns_[static_cast<std::size_t>(w)] = t;
      wheel_mode_[static_cast<std::size_t>(w)] = static_cast<int>(std::lround(d.get(sig[1], "WheelSetMode")));
      normal_wheels_ = cfg_.inertial.wheel_set_odometry &&
                       std::all_of(wheel_mode_.begin(), wheel_mode_.end(), [](int m) { return m == 1; });
    } else if (h.kind == Heard::command) {  // WHEELn_CMD
      const int w = h.wheel;
      if (w < 0 || w > 3 || !cfg_.inertial.steady_restart_on_commands) return;
      rough_.commanded(t, static_cast<std::size_t>(w), d.get(sig[0], agv_names::kTargetSpeed) * cfg_.vehicle.wheel_radius_m);
    } else if (h.kind == Heard::laser) {  // LASER_OBSTACLES
      if (!cfg_.inertial.laser_map_fix || !normal_wheels_ || !calibrated_ || d.get(sig[0], "LaserValid") < 0.5) return;
      laser_fix({d.get(sig[1], "Sector1Distance"), d.get(sig[2], "Sector2Distance"), d.get(sig[3], "Sector3Distance"),
                 d.get(sig[4], "Sector4Distance"), d.get(sig[5], "Sector5Distance")});
    }
  }
  bool local_io_ok() const override { return imu_ok_; }

 private:
  // Per catalogue message (Catalogue::index_of): a wheel's status or command (`wheel`:
  // the digit after WHEEL, less one), the laser's obstacles, or none of them; with the
  // signals received() reads, resolved once.
  struct Heard {
    enum Kind : std::uint8_t { other, status, command, laser } kind = other;
    int wheel = -1;
    std::array<const can::Signal*, 6> signals{};
  };
  std::vector<Heard> heard_;
  static constexpr TimeNs kSampleNs = 5 * kMs;

  void sample() {
    const double dt = static_cast<double>(kSampleNs) * 1e-9;
    const ImuReading r = hw_.read();
    imu_ok_ = r.ok;
    if (!r.ok) return;
    if (now() < calib_until_ns_) {
      sum_gz_ += r.gyro_z_rad_s;
      sum_ax_ += r.accel_x_m_s2;
      sum_ay_ += r.accel_y_m_s2;
      ++calib_n_;
      return;
    }
    if (!calibrated_) {
      calibrated_ = true;
      bias_gz_ = calib_n_ ? sum_gz_ / calib_n_ : 0;
      bias_ax_ = calib_n_ ? sum_ax_ / calib_n_ : 0;
      bias_ay_ = calib_n_ ? sum_ay_ / calib_n_ : 0;
    }
    const double gz = r.gyro_z_rad_s - bias_gz_;
    const double ax = r.accel_x_m_s2 - bias_ax_, ay = r.accel_y_m_s2 - bias_ay_;
    yaw_rate_ = gz;
    ax_ = ax;
    ay_ = ay;
    pose_.yaw_rad += gz * dt;

    // Encoder velocity: least squares over fresh wheel rates, gyro rate as a constraint.
    Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
    Eigen::Vector3d atb = Eigen::Vector3d::Zero();
    int wheels = 0;
    for (int w = 0; w < 4; ++w) {
      if (wheel_ns_[static_cast<std::size_t>(w)] < 0 ||
          now() - wheel_ns_[static_cast<std::size_t>(w)] > 60 * kMs) {
        continue;
      }
      Eigen::Vector3d row = j_.row(w).transpose();
      if (normal_wheels_) row.y() = 0;  // a normal wheel rolls forwards only
      ata += row * row.transpose();
      atb += row * wheel_rate_[static_cast<std::size_t>(w)];
      ++wheels;
    }
    // With two wheels left (1+4 or 2+3) one direction is not observed by the encoders; a
    // small ridge term gives it the minimum-norm value (the vehicle moves in the healthy
    // rows' span, as the degraded kinematics say).
    ata += 1e-3 * Eigen::Matrix3d::Identity();
    constexpr double kGyroWeight = 100.0;
    ata(2, 2) += kGyroWeight * kGyroWeight;
    atb(2) += kGyroWeight * kGyroWeight * gz;
    enc_valid_ = wheels >= 2;
    all_wheels_ = wheels == 4;
    if (enc_valid_) {
      // The calibration gains correct the rollers' sideways creep with all four wheels
      // driving (docs/bench.md); with two, the vehicle moves along their clean direction
      // and the gains would bias it: on the diagonal of wheels 1+4 by 2.2 % along the
      // track and 1.3 degrees across it (0.47 m over the 17 m route).
      const Eigen::Vector3d tw = ata.ldlt().solve(atb);
      const bool gains = all_wheels_ && !normal_wheels_;  // the gains are the rollers' creep
      enc_vx_ = tw.x() * (gains ? cfg_.vehicle.odometry_gain_x : 1.0);
      enc_vy_ = tw.y() * (gains ? cfg_.vehicle.odometry_gain_y : 1.0);
    }
    // Inertial velocity in the rotating body frame: dv/dt = a - omega x v.
    imu_vx_ += (ax + gz * imu_vy_) * dt;
    imu_vy_ += (ay - gz * imu_vx_) * dt;
    const bool disagree = judge_slip(ax, ay, gz, wheels);
    rough_.sample(now(), r.accel_z_m_s2, r.gyro_x_rad_s, r.gyro_y_rad_s, enc_vx_, enc_vy_, disagree);
    // On the normal wheels the encoders stay the truth along the body (class comment).
    const bool slip = now() < slip_until_ns_ && !normal_wheels_;
    if (!slip && enc_valid_) {  // no slip: the encoders are the truth
      imu_vx_ = enc_vx_;
      imu_vy_ = enc_vy_;
    }
    vx_ = slip || !enc_valid_ ? imu_vx_ : enc_vx_;
    vy_ = slip || !enc_valid_ ? imu_vy_ : enc_vy_;
    const double c = std::cos(pose_.yaw_rad), s = std::sin(pose_.yaw_rad);
    pose_.x_m += (c * vx_ - s * vy_) * dt;
    pose_.y_m += (s * vx_ + c * vy_) * dt;
    pose_hist_[pose_n_++ % kPoseHist] = pose_;
  }

  /// The laser's sector minimum of sector `s` (36 degrees each, from the right) as the map
  /// predicts it from pose `p`: the scanner's 1-degree beams against the obstacles;
  /// kLaserReachM when none is within reach.
  double predicted_sector_m(const Pose2& p, int s) const {
    const double c = std::cos(p.yaw_rad), sn = std::sin(p.yaw_rad);
    const double ox = p.x_m + c * kLaserXM, oy = p.y_m + sn * kLaserXM;
    double best = kLaserReachM;
    const int last = s < 4 ? 36 * s + 35 : 180;
    for (int b = 36 * s; b <= last; ++b) {
      const double a = p.yaw_rad + (b - 90) * kPi / 180.0;
      const double dir[2] = {std::cos(a), std::sin(a)};
      for (const Rect& r : cfg_.world.obstacles) {
        // Slab test: where the beam enters the rectangle.
        const double lo[2] = {r.x_m - ox, r.y_m - oy}, hi[2] = {r.x_m + r.w_m - ox, r.y_m + r.h_m - oy};
        double t0 = 0, t1 = best;
        bool hit = true;
        for (int k = 0; k < 2 && hit; ++k) {
          if (std::abs(dir[k]) < 1e-12) {
            hit = lo[k] <= 0 && hi[k] >= 0;
            continue;
          }
          double ta = lo[k] / dir[k], tb = hi[k] / dir[k];
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta);
          t1 = std::min(t1, tb);
          hit = t0 <= t1;
        }
        if (hit && t0 > 0) best = std::min(best, t0);
      }
    }
    return best;
  }

  /// Corrects the position from the laser's sector minima against the map (class
  /// comment). The sectors come from a scan about kLaserAgeNs old, so the prediction uses
  /// the pose of then and the correction moves the pose of now.
  void laser_fix(const std::array<double, 5>& measured) {
    if (std::abs(yaw_rate_) > kLaserMaxYawRate) return;
    const std::size_t back = static_cast<std::size_t>(kLaserAgeNs / kSampleNs);
    if (pose_n_ < back + 1) return;
    const Pose2 then = pose_hist_[(pose_n_ - 1 - back) % kPoseHist];
    double dx = 0, dy = 0;
    for (int s = 0; s < 5; ++s) {
      const double m = std::min(measured[static_cast<std::size_t>(s)], kLaserReachM);
      const double p = predicted_sector_m(then, s);
      const bool echo = m < kLaserReachM, predicted = p < kLaserReachM;
      if (echo && predicted) {
        // A range: along the prediction's gradient, if the difference is the obstacle's.
        if (std::abs(m - p) > kLaserGateM) continue;
        constexpr double kStep = 0.01;
        Pose2 qx = then, qy = then;
        qx.x_m += kStep;
        qy.y_m += kStep;
        const double gx = (predicted_sector_m(qx, s) - p) / kStep, gy = (predicted_sector_m(qy, s) - p) / kStep;
        const double g2 = gx * gx + gy * gy;
        if (g2 < 0.25 || g2 > 4.0) continue;  // not observed, or the minimum jumps (an edge)
        dx += (m - p) * gx / g2;
        dy += (m - p) * gy / g2;
      } else if (echo != predicted) {
        // An edge: the obstacle seen where the map has none in the sector, or the other
        // way round; the nearest shift along the heading (within the gate) that agrees.
        const double c = std::cos(then.yaw_rad), sn = std::sin(then.yaw_rad);
        for (double k = 0.02; k <= kLaserGateM + 1e-9; k += 0.02) {
          bool found = false;
          for (double sign : {-1.0, 1.0}) {
            Pose2 q = then;
            q.x_m += sign * k * c;
            q.y_m += sign * k * sn;
            const double pq = predicted_sector_m(q, s);
            if ((pq < kLaserReachM) == echo && (!echo || std::abs(pq - m) <= kLaserGateM)) {
              dx += sign * k * c;
              dy += sign * k * sn;
              found = true;
              break;
            }
          }
          if (found) break;
        }
      }
    }
    pose_.x_m += kLaserGain * dx;
    pose_.y_m += kLaserGain * dy;
  }

  /// The two slip indicators (class comment), every sample; true while either is above
  /// its threshold in this sample.
  bool judge_slip(double ax, double ay, double gz, int wheels) {
    const double dt = static_cast<double>(kSampleNs) * 1e-9;
    // Inertial innovation: integral of the acceleration minus the encoder velocity.
    acc_int_x_ += (ax + gz * enc_vy_) * dt;
    acc_int_y_ += (ay - gz * enc_vx_) * dt;
    const std::size_t k = ring_pos_ % kRing;
    innov_x_[k] = acc_int_x_ - enc_vx_;
    innov_y_[k] = acc_int_y_ - enc_vy_;
    encv_x_[k] = enc_vx_;
    encv_y_[k] = enc_vy_;
    // Rigid-body residual of the four wheel rates (with the gyro row), rad/s.
    double res = 0;
    if (wheels == 4) {
      Eigen::Matrix<double, 5, 3> a;
      Eigen::Matrix<double, 5, 1> b;
      a.topRows<4>() = j_;
      a.row(4) << 0, 0, kGyroRowWeight;
      for (int w = 0; w < 4; ++w) b(w) = wheel_rate_[static_cast<std::size_t>(w)];
      b(4) = kGyroRowWeight * gz;
      const Eigen::Vector3d tw = (a.transpose() * a).ldlt().solve(a.transpose() * b);
      res = (a * tw - b).head<4>().norm() / 2.0;  // RMS over the four wheels
    }
    residual_[k] = res;
    ++ring_pos_;
    if (wheels != 4) {
      full_since_ = -1;
      return false;
    }
    if (full_since_ < 0) full_since_ = static_cast<std::int64_t>(ring_pos_) - 1;
    const auto have = static_cast<std::int64_t>(ring_pos_) - full_since_;
    double res_mean = 0;
    if (have >= static_cast<std::int64_t>(kEnd)) {
      for (std::size_t i = 0; i < kEnd; ++i) res_mean += residual_[(ring_pos_ - 1 - i) % kRing];
      res_mean /= static_cast<double>(kEnd);
    }
    double slip_v = 0;
    if (have >= static_cast<std::int64_t>(kRing)) {
      double nx = 0, ny = 0;  // newest minus oldest 50 ms of the window
      double ex = 0, ey = 0;
      for (std::size_t i = 0; i < kEnd; ++i) {
        const std::size_t n = (ring_pos_ - 1 - i) % kRing, o = (ring_pos_ + i) % kRing;
        nx += innov_x_[n] - innov_x_[o];
        ny += innov_y_[n] - innov_y_[o];
        ex += encv_x_[n] - encv_x_[o];
        ey += encv_y_[n] - encv_y_[o];
      }
      // Judged only while the wheels hold their speed, from kSettleNs after they last
      // changed it: while they speed up or slow down, and while the body catches up with
      // them, the encoders' report delay and the rollers' creep under load alone exceed
      // the threshold (the kinematic indicator still watches those phases).
      if (std::hypot(ex, ey) / static_cast<double>(kEnd) >= kSteadyWheelsM_s) {
        steady_from_ns_ = now() + kSettleNs;
      }
      if (now() >= steady_from_ns_) slip_v = std::hypot(nx, ny) / static_cast<double>(kEnd);
    }
    slip_speed_ = slip_v;
    if (now() < steady_from_ns_) res_mean = 0;  // creep under manoeuvres: see above
    if (slip_v > kSlipSpeedThresholdM_s || res_mean > kResidualThresholdRad_s) {
      slip_until_ns_ = now() + 1'500'000'000;
      return true;
    }
    return false;
  }

  bool valid() const { return imu_ok_ && calibrated_; }

  void send_motion() {
    send(cat_.encode(motion_enc_, "IMU_MOTION", {{"AccelX", -ay_},  // catalogue x' = right
                                    {"AccelY", ax_},   // catalogue y' = forward
                                    {"YawRate", yaw_rate_},
                                    {"Heading", wrap_2pi(pose_.yaw_rad)},
                                    {"SlipDetected", now() < slip_until_ns_ ? 1 : 0},
                                    {"ImuValid", valid() ? 1 : 0},
                                    {"RoughFloor", valid() && rough_.rough() ? 1 : 0}}));
  }
  void send_velocity() {
    send(cat_.encode(velocity_enc_, "IMU_VELOCITY", {{"VelocityX", -vy_},
                                      {"VelocityY", vx_},
                                      {"SlipSpeed", slip_speed_},
                                      {"EncoderVelocityValid", all_wheels_ ? 1 : 0},
                                      {"ImuCounter", counter_++}}));
  }
  void send_pose() {
    send(cat_.encode(pose_enc_, "MAP_POSE", {{"PoseX", pose_.x_m},
                                  {"PoseY", pose_.y_m},
                                  {"PoseHeading", wrap_2pi(pose_.yaw_rad)},
                                  {"PoseValid", valid() ? 1 : 0},
                                  {"PoseCounter", pose_counter_++}}));
  }

  static constexpr double kSlipSpeedThresholdM_s = 0.01;
  static constexpr double kResidualThresholdRad_s = 0.12;
  static constexpr double kSteadyWheelsM_s = 0.01;  // encoder velocity change over the window
  static constexpr TimeNs kSettleNs = 400 * kMs;
  static constexpr double kGyroRowWeight = 10.0;  // gyro rate against wheel rates [rad/s per rad/s]
  static constexpr std::size_t kRing = 80;      // 400 ms of samples
  static constexpr std::size_t kEnd = 10;       // 50 ms averaged at each end
  // The laser's map fix (laser_fix): the scanner's place on the body (the plant's
  // default), the reach within which the map is compared, the largest difference taken
  // for the map's obstacle (and the largest shift an edge is searched over), the share
  // of the summed differences taken per LASER_OBSTACLES (every 50 ms), the yaw rate
  // above which it waits, and the scan's age when its sectors arrive (a telegram of 181
  // values at 38400 Bd takes 97 ms, then up to 50 ms to the next message).
  static constexpr double kLaserXM = 0.42;
  static constexpr double kLaserReachM = 8.0;
  static constexpr double kLaserGateM = 0.4;
  static constexpr double kLaserGain = 0.3;
  static constexpr double kLaserMaxYawRate = 0.3;
  static constexpr TimeNs kLaserAgeNs = 130 * kMs;
  static constexpr std::size_t kPoseHist = 64;  // 320 ms of poses
  ImuHw hw_;
  EncoderCache motion_enc_, velocity_enc_, pose_enc_;
  WheelJacobian j_;
  RoughDetector rough_;
  Pose2 pose_;
  TimeNs calib_until_ns_ = 0;
  bool calibrated_ = false, imu_ok_ = false, enc_valid_ = false, all_wheels_ = false;
  double sum_gz_ = 0, sum_ax_ = 0, sum_ay_ = 0;
  int calib_n_ = 0;
  double bias_gz_ = 0, bias_ax_ = 0, bias_ay_ = 0;
  double yaw_rate_ = 0, ax_ = 0, ay_ = 0;
  std::array<double, 4> wheel_rate_{};
  std::array<TimeNs, 4> wheel_ns_{-1, -1, -1, -1};
  std::array<int, 4> wheel_mode_{};  // WheelSetMode heard: 0 Mecanum, 1 normal, 2 switching
  bool normal_wheels_ = false;       // all four report the normal wheels down
  double enc_vx_ = 0, enc_vy_ = 0, imu_vx_ = 0, imu_vy_ = 0, vx_ = 0, vy_ = 0;
  double acc_int_x_ = 0, acc_int_y_ = 0;
  std::array<double, kRing> innov_x_{}, innov_y_{}, encv_x_{}, encv_y_{}, residual_{};
  std::size_t ring_pos_ = 0;
  std::int64_t full_since_ = -1;  // ring position where four fresh wheels began
  TimeNs steady_from_ns_ = 0;     // the inertial indicator is judged from here on
  double slip_speed_ = 0;
  TimeNs slip_until_ns_ = 0;
  std::uint8_t counter_ = 0, pose_counter_ = 0;
  std::array<Pose2, kPoseHist> pose_hist_{};
  std::size_t pose_n_ = 0;
};

// ------------------------------------------------------------------ laser node 6

/// Talks to the LMS291 over its serial line as the common drivers do: switch the baud
/// rate (the scanner powers up at 9600), set angle and resolution (0x3B), start
/// continuous output (0x20 0x24), each step waiting for its reply and retried after 1 s.
/// Every 5 ms it reads the UART and feeds the telegram parser; each measured-value
/// telegram becomes five 36-degree sector minima, sent every 50 ms.
class LaserNode final : public NodeFirmware {
 public:
  LaserNode(NodeConfig c, Scheduler& s, NodePort& p, const Catalogue& cat, LaserHw hw)
      : NodeFirmware(std::move(c), s, p, cat), hw_(std::move(hw)) {
    sectors_.fill(20.47);
  }

 protected:
  void start_tasks() override {
    every(5 * kMs, now() + 5 * kMs, [this] { poll(); });
    every(50 * kMs, now() + 6 * kMs, [this] { send_obstacles(); });
  }
  void crashed_hook() override {
    stage_ = Stage::idle;  // a rebooted node re-runs the start-up dialogue
  }
  bool local_io_ok() const override { return scan_fresh(); }

 private:
  enum class Stage { idle, baud, variant, start, streaming };

  bool scan_fresh() const { return last_scan_ns_ >= 0 && now() - last_scan_ns_ < 300 * kMs; }

  void request(std::uint8_t cmd, std::vector<std::uint8_t> data) {
    hw_.write(now(), lms::make_frame(lms::kHostAddress, cmd, data, std::nullopt));
    sent_ns_ = now();
  }

  void advance_dialogue() {
    switch (stage_) {
      case Stage::idle:
        if (cfg_.laser_baud != 9600) {
          std::uint8_t code = lms::kBaud38400;
          if (cfg_.laser_baud == 19200) code = lms::kBaud19200;
          if (cfg_.laser_baud == 500000) code = lms::kBaud500k;
          request(lms::kCmdMode, {code});
          stage_ = Stage::baud;
        } else {
          send_variant();
        }
        break;
      case Stage::baud:
        send_variant();
        break;
      case Stage::variant:
        request(lms::kCmdMode, {lms::kModeContinuous});
        stage_ = Stage::start;
        break;
      case Stage::start:
        stage_ = Stage::streaming;
        break;
      case Stage::streaming:
        break;
    }
  }
  void send_variant() {
    const auto a = static_cast<std::uint16_t>(cfg_.laser_angle_deg);
    const auto r = static_cast<std::uint16_t>(cfg_.laser_resolution_cdeg);
    request(lms::kCmdVariant, {static_cast<std::uint8_t>(a & 0xFF), static_cast<std::uint8_t>(a >> 8),
                               static_cast<std::uint8_t>(r & 0xFF), static_cast<std::uint8_t>(r >> 8)});
    stage_ = Stage::variant;
  }

  void poll() {
    if (stage_ == Stage::idle) advance_dialogue();
    hw_.read(now(), bytes_);
    telegrams_.clear();
    parser_.feed(bytes_, telegrams_);
    for (const lms::Telegram& t : telegrams_) {
      if (t.command == 0xA0 || t.command == 0xBB) {
        if (stage_ != Stage::streaming) advance_dialogue();
      } else if (t.command == 0xB0) {
        if (stage_ != Stage::streaming) stage_ = Stage::streaming;
        scan(t);
      }
    }
    // No reply within 1 s: start the dialogue again (the scanner may have rebooted).
    if (stage_ != Stage::streaming && now() - sent_ns_ > 1'000'000'000) stage_ = Stage::idle;
    if (stage_ == Stage::streaming && last_scan_ns_ >= 0 && now() - last_scan_ns_ > 2'000'000'000) {
      stage_ = Stage::idle;
    }
  }

  void scan(const lms::Telegram& t) {
    const auto mv = lms::decode_measured_values(t);
    if (!mv || mv->values.empty()) return;
    const double unit = mv->unit == lms::Unit::mm ? 0.001 : 0.01;
    const double start = 90.0 - cfg_.laser_angle_deg / 2.0;
    const double step = cfg_.laser_resolution_cdeg / 100.0;
    std::array<double, 5> s{};
    s.fill(20.47);
    for (std::size_t i = 0; i < mv->values.size(); ++i) {
      const std::uint16_t v = mv->values[i] & lms::kDistanceMask;
      if (v >= lms::kValueOverflow) continue;  // overflow, dazzle, invalid: no echo
      const double angle = start + step * static_cast<double>(i);
      const int sector = std::clamp(static_cast<int>(angle / 36.0), 0, 4);
      s[static_cast<std::size_t>(sector)] = std::min(s[static_cast<std::size_t>(sector)], v * unit);
    }
    sectors_ = s;
    last_scan_ns_ = now();
    ++scans_;
  }

  void send_obstacles() {
    send(cat_.encode(obstacles_enc_, "LASER_OBSTACLES", {{"Sector1Distance", sectors_[0]},
                                         {"Sector2Distance", sectors_[1]},
                                         {"Sector3Distance", sectors_[2]},
                                         {"Sector4Distance", sectors_[3]},
                                         {"Sector5Distance", sectors_[4]},
                                         {"ScanCounter", static_cast<double>(scans_ & 0xFF)},
                                         {"LaserValid", scan_fresh() ? 1 : 0}}));
  }

  LaserHw hw_;
  EncoderCache obstacles_enc_;
  lms::TelegramParser parser_;
  std::vector<std::uint8_t> bytes_;        // the UART's bytes of one poll (reused)
  std::vector<lms::Telegram> telegrams_;   // the telegrams they complete (reused)
  Stage stage_ = Stage::idle;
  TimeNs sent_ns_ = 0;
  TimeNs last_scan_ns_ = -1;
  std::array<double, 5> sectors_{};
  std::uint64_t scans_ = 0;
};

// ------------------------------------------------------------------ RF wire and battery, node 7

class RfBatteryNode final : public NodeFirmware {
 public:
  RfBatteryNode(NodeConfig c, Scheduler& s, NodePort& p, const Catalogue& cat, RfBatteryHw hw)
      : NodeFirmware(std::move(c), s, p, cat), hw_(std::move(hw)) {}

 protected:
  void start_tasks() override {
    every(50 * kMs, now() + 7 * kMs, [this] { send_rf(); });
    every(500 * kMs, now() + 9 * kMs, [this] { send_battery(); });
  }

 private:
  void send_rf() {
    const RfReadingHw r = hw_.read_rf();
    send(cat_.encode(rf_enc_, "RFWIRE_GUIDE", {{"LateralOffset", -r.offset_left_m},  // + = right
                                      {"WireHeadingError", r.heading_rad},
                                      {"SignalStrength", r.strength_pct},
                                      {"OnWire", r.ok && r.on_wire ? 1 : 0},
                                      {"AtCharger", r.ok && r.at_charger ? 1 : 0},
                                      {"RfCounter", rf_counter_++}}));
  }
  void send_battery() {
    const std::optional<double> v = hw_.battery_no_load_v();
    if (!v) return;  // a failed battery sensor sends nothing
    send(cat_.encode(battery_enc_, "BATTERY_STATUS", {{"NoLoadVoltage", *v},
                                        {"StateOfCharge", 100.0 * hw_.battery_soc()},
                                        {"BatteryLow", *v < cfg_.low_battery_v ? 1 : 0},
                                        {"BatteryCritical", *v < cfg_.low_battery_v - 1.0 ? 1 : 0},
                                        {"Charging", 0},
                                        {"MeasurementAge", 0},
                                        {"BatteryCounter", battery_counter_++}}));
  }

  RfBatteryHw hw_;
  EncoderCache rf_enc_, battery_enc_;
  std::uint8_t rf_counter_ = 0, battery_counter_ = 0;
};

// ------------------------------------------------------------------ ultrasonic node 8

class UltrasonicNode final : public NodeFirmware {
 public:
  UltrasonicNode(NodeConfig c, Scheduler& s, NodePort& p, const Catalogue& cat, UltrasonicHw hw)
      : NodeFirmware(std::move(c), s, p, cat), hw_(std::move(hw)) {}

 protected:
  void start_tasks() override {
    every(50 * kMs, now() + 11 * kMs, [this] { measure(); });
  }
  bool local_io_ok() const override { return ok_; }

 private:
  void measure() {
    const UltrasonicReadingHw r = hw_.read();
    ok_ = r.ok;
    auto clampr = [](double m) { return std::isfinite(m) ? std::min(m, 8.19) : 8.19; };
    send(cat_.encode(range_enc_, "ULTRASONIC_RANGE", {{"RangeFront", clampr(r.range_m[0])},
                                          {"RangeLeft", clampr(r.range_m[1])},
                                          {"RangeRight", clampr(r.range_m[2])},
                                          {"RangeRear", clampr(r.range_m[3])},
                                          {"UltrasonicCounter", counter_++},
                                          {"UltrasonicValid", r.ok ? 1 : 0}}));
  }
  UltrasonicHw hw_;
  EncoderCache range_enc_;
  bool ok_ = false;
  std::uint8_t counter_ = 0;
};

}  // namespace

std::unique_ptr<NodeFirmware> make_firmware(NodeConfig config, Scheduler& scheduler,
                                            NodePort& port, const Catalogue& cat,
                                            NodeHardware hw) {
  switch (config.node) {
    case 1: case 2: case 3: case 4:
      return std::make_unique<WheelNode>(std::move(config), scheduler, port, cat, std::move(hw.wheel));
    case 5:
      return std::make_unique<InertialNode>(std::move(config), scheduler, port, cat, std::move(hw.imu));
    case 6:
      return std::make_unique<LaserNode>(std::move(config), scheduler, port, cat, std::move(hw.laser));
    case 7:
      return std::make_unique<RfBatteryNode>(std::move(config), scheduler, port, cat, std::move(hw.rf));
    case 8:
      return std::make_unique<UltrasonicNode>(std::move(config), scheduler, port, cat,
                                              std::move(hw.ultrasonic));
    default:
      throw std::invalid_argument(fmt::format("no firmware for node {}", config.node));
  }
}

}  // namespace hil::bench
