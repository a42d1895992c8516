#include "plant/motor.hpp"

#include <cmath>

#include <gtest/gtest.h>

namespace hil::plant {
namespace {

TEST(Motor, CurrentSettlesToOhmsLawWithBackEmf) {
  DcMotorParams p;  // R 0.8 ohm, L 0.4 mH, k 0.06
  DcMotorState s;
  // Held shaft at 100 rad/s, 12 V: i = (12 - 0.06*100)/0.8 = 7.5 A.
  for (int k = 0; k < 20; ++k) s = step_motor(p, s, 12.0, 100.0, true, 1e-3);
  EXPECT_NEAR(s.current_a, 7.5, 1e-6);
  // One step from 0 A: i = 7.5 * (1 - exp(-R dt / L)) = 7.5 * (1 - exp(-2)).
  const DcMotorState one = step_motor(p, DcMotorState{}, 12.0, 100.0, true, 1e-3);
  EXPECT_NEAR(one.current_a, 7.5 * (1 - std::exp(-2.0)), 1e-12);
  // Unpowered: no current whatever the voltage.
  EXPECT_EQ(step_motor(p, s, 12.0, 0.0, false, 1e-3).current_a, 0.0);
  // Wheel torque: N k_t i - N^2 b w = 20*0.06*7.5 - 400*2e-5*5 = 9 - 0.04.
  EXPECT_NEAR(motor_wheel_torque_nm(p, s, 5.0), 9.0 - 0.04, 1e-6);
}

// The plant computes exp(-R dt / L) once per dt (motor_current_decay) and steps with it:
// the current is bit for bit that of step_motor, and the decay is the exponential's.
TEST(Motor, StepWithItsDecayGivenIsStepMotorBitForBit) {
  DcMotorParams p;
  EXPECT_EQ(motor_current_decay(p, 1e-3), std::exp(-p.resistance_ohm * 1e-3 / p.inductance_h));
  DcMotorState a, b;
  const double decay = motor_current_decay(p, 1e-3);
  for (int k = 0; k < 50; ++k) {
    const double volts = 24.0 * std::sin(0.3 * k), shaft = 40.0 * std::cos(0.2 * k);
    a = step_motor(p, a, volts, shaft, true, 1e-3);
    b = step_motor_with_decay(p, b, volts, shaft, true, decay);
    ASSERT_EQ(a.current_a, b.current_a) << k;
  }
  EXPECT_NE(a.current_a, 0.0);
  EXPECT_EQ(step_motor_with_decay(p, a, 12.0, 0.0, false, decay).current_a, 0.0);
  DcMotorParams no_inductance = p;
  no_inductance.inductance_h = 0;
  EXPECT_EQ(motor_current_decay(no_inductance, 1e-3), 0.0);
  EXPECT_EQ(step_motor_with_decay(no_inductance, a, 12.0, 100.0, true, 0.0).current_a,
            motor_steady_current_a(no_inductance, 12.0, 100.0));
}

TEST(Encoder, CountsWholeEdgesBothWays) {
  EncoderParams p{100.0};  // 100 counts per shaft radian
  EncoderState s;
  s = step_encoder(s, 2.0, 0.5);  // 1 rad -> 100 counts
  EXPECT_EQ(encoder_counts(p, s), 100);
  s = step_encoder(s, 0.001, 1.0);  // +0.001 rad = 0.1 count: no new edge
  EXPECT_EQ(encoder_counts(p, s), 100);
  s = step_encoder(s, -3.0, 1.0);  // back to -1.999 rad -> floor(-199.9) = -200
  EXPECT_EQ(encoder_counts(p, s), -200);
}

}  // namespace
}  // namespace hil::plant
