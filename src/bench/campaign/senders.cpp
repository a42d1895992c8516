#include "bench/campaign/senders.hpp"

#include <algorithm>
#include <set>

#include <fmt/format.h>

namespace hil::bench {

namespace {

std::string node_list(const std::vector<int>& nodes) {
  std::string s;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    if (i > 0) s += i + 1 == nodes.size() ? " and " : ", ";
    s += std::to_string(nodes[i]);
  }
  return s;
}

}  // namespace

RealSenders::RealSenders(const Catalogue& catalogue, std::vector<int> real_nodes)
    : catalogue_(catalogue), nodes_(std::move(real_nodes)) {
  std::sort(nodes_.begin(), nodes_.end());
  const std::set<int> real(nodes_.begin(), nodes_.end());
  for (const can::Message& m : catalogue_.db().messages) {
    std::set<int> may;
    if (const int n = catalogue_.node_number(m.sender); real.count(n)) may.insert(n);
    for (const std::string& s : m.extra_senders) {
      if (const int n = catalogue_.node_number(s); real.count(n)) may.insert(n);
    }
    if (may.empty()) continue;
    Entry e;
    e.message = &m;
    e.candidates.assign(may.begin(), may.end());
    if (may.size() == 1) {
      e.node = *may.begin();
    } else if (!m.find_signal(agv_names::kIssuingNode)) {
      ambiguities_.push_back(fmt::format("0x{:03X} {} may be sent by nodes {} and carries no {} signal to tell which",
                                         m.id, m.name, node_list(e.candidates), agv_names::kIssuingNode));
    }
    by_id_[{m.id, m.extended}] = std::move(e);
  }
}

int RealSenders::sender(const can::Frame& frame) const {
  if (frame.is_error()) return 0;
  const auto it = by_id_.find({frame.id, frame.extended});
  if (it == by_id_.end()) return 0;
  const Entry& e = it->second;
  if (e.node != 0) return e.node;
  if (frame.kind != can::FrameKind::data) return 0;  // a remote frame names no issuer
  Decoded d;
  if (!catalogue_.decode(frame, d)) return 0;
  double issuer = 0;
  try {
    issuer = d.get(agv_names::kIssuingNode);
  } catch (const std::out_of_range&) {
    return 0;  // ambiguous and refused before the run; a frame too short to carry it
  }
  const int n = static_cast<int>(issuer);
  return std::find(e.candidates.begin(), e.candidates.end(), n) != e.candidates.end() ? n : 0;
}

std::vector<int> real_nodes_on(const Scenario& scenario, const std::string& interface) {
  std::vector<int> nodes;
  for (int n = 1; n <= kNodeCount; ++n) {
    const auto& i = scenario.interfaces[static_cast<std::size_t>(n - 1)];
    if (i && i->bus == interface) nodes.push_back(n);
  }
  return nodes;
}

std::vector<std::string> check_real_nodes(const Campaign& campaign, const Catalogue& catalogue) {
  std::vector<std::string> errors;
  for (const Scenario& sc : campaign.scenarios) {
    std::set<std::string> done;
    for (const auto& i : sc.interfaces) {
      if (!i || !done.insert(i->bus).second) continue;
      const std::vector<int> nodes = real_nodes_on(sc, i->bus);
      if (nodes.size() < 2) continue;
      const RealSenders senders(catalogue, nodes);
      const ExternalInterface& second = *sc.interfaces[static_cast<std::size_t>(nodes[1] - 1)];
      for (const std::string& a : senders.ambiguities()) {
        errors.push_back(fmt::format("{}: error: {}: nodes {} are real nodes on {}: {}", second.where, second.key,
                                     node_list(nodes), i->bus, a));
      }
    }
  }
  return errors;
}

}  // namespace hil::bench
