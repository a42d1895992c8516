#pragma once
// Which real node sent a frame read from a SocketCAN interface that carries several of
// them (a campaign's `external: {2: socketcan:can1, 3: socketcan:can1}`, docs/bench.md
// "Several real nodes on one interface").
//
// The catalogue says who may send each message: BO_'s transmitter and the nodes of its
// BO_TX_BU_ line. A message exactly one of the interface's real nodes may send is that
// node's. A message several of them may send is told apart by its IssuingNode signal (the
// AGV's messages that every node may send, ESTOP, TASK, WHEELn_CMD and WHEEL_MODE_CMD,
// carry the sender's node number there); a message several real nodes may send without one
// is an ambiguity, refused before the scenario runs (check_real_nodes). A frame that none
// of the real nodes may send (an identifier the catalogue lacks, another node's message,
// an IssuingNode naming no real node here) matches no real node and is counted.

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "bench/campaign/campaign.hpp"
#include "bench/nodes/messages.hpp"
#include "can/frame.hpp"

namespace hil::bench {

/// The senders of one interface's real nodes, from the catalogue.
class RealSenders {
 public:
  /// `real_nodes`: the node numbers (1..8) of the real nodes on one interface.
  RealSenders(const Catalogue& catalogue, std::vector<int> real_nodes);

  /// The real node that sent `frame`, or 0 when it matches none of them.
  int sender(const can::Frame& frame) const;

  /// One line per message that two or more of the real nodes may send and that has no
  /// IssuingNode signal to tell them apart, e.g. "0x062 WHEEL2_STATUS may be sent by
  /// nodes 2 and 3 and carries no IssuingNode signal to tell which".
  const std::vector<std::string>& ambiguities() const { return ambiguities_; }

  const std::vector<int>& nodes() const { return nodes_; }

 private:
  struct Entry {
    int node = 0;                          // the one real sender; 0 when told by IssuingNode
    const can::Message* message = nullptr; // for IssuingNode
    std::vector<int> candidates;           // the real nodes that may send it
  };
  const Catalogue& catalogue_;
  std::vector<int> nodes_;
  std::map<std::pair<std::uint32_t, bool>, Entry> by_id_;  // (id, extended)
  std::vector<std::string> ambiguities_;
};

/// The real nodes of every scenario grouped by interface: for each interface that carries
/// several, every ambiguous message as "WHERE: error: ..." (WHERE the campaign's location
/// of the second node's entry). Empty when the campaign's real nodes can all be told apart.
std::vector<std::string> check_real_nodes(const Campaign& campaign, const Catalogue& catalogue);

/// The nodes of `scenario` that are real nodes on `interface`, in node order.
std::vector<int> real_nodes_on(const Scenario& scenario, const std::string& interface);

}  // namespace hil::bench
