// The criterion slip_detected (bench/campaign/criteria/criterion.hpp).
#include "bench/campaign/criteria/criterion.hpp"

#include <fmt/format.h>

namespace hil::bench::criteria {

namespace {

void evaluate(const RunView& v, const double& limit, std::vector<Judgement>& out) {
  TimeNs detected = -1;
  if (v.patch_entry_ns >= 0) {
    for (TimeNs t : v.trace.slip_times_) {
      if (t >= v.patch_entry_ns) {
        detected = t;
        break;
      }
    }
  }
  const double dt = detected >= 0 ? to_s(detected - v.patch_entry_ns) : kInf;
  const bool ok = detected >= 0 && dt <= limit;
  using agv_names::kImuMotion, agv_names::kSlipDetected;
  out.push_back(judge(
      "slip_detected", ok, dt, limit, "s",
      v.patch_entry_ns < 0 ? "the vehicle never entered a low-friction patch"
      : detected < 0
          ? fmt::format("entered the patch at {:.2f} s; no {} on the bus", to_s(v.patch_entry_ns), kSlipDetected)
          : fmt::format("entered the patch at {:.2f} s; {} {}=1 at {:.2f} s", to_s(v.patch_entry_ns), kImuMotion,
                        kSlipDetected, to_s(detected))));
}

std::optional<double> read(ReadContext& ctx, const YAML::Node& value, const std::string& path, const double*) {
  return setting::number(ctx, value, path, 0.001, 1e6);
}
std::string describe(const double& s) { return setting::text(s); }

const Unit<double> unit{"slip_detected_within_s", "slip_detected", {true, true, false, false},
                     "seconds: from entering a low-friction patch to IMU_MOTION SlipDetected=1 on the bus.",
    {read, evaluate, describe}};

}  // namespace

extern const Criterion& slip_detected;
const Criterion& slip_detected = unit;

}  // namespace hil::bench::criteria
