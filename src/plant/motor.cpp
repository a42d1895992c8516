#include "plant/motor.hpp"

#include <cmath>

namespace hil::plant {

double motor_steady_current_a(const DcMotorParams& p, double voltage_v, double shaft_rad_s) {
  return (voltage_v - p.torque_constant_nm_a * shaft_rad_s) / p.resistance_ohm;
}

DcMotorState step_motor(const DcMotorParams& p, const DcMotorState& s, double voltage_v,
                        double shaft_rad_s, bool powered, double dt_s) {
  return step_motor_with_decay(p, s, voltage_v, shaft_rad_s, powered, motor_current_decay(p, dt_s));
}

double motor_current_decay(const DcMotorParams& p, double dt_s) {
  return p.inductance_h <= 0.0 ? 0.0 : std::exp(-p.resistance_ohm * dt_s / p.inductance_h);
}

DcMotorState step_motor_with_decay(const DcMotorParams& p, const DcMotorState& s, double voltage_v,
                                   double shaft_rad_s, bool powered, double decay) {
  if (!powered) return DcMotorState{0.0};
  const double i_ss = motor_steady_current_a(p, voltage_v, shaft_rad_s);
  if (p.inductance_h <= 0.0) return DcMotorState{i_ss};
  return DcMotorState{i_ss + (s.current_a - i_ss) * decay};
}

double motor_wheel_torque_nm(const DcMotorParams& p, const DcMotorState& s,
                             double wheel_rad_s) {
  const double n = p.gear_ratio;
  return n * p.torque_constant_nm_a * s.current_a - n * n * p.viscous_friction_nm_s * wheel_rad_s;
}

double reflected_rotor_inertia_kg_m2(const DcMotorParams& p) {
  return p.gear_ratio * p.gear_ratio * p.rotor_inertia_kg_m2;
}

EncoderState step_encoder(const EncoderState& s, double shaft_rad_s, double dt_s) {
  return EncoderState{s.shaft_angle_rad + shaft_rad_s * dt_s};
}

std::int64_t encoder_counts(const EncoderParams& p, const EncoderState& s) {
  return static_cast<std::int64_t>(std::floor(s.shaft_angle_rad * p.counts_per_rad));
}

}  // namespace hil::plant
