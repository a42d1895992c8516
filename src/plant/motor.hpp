#pragma once
// DC motor with gearbox and a quadrature encoder on the motor shaft, as pure functions of
// state and input (state lives with the caller; parameters in SI units).
//
// Armature: L di/dt = V - R i - k_e w_m, torque k_t i, with w_m = N * wheel rate.
// step_motor integrates the current exactly over dt with the shaft rate held constant
// (the electrical time constant L/R is shorter than a 1 ms step, so explicit Euler would
// be unstable). The mechanical side (wheel inertia, traction) is integrated by the wheel.

#include <cstdint>

namespace hil::plant {

struct DcMotorParams {
  double resistance_ohm = 0.8;           // winding resistance R
  double inductance_h = 0.4e-3;          // L
  double torque_constant_nm_a = 0.06;    // k_t; equals the back-EMF constant k_e [V s/rad]
  double rotor_inertia_kg_m2 = 4e-5;     // J_m, reflected to the wheel as N^2 J_m
  double viscous_friction_nm_s = 2e-5;   // b_m at the motor shaft [N m per rad/s]
  double gear_ratio = 20.0;              // N: motor turns per wheel turn
};

struct DcMotorState {
  double current_a = 0.0;
};

/// Steady-state current for voltage `voltage_v` at motor shaft rate `shaft_rad_s`.
double motor_steady_current_a(const DcMotorParams& p, double voltage_v, double shaft_rad_s);

/// Advances the armature current by dt_s. `powered` false = open circuit (failed driver
/// or unpowered node): the current is zero and the shaft turns freely.
DcMotorState step_motor(const DcMotorParams& p, const DcMotorState& s, double voltage_v,
                        double shaft_rad_s, bool powered, double dt_s);

/// exp(-R dt / L): how much of the current's distance to its steady value is left after
/// dt_s (0 without inductance).
double motor_current_decay(const DcMotorParams& p, double dt_s);
/// step_motor with its decay over dt_s given (motor_current_decay(p, dt_s)), bit for bit
/// the same: the plant steps four motors every 1 ms sub-step with one dt, and the exp()
/// was 1 % of a campaign's instructions.
DcMotorState step_motor_with_decay(const DcMotorParams& p, const DcMotorState& s, double voltage_v,
                                   double shaft_rad_s, bool powered, double decay);

/// Torque at the wheel [N m] from the motor: N k_t i minus the reflected viscous loss.
double motor_wheel_torque_nm(const DcMotorParams& p, const DcMotorState& s,
                             double wheel_rad_s);

/// Inertia of the motor rotor seen at the wheel: N^2 J_m [kg m^2].
double reflected_rotor_inertia_kg_m2(const DcMotorParams& p);

/// Quadrature encoder on the motor shaft: counts every edge of both channels.
struct EncoderParams {
  double counts_per_rad = 500.0 * 4 / (2 * 3.14159265358979323846);  // h (500 lines x4)
};

struct EncoderState {
  double shaft_angle_rad = 0.0;  // accumulated motor-shaft angle since start
};

EncoderState step_encoder(const EncoderState& s, double shaft_rad_s, double dt_s);
/// Signed edge count the firmware reads: floor(angle * h). Counts only change by whole
/// edges, so a slowly turning shaft shows steps, as a real encoder does.
std::int64_t encoder_counts(const EncoderParams& p, const EncoderState& s);

}  // namespace hil::plant
