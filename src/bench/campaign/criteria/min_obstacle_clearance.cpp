// The criterion min_obstacle_clearance (bench/campaign/criteria/criterion.hpp).
#include "bench/campaign/criteria/criterion.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "bench/campaign/criteria/uncertainty.hpp"

namespace hil::bench::criteria {

namespace {

double point_rect_distance(double x, double y, const Rect& r) {
  const double dx = std::max({r.x_m - x, 0.0, x - (r.x_m + r.w_m)});
  const double dy = std::max({r.y_m - y, 0.0, y - (r.y_m + r.h_m)});
  return std::hypot(dx, dy);
}

/// Distance from the chassis footprint (sampled on its outline) to a rectangle; 0 inside.
double chassis_clearance(const plant::Pose2& p, double len, double wid, const Rect& r) {
  const double c = std::cos(p.yaw_rad), s = std::sin(p.yaw_rad);
  double best = kInf;
  constexpr int kN = 6;
  for (int i = 0; i <= kN; ++i) {
    const double u = -len / 2 + len * i / kN;
    for (double v : {-wid / 2, wid / 2}) {
      best = std::min(best, point_rect_distance(p.x_m + c * u - s * v, p.y_m + s * u + c * v, r));
    }
    const double v2 = -wid / 2 + wid * i / kN;
    for (double u2 : {-len / 2, len / 2}) {
      best = std::min(best, point_rect_distance(p.x_m + c * u2 - s * v2, p.y_m + s * u2 + c * v2, r));
    }
  }
  return best;
}

void evaluate(const RunView& v, const double& limit, std::vector<Judgement>& out) {
  const auto& ch = v.plant.config().vehicle.chassis;
  double best = kInf;
  double at = 0;
  for (const Truth& tr : v.truth) {
    for (const Rect& o : v.scenario.world.obstacles) {
      const double d = chassis_clearance({tr.x, tr.y, tr.yaw}, ch.length_m, ch.width_m, o);
      if (d < best) {
        best = d;
        at = to_s(tr.t_ns);
      }
    }
  }
  // U = the distance covered during the loop lag an outside node's host delay adds, at
  // the run's top speed (criteria/uncertainty.hpp).
  double vmax = 0;
  for (const Truth& tr : v.truth) vmax = std::max(vmax, tr.speed);
  const double u = v.any_outside() ? vmax * uncertainty::loop_lag_s(v.result.host) : 0.0;
  std::string evidence = fmt::format("closest approach of the chassis to an obstacle at {:.2f} s", at);
  if (u > 0) {
    evidence += fmt::format(" (U = top speed {} m/s x loop lag 2 x host delay max {} ms)", format_number(vmax),
                            format_number(v.result.host.delay_max_ms));
  }
  Judgement j = judge_at_least("min_obstacle_clearance", best, u, limit, "m", std::move(evidence));
  inconclusive_beyond_loop_lag(j, v);  // a loop lagged beyond the model cannot fail the firmware
  out.push_back(std::move(j));
}

std::optional<double> read(ReadContext& ctx, const YAML::Node& value, const std::string& path, const double*) {
  return setting::number(ctx, value, path, 0, 10);
}
std::string describe(const double& s) { return setting::text(s); }

const Unit<double> unit{"min_obstacle_clearance_m", "min_obstacle_clearance", {false, true, true, false},
                     "metres: the chassis outline never comes closer to an obstacle; measured: the closest approach.",
    {read, evaluate, describe}};

}  // namespace

extern const Criterion& min_obstacle_clearance;
const Criterion& min_obstacle_clearance = unit;

}  // namespace hil::bench::criteria
