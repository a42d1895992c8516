#pragma once
// The table of criteria (criteria/table.cpp; one criterion: criteria/criterion.hpp).

#include <string>
#include <string_view>
#include <vector>

namespace hil::bench {
struct Scenario;
}

namespace hil::bench::criteria {

class Criterion;

/// Every criterion, in the order verdicts are judged and reported.
const std::vector<const Criterion*>& table();
/// The criterion of campaign key `key`; nullptr when the table has none.
const Criterion* find(std::string_view key);
/// The campaign keys of the table (under a scenario's `criteria:`), in its order.
std::vector<std::string> campaign_keys();
/// The criteria `scenario` is judged by, with their settings, in the table's order:
/// "goal_reached {at: the last target, within_m: 0.3, within_s: 60}, single_supervisor true".
std::string describe(const Scenario& scenario);
/// The criteria section of docs/bench.md, one line per criterion of the table, in its order:
/// "- `KEY` (verdict `NAME`; reads WHAT[; on by default]): DOC".
std::string doc_list();

}  // namespace hil::bench::criteria
