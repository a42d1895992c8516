#include "analyzer/rta.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <span>
#include <stdexcept>

#include <fmt/format.h>

#include "can/fd_length.hpp"
#include "can/frame_length.hpp"

namespace hil::analyzer {
namespace {

// The analysis runs in integer picoseconds.
using Ps = std::int64_t;
constexpr Ps kPsPerNs = 1000;

// ceil(a / b) for a >= 0, b > 0.
Ps ceil_div(Ps a, Ps b) { return a <= 0 ? 0 : (a + b - 1) / b; }

// A decimal time in ns to ps. A value within 0.001 ps of an integer is that integer (the
// decimal the user wrote, 2.5 ms = 2'500'000'000 ps); otherwise rounded up or down as asked.
Ps to_ps(double ns, bool up) {
  const double ps = ns * static_cast<double>(kPsPerNs);
  const double near = std::nearbyint(ps);
  if (std::fabs(ps - near) < 1e-3) return static_cast<Ps>(near);
  return static_cast<Ps>(up ? std::ceil(ps) : std::floor(ps));
}
TimeNs ps_to_ns_up(Ps ps) { return ceil_div(ps, kPsPerNs); }
TimeNs ps_to_ns_down(Ps ps) { return ps / kPsPerNs; }

std::string label(const RtaMessage& m) {
  return m.name.empty() ? fmt::format("0x{:X}", m.id) : fmt::format("{} (0x{:X})", m.name, m.id);
}
std::string id_text(const RtaMessage& m) {
  return m.extended ? fmt::format("0x{:08X}", m.id) : fmt::format("0x{:03X}", m.id);
}

void validate(const std::vector<RtaMessage>& messages, const RtaOptions& options) {
  if (options.bitrate_bps <= 0) throw std::invalid_argument("RTA: bitrate must be positive");
  if (options.data_bitrate_bps < 0) throw std::invalid_argument("RTA: the data bitrate must be positive (or 0: the bitrate)");
  if (options.horizon_ns <= 0 || options.horizon_ns > 1'000'000'000'000'000LL)
    throw std::invalid_argument("RTA: horizon must be in (0, 1e15] ns");
  const double horizon = static_cast<double>(options.horizon_ns);
  for (const RtaMessage& m : messages) {
    if (!can::id_in_range(m.id, m.extended))
      throw std::invalid_argument(fmt::format("RTA: identifier of {} out of range", label(m)));
    if (m.fd) {
      if (m.data_bytes < 0 || m.data_bytes > 64 || !can::is_fd_length(static_cast<std::size_t>(m.data_bytes)))
        throw std::invalid_argument(fmt::format(
            "RTA: {} has {} data bytes, expected a CAN FD length (0..8, 12, 16, 20, 24, 32, 48, 64)", label(m),
            m.data_bytes));
      if (m.frame_bits)
        throw std::invalid_argument(fmt::format("RTA: {} is CAN FD: an exact frame length is for classical frames", label(m)));
    } else if (m.brs) {
      throw std::invalid_argument(fmt::format("RTA: {} has BRS but is no CAN FD frame", label(m)));
    } else if (m.data_bytes < 0 || m.data_bytes > can::kMaxDlc) {
      throw std::invalid_argument(fmt::format("RTA: {} has {} data bytes, expected 0..8", label(m), m.data_bytes));
    }
    if (m.arrival != Arrival::unbounded && !(std::isfinite(m.period_ns) && m.period_ns > 0))
      throw std::invalid_argument(fmt::format("RTA: {} needs a positive period (cycle time)", label(m)));
    if (m.arrival != Arrival::unbounded && m.period_ns > horizon)
      throw std::invalid_argument(fmt::format("RTA: the period of {} is longer than the horizon", label(m)));
    if (!std::isfinite(m.jitter_ns) || m.jitter_ns < 0)
      throw std::invalid_argument(fmt::format("RTA: {} has a negative queuing jitter", label(m)));
    if (m.jitter_ns > horizon)
      throw std::invalid_argument(fmt::format("RTA: the queuing jitter of {} is longer than the horizon", label(m)));
    if (m.deadline_ns && !(std::isfinite(*m.deadline_ns) && *m.deadline_ns > 0))
      throw std::invalid_argument(fmt::format("RTA: {} needs a positive deadline", label(m)));
    if (m.frame_bits) {
      const int lo = can::frame_bits_worst_case(m.extended, 0) - 30;  // far below any real frame
      if (*m.frame_bits < lo || *m.frame_bits > can::frame_bits_worst_case(m.extended, m.data_bytes))
        throw std::invalid_argument(fmt::format("RTA: {} has an impossible frame length of {} bits", label(m),
                                                *m.frame_bits));
    }
  }
  for (const TransmitPath& p : options.transmit)
    if (p.tx_buffers < 1 || p.tx_buffers > 32)
      throw std::invalid_argument(fmt::format("RTA: node '{}' needs 1..32 TX buffers", p.node));
  const ErrorModel& e = options.errors;
  if (e.burst < 0 || !std::isfinite(e.interval_ns) || e.interval_ns < 0 || e.error_frame_bits < 0 ||
      e.error_frame_bits > 1000)
    throw std::invalid_argument("RTA: the error model needs burst >= 0, interval >= 0 and 0..1000 error frame bits");
}

}  // namespace

const char* to_string(Arrival arrival) {
  switch (arrival) {
    case Arrival::periodic: return "periodic";
    case Arrival::sporadic: return "sporadic";
    case Arrival::unbounded: return "unbounded";
  }
  return "?";
}

const char* to_string(QueuePolicy policy) {
  switch (policy) {
    case QueuePolicy::priority: return "priority";
    case QueuePolicy::fifo: return "fifo";
    case QueuePolicy::buffer_order: return "buffer-order";
  }
  return "?";
}

bool TransmitPath::offers_highest(int messages) const {
  if (!txp_by_id) return messages <= 1;
  if (messages <= tx_buffers) return true;  // every message has a buffer of its own
  return policy == QueuePolicy::priority && abort;
}

bool higher_priority(std::uint32_t a, bool a_ext, std::uint32_t b, bool b_ext) {
  // Arbitration compares the bits as sent: base identifier, then RTR (standard) against SRR
  // (extended, always recessive), then IDE, then the 18 extension bits.
  const auto key = [](std::uint32_t id, bool ext) -> std::uint64_t {
    if (!ext) return static_cast<std::uint64_t>(id) << 20;
    return (static_cast<std::uint64_t>(id >> 18) << 20) | (1ULL << 19) | (id & 0x3FFFFU);
  };
  return key(a, a_ext) < key(b, b_ext);
}

namespace {
Ps transmission_ps(const RtaMessage& message, std::int64_t bitrate_bps, std::int64_t data_bitrate_bps,
                   can::FdFormat format) {
  if (message.fd) {
    // The worst case per phase (can/fd_length.hpp): with the nominal phase at its most
    // stuffed, the rest of the kernel's worst-case total at the data bitrate. The time
    // nominal / f_n + data / f_d grows with the nominal share (f_n <= f_d), so no stuffing
    // pattern of the same or fewer total bits takes longer. Each phase rounded up.
    std::array<std::uint8_t, 64> zeros{};
    const can::Frame f = can::Frame::make_fd(0, std::span<const std::uint8_t>(zeros.data(), static_cast<std::size_t>(message.data_bytes)),
                                             message.extended, message.brs);
    const can::PhaseBits b = can::fd_frame_bits(f, can::LengthMode::worst_case, format);
    const std::int64_t fd = data_bitrate_bps > 0 ? data_bitrate_bps : bitrate_bps;
    return ceil_div(static_cast<std::int64_t>(b.nominal) * 1'000'000'000'000LL, bitrate_bps) +
           ceil_div(static_cast<std::int64_t>(b.data) * 1'000'000'000'000LL, fd);
  }
  const std::int64_t bits =
      message.frame_bits ? *message.frame_bits : can::frame_bits_worst_case(message.extended, message.data_bytes);
  // bits x 1e12 / bitrate, rounded up: exact integer arithmetic (bits <= 160, so no overflow).
  return ceil_div(bits * 1'000'000'000'000LL, bitrate_bps);
}
}  // namespace

TimeNs worst_case_transmission_ns(const RtaMessage& message, std::int64_t bitrate_bps, std::int64_t data_bitrate_bps,
                                  can::FdFormat format) {
  return ps_to_ns_up(transmission_ps(message, bitrate_bps, data_bitrate_bps, format));
}

const RtaResult* RtaReport::find(std::uint32_t id, bool extended) const {
  for (const RtaResult& r : results)
    if (r.message.id == id && r.message.extended == extended) return &r;
  return nullptr;
}

RtaReport analyse(const std::vector<RtaMessage>& messages, const RtaOptions& options) {
  validate(messages, options);
  std::vector<RtaMessage> set = messages;
  std::stable_sort(set.begin(), set.end(), [](const RtaMessage& a, const RtaMessage& b) {
    return higher_priority(a.id, a.extended, b.id, b.extended);
  });
  for (std::size_t i = 1; i < set.size(); ++i)
    if (set[i].id == set[i - 1].id && set[i].extended == set[i - 1].extended)
      throw std::invalid_argument(fmt::format("RTA: identifier 0x{:X} appears twice", set[i].id));

  RtaReport report;
  report.bitrate_bps = options.bitrate_bps;
  report.bit_time_ns = (1'000'000'000LL + options.bitrate_bps / 2) / options.bitrate_bps;
  report.bit_time_exact_ns = 1e9 / static_cast<double>(options.bitrate_bps);
  report.errors = options.errors;
  const Ps tau = ceil_div(1'000'000'000'000LL, options.bitrate_bps);  // up: it widens the window
  const Ps horizon = options.horizon_ns * kPsPerNs;
  const std::size_t n = set.size();

  // Per message, in priority order: C (up), T (down; 0 = unbounded), J (up).
  std::vector<Ps> c(n), t_period(n), jitter(n), max_terms(n);
  std::size_t first_unbounded = n;
  for (std::size_t i = 0; i < n; ++i) {
    c[i] = transmission_ps(set[i], options.bitrate_bps, options.data_bitrate_bps, options.fd_format);
    jitter[i] = to_ps(set[i].jitter_ns, true);
    if (set[i].arrival == Arrival::unbounded) {
      t_period[i] = 0;
      first_unbounded = std::min(first_unbounded, i);
    } else {
      t_period[i] = std::max<Ps>(1, to_ps(set[i].period_ns, false));
      report.utilisation += static_cast<double>(c[i]) / static_cast<double>(t_period[i]);
    }
    max_terms[i] = horizon / c[i] + 1;  // more instances than this exceed the horizon alone
  }
  // lp_max[i]: max C_k over k after i in priority order (eq. 7); cmax[i]: max C over 0..i.
  std::vector<Ps> lp_max(n + 1, 0), cmax(n, 0);
  for (std::size_t i = n; i-- > 0;) lp_max[i] = std::max(lp_max[i + 1], c[i]);
  for (std::size_t i = 0; i < n; ++i) cmax[i] = std::max(i ? cmax[i - 1] : 0, c[i]);
  // Utilisation of 0..i (known rates only).
  std::vector<double> prefix_u(n + 1, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    prefix_u[i + 1] = prefix_u[i] + (t_period[i] ? static_cast<double>(c[i]) / static_cast<double>(t_period[i]) : 0.0);

  // Transmit paths: which nodes break the assumption that a node offers its best message.
  std::map<std::string, std::vector<std::size_t>> by_node;
  for (std::size_t i = 0; i < n; ++i)
    if (!set[i].sender.empty()) by_node[set[i].sender].push_back(i);
  std::vector<std::size_t> level(n);  // the priority level a message is analysed at
  std::vector<std::string> method(n, "davis2007");
  for (std::size_t i = 0; i < n; ++i) level[i] = i;
  for (const TransmitPath& p : options.transmit) {
    const auto it = by_node.find(p.node);
    if (it == by_node.end()) continue;
    if (p.offers_highest(static_cast<int>(it->second.size()))) continue;
    const std::size_t lowest = it->second.back();
    for (std::size_t i : it->second) {
      level[i] = lowest;
      method[i] = "work-conserving";
    }
  }

  // The error term: errors in a window of length x, times the cost of one error at level p.
  const ErrorModel& em = options.errors;
  const Ps err_interval = em.interval_ns > 0 ? std::max<Ps>(1, to_ps(em.interval_ns, false)) : 0;
  const auto error_cost = [&](std::size_t p) { return em.error_frame_bits * tau + cmax[p]; };
  const auto errors_in = [&](Ps x) -> Ps {
    return em.burst + (err_interval ? ceil_div(x, err_interval) : 0);
  };

  // Sum over 0..p (skipping `skip`) of ceil((x + J_k + extra) / T_k) C_k; saturates just
  // above the horizon.
  // ceil(a / T_k) through the reciprocal (a 64-bit division costs ten times more), made
  // exact by one correction step each way: a < 2^53, so the estimate is off by at most one.
  std::vector<double> inv_period(n, 0.0);
  for (std::size_t k = 0; k < n; ++k)
    if (t_period[k]) inv_period[k] = 1.0 / static_cast<double>(t_period[k]);
  const auto ceil_period = [&](Ps a, std::size_t k) -> Ps {
    if (a <= 0) return 0;
    Ps q = static_cast<Ps>(static_cast<double>(a) * inv_period[k]);
    const Ps t = t_period[k];
    if (q * t < a) ++q;
    if (q > 0 && (q - 1) * t >= a) --q;
    return q;
  };
  const auto demand = [&](std::size_t p, std::size_t skip, Ps x, Ps extra) -> Ps {
    Ps sum = 0;
    for (std::size_t k = 0; k <= p; ++k) {
      if (k == skip) continue;
      const Ps q = ceil_period(x + jitter[k] + extra, k);
      if (q >= max_terms[k]) return horizon + 1;
      sum += q * c[k];
      if (sum > horizon) return horizon + 1;
    }
    return sum;
  };

  // Busy periods by level (eq. 8/9), computed once per level. The busy period of level p
  // is no shorter than that of any level above it (docs/rta.md), so the iteration starts
  // from the longest one known.
  std::vector<Ps> busy(n, -1);  // -1 not computed, -2 does not converge
  Ps known_t = 0;
  std::size_t known_level = 0;
  bool have_known = false;
  const auto busy_period = [&](std::size_t p) -> Ps {
    if (busy[p] != -1) return busy[p];
    double u = prefix_u[p + 1];
    if (err_interval) u += static_cast<double>(error_cost(p)) / static_cast<double>(err_interval);
    if (u >= 1.0) return busy[p] = -2;
    const Ps b = lp_max[p + 1];
    Ps t = b + c[p];
    if (have_known && known_level < p) t = std::max(t, known_t);
    for (;;) {
      Ps next = b + demand(p, n, t, 0);
      if (em.any() && next <= horizon) next += errors_in(t) * error_cost(p);
      if (next > horizon) return busy[p] = -2;
      if (next <= t) break;  // next == t: the fixed point (next < t only from the start value)
      t = next;
    }
    if (!have_known || p > known_level) {
      known_level = p;
      known_t = t;
      have_known = true;
    }
    return busy[p] = t;
  };

  report.schedulable = true;
  for (std::size_t m = 0; m < n; ++m) {
    const RtaMessage& msg = set[m];
    RtaResult r;
    r.message = msg;
    r.transmission_ns = ps_to_ns_up(c[m]);
    r.method = method[m];
    const std::size_t p = level[m];
    if (p != m) r.level_id = set[p].id;
    const Ps b = lp_max[p + 1];
    r.blocking_ns = ps_to_ns_up(b);
    const Ps deadline = msg.arrival == Arrival::unbounded
                            ? 0
                            : (msg.deadline_ns ? to_ps(*msg.deadline_ns, false) : t_period[m]);
    r.deadline_ns = ps_to_ns_down(deadline);

    if (msg.arrival == Arrival::unbounded) {
      r.unbounded_reason = "no minimum inter-arrival time (an event message: give GenMsgMinInterval, "
                           "GenMsgDelayTime or min_interval_ms)";
    } else if (first_unbounded < p || (first_unbounded == p && p != m)) {
      r.unbounded_reason = fmt::format("interference from {} ({}), which has no minimum inter-arrival time",
                                       id_text(set[first_unbounded]), set[first_unbounded].name);
    } else {
      const Ps t = busy_period(p);
      r.converged = t >= 0;
      if (!r.converged) {
        r.unbounded_reason = "the busy period does not converge (utilisation >= 1)";
      } else {
        r.busy_period_ns = ps_to_ns_up(t);
        // Instances in the busy period (eq. 10).
        r.instances = ceil_div(t + jitter[m], t_period[m]);
        Ps worst = 0, worst_error = 0, w = b;
        bool ok = true;
        for (std::int64_t q = 0; q < r.instances && ok; ++q) {
          // Queuing delay of instance q (eq. 11); the +tau is the paper's: a higher
          // priority message queued up to one bit before the end of arbitration still wins.
          // w(q) >= w(q-1) + C_m, so the iteration starts there.
          const Ps base = b + q * c[m];
          if (q > 0) w += c[m];
          w = std::max(w, base);
          Ps error = 0;
          for (;;) {
            Ps next = base + demand(p, m, w, tau);
            error = em.any() ? errors_in(w + c[m]) * error_cost(p) : 0;
            next += error;
            if (next > horizon) {
              ok = false;
              break;
            }
            if (next <= w) break;
            w = next;
          }
          if (!ok) break;
          // Response time of instance q (eq. 12), the maximum over q (eq. 13).
          const Ps response = jitter[m] + w - q * t_period[m] + c[m];
          if (q == 0 || response > worst) {
            worst = response;
            worst_error = error;
            r.worst_instance = q;
          }
        }
        if (ok) {
          r.response_ns = ps_to_ns_up(worst);
          r.error_ns = ps_to_ns_up(worst_error);
          r.schedulable = worst <= deadline;
        } else {
          r.converged = false;
          r.unbounded_reason = "the queuing delay exceeds the horizon";
        }
      }
    }
    report.schedulable = report.schedulable && r.schedulable;
    report.results.push_back(std::move(r));
  }
  return report;
}

}  // namespace hil::analyzer
