// The criterion response_within_rta (bench/campaign/criteria/criterion.hpp): every
// message's measured worst response (exact: queue time to end of frame on the virtual bus)
// against its bound from the response-time analysis of the catalogue (analyzer/rta.hpp,
// docs/rta.md) with the scenario's injected errors as E(t) (injected_error_model) and the
// emulated firmware's transmit path (tx_policy).
#include "bench/campaign/criteria/criterion.hpp"

#include <fmt/format.h>

#include "analyzer/catalogue.hpp"
#include "analyzer/rta.hpp"
#include "bench/bus/virtual_bus.hpp"

namespace hil::bench::criteria {

namespace {

/// The transmit path the emulated firmware's TX driver gives every node.
std::vector<analyzer::TransmitPath> transmit_paths(const RunView& v) {
  std::vector<analyzer::TransmitPath> paths;
  if (v.scenario.tx_policy != TxPolicy::buffer_order) return paths;  // careful: Davis et al. 2007 holds
  const auto& nodes = v.catalogue.db().nodes;  // node N is the N-th of BU_ (nodes/messages.hpp)
  for (std::size_t i = 0; i < nodes.size() && i < kNodeCount; ++i) {
    paths.push_back({nodes[i].name, 3, analyzer::QueuePolicy::buffer_order, false, false});
  }
  return paths;
}

/// The error model the bound is computed with.
struct RtaBound {
  bool errors = true;        // false: against the error-free bound
  double exceedance = 1e-9;  // CorruptionBound (campaign.hpp)
  double window_s = 1.0;
};

void evaluate(const RunView& v, const RtaBound& bound, std::vector<Judgement>& out) {
  analyzer::RtaOptions o;
  o.bitrate_bps = BusConfig{}.bitrate_bps;
  o.transmit = transmit_paths(v);
  CorruptionBound cb;
  cb.exceedance = bound.exceedance;
  cb.window_ns = bound.window_s * 1e9;
  cb.bitrate_bps = o.bitrate_bps;
  if (bound.errors) o.errors = injected_error_model(v.scenario, cb);
  const analyzer::RtaReport rta = analyzer::analyse(analyzer::make_catalogue(v.catalogue.db()).rta_messages, o);
  double worst = 0;
  std::string worst_text = "no message measured";
  std::vector<std::string> over, unbounded, named;  // named: the messages that did not pass
  int judged = 0, outside = 0;
  for (const MessageFigures& m : v.result.messages) {
    if (m.response_max_ms <= 0) continue;
    // A node played outside the bench queues its frames where the bench cannot see: its
    // responses are not exact, and not judged here.
    const int sender = v.catalogue.node_number(m.sender);
    if (sender >= 1 && v.scenario.played_outside(static_cast<std::size_t>(sender - 1))) {
      ++outside;
      continue;
    }
    const analyzer::RtaResult* b = rta.find(m.id);
    ++judged;
    if (!b || !b->response_ns) {
      unbounded.push_back(fmt::format("{} ({})", m.name, b ? b->unbounded_reason : "not in the analysis"));
      named.push_back(m.name);
      continue;
    }
    const double bound_ms = static_cast<double>(*b->response_ns) / 1e6;
    const double ratio = m.response_max_ms / bound_ms;
    if (m.response_max_ms * 1e6 > static_cast<double>(*b->response_ns)) {
      over.push_back(fmt::format("{} {:.4g} ms > {:.4g} ms", m.name, m.response_max_ms, bound_ms));
      named.push_back(m.name);
    }
    if (ratio > worst) {
      worst = ratio;
      worst_text = fmt::format("{} {:.4g} ms against {:.4g} ms", m.name, m.response_max_ms, bound_ms);
    }
  }
  const analyzer::ErrorModel& e = rta.errors;
  std::string model = e.any() ? fmt::format("E(t): a burst of {} errors{}", e.burst,
                                            e.interval_ns > 0 ? fmt::format(", then one every {:.4g} ms", e.interval_ns / 1e6) : "")
                              : std::string(bound.errors ? "no injected errors" : "errors left out");
  std::string evidence = fmt::format("{} messages judged, worst {}; {}, {}", judged, worst_text, model,
                                     o.transmit.empty() ? "Davis et al. 2007" : "work-conserving (buffer-order firmware)");
  if (outside) evidence += fmt::format("; {} of nodes played outside not judged", outside);
  auto list = [](const std::vector<std::string>& l) {
    std::string s;
    for (const auto& x : l) s += (s.empty() ? "" : ", ") + x;
    return s;
  };
  if (!over.empty()) evidence += "; over the bound: " + list(over);
  if (!unbounded.empty()) evidence += "; without a bound: " + list(unbounded);
  Judgement j = judge("response_within_rta", over.empty() && unbounded.empty(), 100.0 * worst, 100.0, "% of bound",
                      evidence);
  j.messages = std::move(named);
  out.push_back(std::move(j));
}

std::optional<RtaBound> read(ReadContext& ctx, const YAML::Node& value, const std::string& path,
                             const RtaBound* previous) {
  RtaBound rb = previous ? *previous : RtaBound{};
  if (value.IsScalar()) {  // `true` (the defaults, or what the campaign's defaults set) or `false` (off)
    const std::optional<bool> on = ctx.errors.boolean_value(value, path);
    if (!on || !*on) return std::nullopt;
    return rb;
  }
  if (!ctx.errors.map(value, path, {"errors", "exceedance", "window_s"})) return std::nullopt;
  rb.errors = ctx.errors.boolean(value, "errors", path).value_or(rb.errors);
  rb.exceedance = ctx.errors.number(value, "exceedance", path, 1e-300, 0.5).value_or(rb.exceedance);
  rb.window_s = ctx.errors.number(value, "window_s", path, 0.001, 3600).value_or(rb.window_s);
  return rb;
}

std::string describe(const RtaBound& b) {
  // The exceedance as written (1e-09): four significant digits without exponent would print 0.
  return fmt::format("{{errors: {}, exceedance: {}, window_s: {}}}", setting::text(b.errors), b.exceedance,
                     format_number(b.window_s));
}

const Unit<RtaBound> unit{
    "response_within_rta", "response_within_rta", {true, false, false, false},
    "`true`, or `{errors: BOOL, exceedance: P, window_s: S}`: every message's measured worst response (exact: queue "
    "time to end of frame) stays within its response-time bound from the catalogue (docs/rta.md) with the scenario's "
    "injected errors as E(t): a burst of 32 per `bus_off` fault, and for `frame_corruption` the most errors in any "
    "window of `window_s` (default 1 s) that random corruption at the faults' summed rate exceeds with probability at "
    "most `exceedance` (default 1e-9), as a burst of k then one every window / k (docs/rta.md, \"Injected errors\"). "
    "The firmware's transmit path follows `tx_policy` (careful: Davis et al. 2007; buffer-order: the work-conserving "
    "bound). `errors: false` judges against the error-free bound. Measured: the worst measured / bound in percent; "
    "messages of nodes played outside are not judged (the bench does not see when they were queued).",
    {read, evaluate, describe}};

}  // namespace

extern const Criterion& response_within_rta;
const Criterion& response_within_rta = unit;

}  // namespace hil::bench::criteria
