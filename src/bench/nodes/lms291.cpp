#include "bench/nodes/lms291.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace hil::bench::lms {

std::uint16_t crc16(std::span<const std::uint8_t> bytes) {
  std::uint16_t crc = 0;
  std::uint8_t prev = 0;
  for (const std::uint8_t b : bytes) {
    if ((crc & 0x8000U) != 0) {
      crc = static_cast<std::uint16_t>(((crc & 0x7FFFU) << 1) ^ 0x8005U);
    } else {
      crc = static_cast<std::uint16_t>(crc << 1);
    }
    crc = static_cast<std::uint16_t>(crc ^ ((prev << 8) | b));
    prev = b;
  }
  return crc;
}

std::vector<std::uint8_t> make_frame(std::uint8_t address, std::uint8_t command,
                                     std::span<const std::uint8_t> data,
                                     std::optional<std::uint8_t> status) {
  const std::size_t len = 1 + data.size() + (status ? 1U : 0U);
  if (len + kFrameOverheadBytes > kMaxFrameBytes) {
    throw std::invalid_argument(
        fmt::format("LMS telegram of {} bytes exceeds {}", len + kFrameOverheadBytes,
                    kMaxFrameBytes));
  }
  std::vector<std::uint8_t> f;
  f.reserve(len + kFrameOverheadBytes);
  f.push_back(kStx);
  f.push_back(address);
  f.push_back(static_cast<std::uint8_t>(len & 0xFFU));
  f.push_back(static_cast<std::uint8_t>(len >> 8));
  f.push_back(command);
  f.insert(f.end(), data.begin(), data.end());
  if (status) f.push_back(*status);
  const std::uint16_t crc = crc16(f);
  f.push_back(static_cast<std::uint8_t>(crc & 0xFFU));
  f.push_back(static_cast<std::uint8_t>(crc >> 8));
  return f;
}

std::vector<std::uint8_t> measured_values_frame(std::span<const std::uint16_t> values,
                                                Unit unit, std::uint8_t status) {
  if (values.size() > 0x3FF) throw std::invalid_argument("LMS value count exceeds 10 bits");
  const auto info = static_cast<std::uint16_t>(values.size() |
                                               (static_cast<unsigned>(unit) << 14));
  std::vector<std::uint8_t> data;
  data.reserve(2 + 2 * values.size());
  data.push_back(static_cast<std::uint8_t>(info & 0xFFU));
  data.push_back(static_cast<std::uint8_t>(info >> 8));
  for (const std::uint16_t v : values) {
    data.push_back(static_cast<std::uint8_t>(v & 0xFFU));
    data.push_back(static_cast<std::uint8_t>(v >> 8));
  }
  return make_frame(kScannerAddress, 0xB0, data, status);
}

