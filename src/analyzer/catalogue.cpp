#include "analyzer/catalogue.hpp"

#include <cmath>

namespace hil::analyzer {
namespace {

// A numeric message attribute: the BA_ value, else the definition's default.
std::optional<double> number_attribute(const can::Database& db, const can::Message& m, std::string_view name) {
  const can::AttributeValue* v = nullptr;
  if (const auto it = m.attributes.find(name); it != m.attributes.end()) {
    v = &it->second;
  } else if (const auto d = db.attribute_definitions.find(name);
             d != db.attribute_definitions.end() && d->second.default_value) {
    v = &*d->second.default_value;
  }
  if (!v || !std::holds_alternative<double>(*v)) return std::nullopt;
  return std::get<double>(*v);
}

void apply(RtaMessage& r, std::uint32_t key, const RtaOverrides& overrides) {
  r.jitter_ns = overrides.default_jitter_ns;
  if (auto it = overrides.jitter_ns.find(key); it != overrides.jitter_ns.end()) r.jitter_ns = it->second;
  if (auto it = overrides.deadline_ns.find(key); it != overrides.deadline_ns.end()) r.deadline_ns = it->second;
  if (r.arrival == Arrival::periodic) return;
  if (auto it = overrides.min_interval_ns.find(key); it != overrides.min_interval_ns.end()) {
    r.arrival = Arrival::sporadic;
    r.period_ns = it->second;
  }
}

}  // namespace

Catalogue make_catalogue(const can::Database& db, const RtaOverrides& overrides) {
  Catalogue c;
  for (const can::Message& m : db.messages) {
    const std::uint32_t key = message_key(m.id, m.extended);
    MessageInfo info;
    info.name = m.name;
    info.sender = m.sender;
    if (m.cycle_time_ms) info.cycle_ns = static_cast<TimeNs>(std::llround(*m.cycle_time_ms * 1e6));
    c.info[key] = info;
    RtaMessage r;
    r.name = m.name;
    r.id = m.id;
    r.extended = m.extended;
    r.data_bytes = m.dlc;
    r.fd = m.fd;    // VFrameFormat ..._FD or a length above 8
    r.brs = m.fd && m.brs;  // CANFD_BRS
    r.sender = m.sender;
    if (m.cycle_time_ms) {
      r.arrival = Arrival::periodic;
      r.period_ns = *m.cycle_time_ms * 1e6;
    } else {
      c.not_periodic.push_back(m.name);
      r.arrival = Arrival::unbounded;
      for (const char* attribute : {"GenMsgMinInterval", "GenMsgDelayTime"}) {
        const auto ms = number_attribute(db, m, attribute);
        if (ms && *ms > 0) {
          r.arrival = Arrival::sporadic;
          r.period_ns = *ms * 1e6;
          break;
        }
      }
    }
    apply(r, key, overrides);
    c.rta_messages.push_back(r);
  }
  return c;
}

std::size_t add_trace_frames(Catalogue& catalogue, const Metrics& metrics, const RtaOverrides& overrides) {
  std::size_t added = 0;
  for (const IdMetrics& m : metrics.ids) {
    const std::uint32_t key = message_key(m.id, m.extended);
    if (catalogue.info.contains(key) || m.count == 0) continue;
    RtaMessage r;
    r.id = m.id;
    r.extended = m.extended;
    // A CAN FD identifier: its longest length rounded up to an FD length, and without BRS
    // (the metrics say some frame switched, not that every one did; at the nominal rate
    // throughout C is the longest).
    r.fd = m.fd;
    r.data_bytes = m.fd ? static_cast<int>(can::fd_dlc_to_length(can::fd_length_to_dlc(static_cast<std::size_t>(std::min(m.max_data_bytes, 64)))))
                        : std::min(m.max_data_bytes, 8);
    r.arrival = Arrival::unbounded;
    r.from_trace = true;
    apply(r, key, overrides);
    catalogue.rta_messages.push_back(r);
    ++added;
  }
  return added;
}

RtaOverrides rta_overrides(const Requirements& requirements) {
  RtaOverrides o;
  for (const RtaInputs::Message& m : requirements.rta.messages) {
    const std::uint32_t key = message_key(m.id, m.extended);
    if (m.min_interval_ns) o.min_interval_ns[key] = *m.min_interval_ns;
    if (m.jitter_ns) o.jitter_ns[key] = *m.jitter_ns;
    if (m.deadline_ns) o.deadline_ns[key] = *m.deadline_ns;
  }
  return o;
}

can::Database load_catalogue_dbc(const std::string& path) {
  can::Database db = can::load_dbc(path);
  if (db.messages.empty())
    throw can::DbcError(path, 0, 0, "the catalogue holds no messages (no BO_ line): nothing to analyse");
  return db;
}

}  // namespace hil::analyzer
