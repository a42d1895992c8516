// The criterion goal_reached (bench/campaign/criteria/criterion.hpp).
#include "bench/campaign/criteria/criterion.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <set>

#include <fmt/format.h>

#include "bench/campaign/criteria/uncertainty.hpp"

namespace hil::bench::criteria {

namespace {

/// Where and when the vehicle must arrive.
struct Goal {
  std::optional<Vec2> at;   // absent: the last go_to target (or the charger for home)
  double within_m = 0.3;
  double within_s = 60.0;
};

void evaluate(const RunView& v, const Goal& g, std::vector<Judgement>& out) {
  Vec2 goal = g.at.value_or(Vec2{});
  if (!g.at) {
    for (const Task& t : v.scenario.mission) {
      if (t.kind == Task::Kind::go_to) goal = t.target;
      if (t.kind == Task::Kind::home) goal = v.scenario.world.charger;
    }
  }
  TimeNs reached = -1;
  double closest = kInf, final_d = kInf;
  for (const Truth& tr : v.truth) {
    const double d = std::hypot(tr.x - goal.x_m, tr.y - goal.y_m);
    closest = std::min(closest, d);
    final_d = d;
    if (reached < 0 && d <= g.within_m) reached = tr.t_ns;
  }
  // The arrival time with U = the loop lag an outside node's host delay adds
  // (criteria/uncertainty.hpp); where the vehicle ends is no timing: there it fails.
  const double u = v.any_outside() ? uncertainty::loop_lag_s(v.result.host) : 0.0;
  const double measured = reached >= 0 ? to_s(reached) : kInf;
  std::string evidence =
      reached >= 0 ? fmt::format("within {} m of ({:.2f}, {:.2f}) at {:.2f} s; final distance {:.3f} m", g.within_m,
                                 goal.x_m, goal.y_m, to_s(reached), final_d)
                   : fmt::format("never within {} m of ({:.2f}, {:.2f}); closest {:.2f} m, final {:.2f} m", g.within_m,
                                 goal.x_m, goal.y_m, closest, final_d);
  if (u > 0) evidence += fmt::format(" (U = loop lag 2 x host delay max {} ms)", format_number(v.result.host.delay_max_ms));
  Judgement j = judge_at_most("goal_reached", measured, u, g.within_s, "s", std::move(evidence));
  if (final_d > g.within_m) j.verdict = Verdict::fail;
  inconclusive_beyond_loop_lag(j, v);  // a loop lagged beyond the model cannot fail the firmware
  out.push_back(std::move(j));
}

std::optional<Goal> read(ReadContext& ctx, const YAML::Node& value, const std::string& path, const Goal* previous) {
  Goal goal = previous ? *previous : Goal{};
  if (!ctx.errors.map(value, path, {"at", "within_m", "within_s"})) return std::nullopt;
  if (value["at"]) goal.at = read_point(ctx.errors, value["at"], path + ".at");
  goal.within_m = ctx.errors.number(value, "within_m", path, 0.001, 100).value_or(goal.within_m);
  goal.within_s = ctx.errors.number(value, "within_s", path, 0.001, 1e6).value_or(goal.within_s);
  return goal;
}

std::string describe(const Goal& g) {
  const std::string at = g.at ? fmt::format("[{}, {}]", format_number(g.at->x_m), format_number(g.at->y_m)) : "the last target";
  return fmt::format("{{at: {}, within_m: {}, within_s: {}}}", at, format_number(g.within_m), format_number(g.within_s));
}

const Unit<Goal> unit{"goal_reached", "goal_reached", {false, true, false, false},
                     "`{at: [x, y], within_m, within_s}`: the vehicle comes within `within_m` of `at` (default: the last target) by `within_s` and ends there; measured: the time it first got there.",
    {read, evaluate, describe}};

}  // namespace

extern const Criterion& goal_reached;
const Criterion& goal_reached = unit;

}  // namespace hil::bench::criteria