TimeNs byte_time_ns(std::uint32_t baud) {
  if (baud == 0) throw std::invalid_argument("baud rate 0");
  // 8N1: start bit, 8 data bits, stop bit.
  return static_cast<TimeNs>((10'000'000'000LL + baud / 2) / baud);
}

std::uint32_t baud_of_code(std::uint8_t code) {
  switch (code) {
    case kBaud9600: return 9600;
    case kBaud19200: return 19200;
    case kBaud38400: return 38400;
    case kBaud500k: return 500000;
    default: return 0;
  }
}

// ---------------------------------------------------------------- parser

std::vector<Telegram> TelegramParser::feed(std::span<const std::uint8_t> bytes) {
  std::vector<Telegram> out;
  feed(bytes, out);
  return out;
}

void TelegramParser::feed(std::span<const std::uint8_t> bytes, std::vector<Telegram>& out) {
  // Bytes a reject() put back come first, then the rest of the input, in order.
  std::size_t i = 0;
  for (;;) {
    std::uint8_t b;
    if (!pending_.empty()) {
      b = pending_.front();
      pending_.pop_front();
    } else if (i < bytes.size()) {
      b = bytes[i++];
    } else {
      return;
    }
    step(b, out);
  }
}

void TelegramParser::reject() {
  // Drop the STX and look again at everything after it: a real frame may start inside.
  ++discarded_;
  pending_.insert(pending_.begin(), buf_.begin() + 1, buf_.end());
  buf_.clear();
}

void TelegramParser::step(std::uint8_t b, std::vector<Telegram>& out) {
  if (buf_.empty()) {
    if (b == kStx) {
      buf_.push_back(b);
    } else if (b == kAck) {
      ++acks_;
    } else if (b == kNak) {
      ++naks_;
    } else {
      ++discarded_;
    }
    return;
  }
  buf_.push_back(b);
  if (buf_.size() == 2) {
    if (b != address_) reject();
    return;
  }
  if (buf_.size() < 4) return;
  const std::size_t len = buf_[2] | (static_cast<std::size_t>(buf_[3]) << 8);
  if (buf_.size() == 4) {
    const std::size_t min_len = with_status_ ? 2 : 1;
    if (len < min_len || len + kFrameOverheadBytes > kMaxFrameBytes) {
      ++length_errors_;
      reject();
    }
    return;
  }
  if (buf_.size() < len + kFrameOverheadBytes) return;
  const std::size_t body_end = buf_.size() - 2;
  const std::uint16_t want = crc16(std::span(buf_.data(), body_end));
  const auto got = static_cast<std::uint16_t>(buf_[body_end] | (buf_[body_end + 1] << 8));
  if (want != got) {
    ++crc_errors_;
    reject();
    return;
  }
  Telegram t;
  t.address = buf_[1];
  t.command = buf_[4];
  const std::size_t data_end = with_status_ ? body_end - 1 : body_end;
  t.data.assign(buf_.begin() + 5, buf_.begin() + static_cast<std::ptrdiff_t>(data_end));
  t.status = with_status_ ? buf_[body_end - 1] : 0;
  buf_.clear();
  ++telegrams_;
  out.push_back(std::move(t));
}

std::optional<MeasuredValues> decode_measured_values(const Telegram& telegram) {
  if (telegram.command != 0xB0 || telegram.data.size() < 2) return std::nullopt;
  const unsigned info = telegram.data[0] | (telegram.data[1] << 8);
  const std::size_t count = info & 0x3FFU;
  if (telegram.data.size() != 2 + 2 * count) return std::nullopt;
  MeasuredValues mv;
  mv.unit = ((info >> 14) & 0x3U) == 1 ? Unit::mm : Unit::cm;
  mv.partial_scan = ((info >> 13) & 1U) != 0;
  mv.partial_scan_number = static_cast<int>((info >> 11) & 0x3U);
  mv.values.resize(count);
  for (std::size_t i = 0; i < count; ++i) {
    mv.values[i] = static_cast<std::uint16_t>(telegram.data[2 + 2 * i] |
                                              (telegram.data[3 + 2 * i] << 8));
  }
  return mv;
}

// ---------------------------------------------------------------- scanner

bool ScanConfig::valid() const {
  if (angle_deg == 180) return resolution_cdeg == 100 || resolution_cdeg == 50;
  if (angle_deg == 100) {
    return resolution_cdeg == 100 || resolution_cdeg == 50 || resolution_cdeg == 25;
  }
  return false;
}

Lms291::Lms291(RangeSource source, ScanConfig config)
    : source_(std::move(source)), config_(config) {
  if (!config_.valid()) {
    throw std::invalid_argument(fmt::format("LMS291: no {} deg / {} cdeg configuration",
                                            config_.angle_deg, config_.resolution_cdeg));
  }
  if (baud_of_code(kBaud9600) != config_.baud && baud_of_code(kBaud19200) != config_.baud &&
      baud_of_code(kBaud38400) != config_.baud && baud_of_code(kBaud500k) != config_.baud) {
    throw std::invalid_argument(fmt::format("LMS291: unsupported baud rate {}", config_.baud));
  }
}

void Lms291::send(TimeNs t_ns, std::span<const std::uint8_t> bytes) {
  const TimeNs per_byte = byte_time_ns(config_.baud);
  TimeNs t = std::max(t_ns, line_free_ns_);
  for (const std::uint8_t b : bytes) {
    t += per_byte;
    out_.push_back({t, b});
  }
  line_free_ns_ = t;
}

void Lms291::reply(TimeNs t_ns, std::uint8_t command, std::span<const std::uint8_t> data) {
  const std::uint8_t ack = kAck;
  send(t_ns, std::span(&ack, 1));
  const auto frame = make_frame(kScannerAddress, static_cast<std::uint8_t>(command + 0x80),
                                data, kStatusOk);
  send(t_ns, frame);
}

std::vector<std::uint8_t> Lms291::scan_frame(TimeNs t_ns) {
  const std::vector<double> ranges_m = source_(t_ns, config_);
  const int n = config_.value_count();
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(n), kValueOverflow);
  const double per_m = config_.unit == Unit::mm ? 1000.0 : 100.0;
  // Distances above 8183 units collide with the reserved codes: report them as overflow.
  constexpr double kMaxUnits = 8183.0;
  for (int i = 0; i < n && i < static_cast<int>(ranges_m.size()); ++i) {
    const double u = ranges_m[static_cast<std::size_t>(i)] * per_m;
    if (std::isfinite(u) && u >= 0.0 && u <= kMaxUnits) {
      raw[static_cast<std::size_t>(i)] = static_cast<std::uint16_t>(std::lround(u));
    }
  }
  ++scans_sent_;
  return measured_values_frame(raw, config_.unit);
}

namespace {
// First mirror boundary of a complete scan at or after t (scans complete every
// turns x 13.33 ms from time 0).
TimeNs next_scan_boundary(TimeNs t, int turns) {
  const TimeNs period = kMirrorPeriodNs * turns;
  return ((t + period - 1) / period) * period;
}
}  // namespace

void Lms291::generate_until(TimeNs t_ns) {
  while (continuous_ && !failed_) {
    const TimeNs at = next_scan_boundary(line_free_ns_, config_.turns_per_scan());
    if (at > t_ns) return;
    send(at, scan_frame(at));
  }
}

void Lms291::host_write(TimeNs t_ns, std::span<const std::uint8_t> bytes) {
  const TimeNs per_byte = byte_time_ns(config_.baud);
  TimeNs t = std::max(t_ns, host_free_ns_);
  for (const std::uint8_t b : bytes) {
    t += per_byte;
    for (const Telegram& request : host_parser_.feed(std::span(&b, 1))) {
      generate_until(t);
      if (!failed_) handle_request(t, request);
    }
  }
  host_free_ns_ = t;
}

void Lms291::handle_request(TimeNs t_ns, const Telegram& request) {
  const auto& d = request.data;
  switch (request.command) {
    case kCmdMode: {
      if (d.empty()) break;
      const std::uint8_t mode = d[0];
      const std::uint8_t ok = 0x00;
      if (const std::uint32_t baud = baud_of_code(mode); baud != 0) {
        reply(t_ns, kCmdMode, std::span(&ok, 1));  // sent at the old rate
        config_.baud = baud;
        return;
      }
      if (mode == kModeContinuous || mode == kModeStop || mode == kModeConfig) {
        reply(t_ns, kCmdMode, std::span(&ok, 1));
        continuous_ = mode == kModeContinuous;
        return;
      }
      break;
    }
    case kCmdRequestValues: {
      if (d.size() != 1 || d[0] != 0x01) break;
      const std::uint8_t ack = kAck;
      send(t_ns, std::span(&ack, 1));
      const TimeNs at = next_scan_boundary(std::max(t_ns, line_free_ns_),
                                           config_.turns_per_scan());
      send(at, scan_frame(at));
      return;
    }
    case kCmdStatus: {
      // Status block (152 bytes): software version, operating mode, status; the
      // remaining calibration fields are not emulated and read zero.
      std::vector<std::uint8_t> block(152, 0);
      const std::string version = "V02.30 ";
      std::copy(version.begin(), version.end(), block.begin());
      block[7] = continuous_ ? kModeContinuous : kModeStop;
      block[8] = 0x00;  // no fault
      reply(t_ns, kCmdStatus, block);
      return;
    }
    case kCmdType: {
      const std::string type = "LMS291;S05;V02.30";
      reply(t_ns, kCmdType, std::vector<std::uint8_t>(type.begin(), type.end()));
      return;
    }
    case kCmdVariant: {
      if (d.size() != 4) break;
      ScanConfig want = config_;
      want.angle_deg = d[0] | (d[1] << 8);
      want.resolution_cdeg = d[2] | (d[3] << 8);
      const bool ok = want.valid();
      if (ok) config_ = want;
      const std::uint8_t r[5] = {
          static_cast<std::uint8_t>(ok ? 0x01 : 0x00),
          static_cast<std::uint8_t>(config_.angle_deg & 0xFF),
          static_cast<std::uint8_t>(config_.angle_deg >> 8),
          static_cast<std::uint8_t>(config_.resolution_cdeg & 0xFF),
          static_cast<std::uint8_t>(config_.resolution_cdeg >> 8)};
      reply(t_ns, kCmdVariant, r);
      return;
    }
    default:
      break;
  }
  const std::uint8_t nak = kNak;
  send(t_ns, std::span(&nak, 1));
}

std::vector<std::uint8_t> Lms291::read_until(TimeNs t_ns) {
  std::vector<std::uint8_t> bytes;
  read_until(t_ns, bytes);
  return bytes;
}

void Lms291::read_until(TimeNs t_ns, std::vector<std::uint8_t>& out) {
  generate_until(t_ns);
  out.clear();
  std::size_t end = out_head_;
  while (end < out_.size() && out_[end].done_ns <= t_ns) ++end;
  out.reserve(end - out_head_);
  for (std::size_t i = out_head_; i < end; ++i) out.push_back(out_[i].byte);
  out_head_ = end;
  if (out_head_ == out_.size()) {
    out_.clear();
    out_head_ = 0;
  } else if (out_head_ >= 4096 && out_head_ * 2 >= out_.size()) {
    out_.erase(out_.begin(), out_.begin() + static_cast<std::ptrdiff_t>(out_head_));
    out_head_ = 0;
  }
}

TimeNs Lms291::next_byte_time_ns() const {
  if (out_head_ < out_.size()) return out_[out_head_].done_ns;
  if (continuous_ && !failed_) {
    return next_scan_boundary(line_free_ns_, config_.turns_per_scan()) +
           byte_time_ns(config_.baud);
  }
  return INT64_MAX;
}

}  // namespace hil::bench::lms
