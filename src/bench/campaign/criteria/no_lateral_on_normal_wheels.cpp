// The criterion no_lateral_on_normal_wheels (bench/campaign/criteria/criterion.hpp).
#include "bench/campaign/criteria/criterion.hpp"

#include <array>
#include <cmath>

#include <fmt/format.h>

namespace hil::bench::criteria {

namespace {

// Sideways speed that four commanded wheel rates ask for on the Mecanum kinematics (the
// least-squares body twist of docs/plant.md: r w_n = vx + sigma_n vy + ..., with sigma
// -1, +1, +1, -1 for wheels 1..4): vy = r / 4 * sum sigma_n w_n.
constexpr std::array<double, 4> kSigma{-1, 1, 1, -1};
constexpr double kLimitM_s = 0.01;
// The supervisor sends the four commands of one decision together (every 25 ms); a set
// is four commands, one per wheel, all after the last WHEEL_MODE_CMD and within this.
constexpr TimeNs kSetSpanNs = 10 * kMs;

void evaluate(const RunView& v, const bool& /*on*/, std::vector<Judgement>& out) {
  const double r = v.plant.config().vehicle.kinematics.wheel_radius_m;
  std::array<double, 4> rate{};
  std::array<TimeNs, 4> at{-1, -1, -1, -1};
  bool normal = false;
  TimeNs mode_at = -1;
  std::size_t m = 0;  // next WHEEL_MODE_CMD
  const auto& modes = v.trace.wheel_mode_cmds_;
  std::uint64_t judged = 0;
  double worst = 0.0;
  TimeNs worst_at = -1;
  for (const auto& cmd : v.trace.wheel_cmds_) {
    while (m < modes.size() && modes[m].t_ns <= cmd.t_ns) {
      mode_at = modes[m].t_ns;
      normal = modes[m++].normal;
    }
    rate[static_cast<std::size_t>(cmd.wheel)] = cmd.rate_rad_s;
    at[static_cast<std::size_t>(cmd.wheel)] = cmd.t_ns;
    if (!normal) continue;
    bool whole = true;  // four commands of one decision, all under the normal wheels
    for (const TimeNs a : at) whole = whole && a > mode_at && cmd.t_ns - a <= kSetSpanNs;
    if (!whole) continue;
    double vy = 0;
    for (std::size_t n = 0; n < 4; ++n) vy += kSigma[n] * rate[n];
    vy = std::abs(vy * r / 4);
    ++judged;
    if (vy > worst) {
      worst = vy;
      worst_at = cmd.t_ns;
    }
  }
  using agv_names::kWheelModeCmd;
  if (judged == 0) {
    out.push_back(judge("no_lateral_on_normal_wheels", false, kInf, kLimitM_s, "m/s",
                        fmt::format("no set of four wheel commands while {} asked for the normal wheels",
                                    kWheelModeCmd)));
    return;
  }
  out.push_back(judge("no_lateral_on_normal_wheels", worst <= kLimitM_s, worst, kLimitM_s, "m/s",
                      worst_at < 0 ? fmt::format("{} command sets on normal wheels, none sideways", judged)
                                   : fmt::format("{} command sets on normal wheels; the most sideways at {:.2f} s",
                                                 judged, to_s(worst_at))));
}

std::optional<bool> read(ReadContext& ctx, const YAML::Node& value, const std::string& path, const bool* previous) {
  return setting::flag(ctx, value, path, previous);
}
std::string describe(const bool& s) { return setting::text(s); }

const Unit<bool> unit{"no_lateral_on_normal_wheels", "no_lateral_on_normal_wheels", {true, false, true, false},
    "`true`: while WHEEL_MODE_CMD asks for the normal wheels, every set of four WHEELn_CMD rates (one decision, "
    "all four wheel nodes) asks for no sideways motion (Mecanum kinematics, at most 0.01 m/s); FAIL when no "
    "such set was sent.",
    {read, evaluate, describe}};

}  // namespace

extern const Criterion& no_lateral_on_normal_wheels;
const Criterion& no_lateral_on_normal_wheels = unit;

}  // namespace hil::bench::criteria
