#include "bench/campaign/run/scenario_run.hpp"

#include <cstdint>

#include <fmt/format.h>

namespace hil::bench::run {

void Run::schedule_faults() {
  for (const Fault& f : sc_.faults) {
    const std::string until = f.until_ns ? fmt::format(" until {:.3f} s", to_s(*f.until_ns)) : "";
    const auto fault = [&](const std::string& what) {
      fault_events_.push_back({to_s(f.at_ns), EventKind::fault, "fault: " + what});
    };
    switch (f.kind) {
      case Fault::Kind::node_crash: {
        NodeFirmware* fw = fw_[static_cast<std::size_t>(f.node - 1)].get();
        fault(fmt::format("node {} crashes{}", f.node, until));
        sched_.schedule_at(f.at_ns, [fw] { fw->set_crashed(true); });
        if (f.until_ns) sched_.schedule_at(*f.until_ns, [fw] { fw->set_crashed(false); });
        break;
      }
      case Fault::Kind::bus_off: {
        fault(fmt::format("bit errors on every frame of node {}{}", f.node, until));
        FaultRule rule;
        rule.kind = ErrorKind::bit;
        rule.node = ctrl_[static_cast<std::size_t>(f.node - 1)];
        rule.from_ns = f.at_ns;
        rule.until_ns = f.until_ns.value_or(INT64_MAX);
        bus_.add_fault(rule);
        if (f.until_ns) {
          NodeFirmware* fw = fw_[static_cast<std::size_t>(f.node - 1)].get();
          // After the wiring is repaired the node is reset and joins again.
          sched_.schedule_at(*f.until_ns, [fw] {
            fw->set_crashed(true);
            fw->set_crashed(false);
          });
        }
        break;
      }
      case Fault::Kind::frame_corruption: {
        fault(fmt::format("frames corrupted with probability {}{}{}", f.rate,
                          f.node ? fmt::format(" (node {})", f.node) : "", until));
        FaultRule rule;
        rule.kind = ErrorKind::crc;
        rule.node = f.node ? ctrl_[static_cast<std::size_t>(f.node - 1)] : -1;
        rule.probability = f.rate;
        rule.from_ns = f.at_ns;
        rule.until_ns = f.until_ns.value_or(INT64_MAX);
        bus_.add_fault(rule);
        break;
      }
      case Fault::Kind::sensor_failure:
        fault(fmt::format("{} sensor fails{}", to_string(f.sensor), until));
        if (f.sensor == Sensor::laser) {
          sched_.schedule_at(f.at_ns, [this] { lms_->set_failed(true); });
          if (f.until_ns) sched_.schedule_at(*f.until_ns, [this] { lms_->set_failed(false); });
        }
        break;
      case Fault::Kind::low_friction:
        fault(fmt::format("low-friction patch mu={} at ({}, {}) {}x{} m", f.patch.friction, f.patch.area.x_m,
                          f.patch.area.y_m, f.patch.area.w_m, f.patch.area.h_m));
        break;
      case Fault::Kind::battery_drain:
        fault(fmt::format("battery drains {} V/s{}", f.drain_v_per_s, until));
        break;
    }
  }
}

}  // namespace hil::bench::run
