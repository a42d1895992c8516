// The criterion external_node_N_running (bench/campaign/criteria/criterion.hpp).
#include "bench/campaign/criteria/criterion.hpp"

#include <fmt/format.h>

namespace hil::bench::criteria {

namespace {

void evaluate(const RunView& v, const Always&, std::vector<Judgement>& out) {
  for (const ExternalOutcome& e : v.externals) {
    out.push_back(judge(fmt::format("external_node_{}_running", e.node), !e.failed, e.failed ? 1.0 : 0.0, 0,
                      "failures", e.failed ? e.failure : e.report));
  }
}

const Unit<Always> unit{"", "external_node_N_running", {false, false, false, true},
                     "Every external node (firmware process or real node): it runs to the end of the scenario; the evidence says what crossed the bridge or the gateway.",
    {nullptr, evaluate, nullptr, nullptr, Always{}}};

}  // namespace

extern const Criterion& external_node_running;
const Criterion& external_node_running = unit;

}  // namespace hil::bench::criteria
