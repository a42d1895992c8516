#include "can/trc.hpp"

#include <linux/can/error.h>

#include <limits>

#include <fmt/format.h>

#include "can/fixed_point.hpp"
#include "can/trace_error.hpp"

namespace hil::can {
namespace {

// Blank-separated tokens of one line, as views into it (no allocation).
struct Tokens {
  static constexpr std::size_t kMax = 80;
  std::array<std::string_view, kMax> token{};
  std::size_t count = 0;
  bool overflow = false;
  explicit Tokens(std::string_view line) {
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      if (i == line.size()) break;
      const std::size_t start = i;
      while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
      if (count == kMax) {
        overflow = true;
        break;
      }
      token[count++] = line.substr(start, i - start);
    }
  }
  std::string_view operator[](std::size_t i) const { return i < count ? token[i] : std::string_view{}; }
};

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool parse_decimal(std::string_view s, std::uint32_t max, std::uint32_t& out) {
  if (s.empty() || s.size() > 9) return false;
  std::uint32_t v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + static_cast<std::uint32_t>(c - '0');
  }
  if (v > max) return false;
  out = v;
  return true;
}

enum class Decimal { ok, malformed, out_of_range };

// A time offset in ms with up to 6 decimals, as ns.
Decimal parse_offset_ms(std::string_view s, std::int64_t& ns) {
  const DecimalDigits d = scan_decimal(s);
  if (d.length != s.size() || d.whole_digits == 0 || d.fraction_digits > 6) return Decimal::malformed;
  return fixed_point_value(d, 6, ns) ? Decimal::ok : Decimal::out_of_range;
}

// What is wrong with the offset `text`, or "" when it was read.
std::string offset_error(Decimal parsed, std::string_view text) {
  if (parsed == Decimal::malformed) {
    return fmt::format("expected the time offset in ms (up to 6 decimals), found '{}'", text);
  }
  if (parsed == Decimal::out_of_range) {
    return fmt::format("time offset '{}' ms: beyond what int64 nanoseconds hold", text);
  }
  return {};
}

// ;$STARTTIME: days since 1899-12-30 (an OLE automation date) as ns since 1970, rounded
// to the nearest ns: up to 18 decimals, within int64 ns (1677-09-21 to 2262-04-11).
Decimal parse_start_days(std::string_view s, std::int64_t& ns) {
  const DecimalDigits d = scan_decimal(s);
  if (d.length != s.size() || d.whole_digits == 0 || d.fraction_digits > 18) return Decimal::malformed;
  if (d.whole_overflow) return Decimal::out_of_range;
  __extension__ typedef __int128 i128;  // exact products of 18-digit fractions
  constexpr std::int64_t kNsPerDay = 86'400'000'000'000;
  constexpr std::int64_t kDaysTo1970 = 25'569;  // 1899-12-30 to 1970-01-01
  const i128 den = kPow10[d.fraction_digits];
  const i128 frac_ns = (static_cast<i128>(d.fraction) * kNsPerDay + den / 2) / den;
  const i128 v = (static_cast<i128>(d.whole) - kDaysTo1970) * kNsPerDay + frac_ns;
  if (v > std::numeric_limits<std::int64_t>::max() || v < std::numeric_limits<std::int64_t>::min()) {
    return Decimal::out_of_range;
  }
  ns = static_cast<std::int64_t>(v);
  return Decimal::ok;
}

bool is_fd_type(std::string_view t) { return t == "FD" || t == "FB" || t == "FE" || t == "BI"; }

}  // namespace

TrcReader::TrcReader(const std::string& path) : TrcReader(InputFile(path)) {}
TrcReader::TrcReader(InputFile file) : file_(std::move(file)) { column_.fill(-1); }

void TrcReader::fail(std::string_view line, std::string_view at, const std::string& message) const {
  const std::uint64_t column =
      at.data() != nullptr && at.data() >= line.data() && at.data() <= line.data() + line.size()
          ? static_cast<std::uint64_t>(at.data() - line.data()) + 1
          : line.size() + 1;
  throw TraceParseError(file_.path(), line_, column, message);
}

bool TrcReader::next(TimedFrame& out) {
  std::string_view line;
  while (file_.read_line(line)) {
    ++line_;
    if (parse(line, out)) {
      ++frames_;
      return true;
    }
  }
  return false;
}

void TrcReader::directive(std::string_view line) {
  const std::size_t eq = line.find('=');
  const std::string_view key = line.substr(0, eq);
  std::string_view value = eq == std::string_view::npos ? std::string_view{} : line.substr(eq + 1);
  while (!value.empty() && (value.back() == ' ' || value.back() == '\t')) value.remove_suffix(1);
  if (key == ";$FILEVERSION") {
    static constexpr std::pair<std::string_view, int> kVersions[] = {
        {"1.0", 100}, {"1.1", 101}, {"1.2", 102}, {"1.3", 103}, {"2.0", 200}, {"2.1", 201}};
    for (const auto& [text, v] : kVersions) {
      if (value == text) {
        version_ = v;
        return;
      }
    }
    fail(line, value, fmt::format("TRC file version '{}': expected 1.0, 1.1, 1.2, 1.3, 2.0 or 2.1", value));
  } else if (key == ";$STARTTIME") {
    const Decimal parsed = parse_start_days(value, start_ns_);
    if (parsed == Decimal::malformed) {
      fail(line, value, fmt::format("start time '{}': expected days since 1899-12-30 as a decimal number", value));
    }
    if (parsed == Decimal::out_of_range) {
      fail(line, value, fmt::format("start time '{}': beyond what int64 nanoseconds since 1970 hold", value));
    }
  } else if (key == ";$COLUMNS") {
    column_.fill(-1);
    column_count_ = 0;
    std::size_t i = 0;
    while (i <= value.size()) {
      const std::size_t comma = std::min(value.find(',', i), value.size());
      const std::string_view name = value.substr(i, comma - i);
      static constexpr std::string_view kNames = "NOTBIdRLlD";
      const std::size_t c = name.size() == 1 ? kNames.find(name[0]) : std::string_view::npos;
      if (c == std::string_view::npos) {
        fail(line, name, fmt::format("unknown column '{}': expected one of N, O, T, B, I, d, R, L, l, D", name));
      }
      if (column_[c] >= 0) fail(line, name, fmt::format("column '{}' named twice", name));
      column_[c] = column_count_++;
      i = comma + 1;
    }
    for (auto [c, name] : {std::pair{kO, "O"}, std::pair{kT, "T"}, std::pair{kI, "I"}, std::pair{kD, "D"}}) {
      if (column_[c] < 0) fail(line, value, fmt::format("the columns lack '{}'", name));
    }
    if (column_[kL] < 0 && column_[kl] < 0) fail(line, value, "the columns lack 'L' (DLC) or 'l' (length)");
    if (column_[kD] != column_count_ - 1) fail(line, value, "the data column 'D' must come last");
    columns_seen_ = true;
  }
}

bool TrcReader::parse(std::string_view line, TimedFrame& out) {
  std::size_t i = line.find_first_not_of(" \t");
  if (i == std::string_view::npos) return false;
  if (line[i] == ';') {
    if (line.substr(i, 2) == ";$") directive(line.substr(i));
    return false;
  }
  data_seen_ = true;
  return version_ >= 200 ? parse_v2(line, out) : parse_v1(line, out);
}

bool TrcReader::parse_v1(std::string_view line, TimedFrame& out) {
  const Tokens t(line);
  if (t.overflow) fail(line, t[Tokens::kMax - 1], "too many fields in the line");
  if (t[0].empty() || t[0].back() != ')') {
    fail(line, t[0], fmt::format("expected a message number ending in ')', found '{}'", t[0]));
  }
  std::int64_t offset = 0;
  if (const std::string e = offset_error(parse_offset_ms(t[1], offset), t[1]); !e.empty()) fail(line, t[1], e);
  std::size_t at = 2;
  std::string_view bus = "1";
  std::string_view type = "Rx";
  if (version_ >= 102) bus = t[at++];
  if (version_ >= 101) type = t[at++];
  if (type != "Rx" && type != "Tx") {
    ++skipped_;  // Warng, Error and other events
    return false;
  }
  const std::string_view id_text = t[at++];
  if (version_ == 100 && id_text == "FFFFFFFF") {
    ++skipped_;  // bus information
    return false;
  }
  if (version_ >= 103) ++at;  // reserved '-'
  const std::string_view dlc_text = t[at++];
  // Identifier: hex, more than 4 digits for 29 bits.
  if (id_text.empty() || id_text.size() > 8) {
    fail(line, id_text, fmt::format("expected the identifier (hex), found '{}'", id_text));
  }
  std::uint32_t id = 0;
  for (char c : id_text) {
    const int v = hex_value(c);
    if (v < 0) fail(line, id_text, fmt::format("expected the identifier (hex), found '{}'", id_text));
    id = id << 4 | static_cast<std::uint32_t>(v);
  }
  const bool extended = id_text.size() > 4;
  if (!id_in_range(id, extended)) {
    fail(line, id_text, fmt::format("identifier {} does not fit {} bits{}", id_text, extended ? 29 : 11, extended ? "" : " (a 29-bit identifier has more than 4 digits)"));
  }
  std::uint32_t dlc = 0;
  if (!parse_decimal(dlc_text, kMaxDlcCode, dlc)) {
    fail(line, dlc_text, fmt::format("expected a DLC from 0 to 15, found '{}'", dlc_text));
  }
  if (t[at] == "RTR") {
    out.frame = Frame::make_remote(id, 0, extended);
    out.frame.dlc = static_cast<std::uint8_t>(dlc);
    ++at;
  } else {
    std::array<std::uint8_t, 8> bytes{};
    const std::uint8_t n = classical_dlc_to_length(static_cast<std::uint8_t>(dlc));
    for (std::uint8_t k = 0; k < n; ++k) {
      const std::string_view b = t[at++];
      if (b.size() != 2 || hex_value(b[0]) < 0 || hex_value(b[1]) < 0) {
        fail(line, b, b.empty() ? fmt::format("expected {} data bytes, found {}", n, k)
                                : fmt::format("expected a data byte (two hex digits), found '{}'", b));
      }
      bytes[k] = static_cast<std::uint8_t>(hex_value(b[0]) << 4 | hex_value(b[1]));
    }
    out.frame = Frame::make_data_dlc(id, static_cast<std::uint8_t>(dlc), std::span<const std::uint8_t>(bytes.data(), n),
                                     extended);
  }
  if (at < t.count) fail(line, t[at], fmt::format("unexpected text after the data: '{}'", t[at]));
  if (__builtin_add_overflow(start_ns_, offset, &out.time_ns)) fail(line, t[1], "time beyond what int64 nanoseconds hold");
  bus_.assign(bus);
  direction_ = version_ >= 101 ? type[0] : '\0';
  return true;
}

bool TrcReader::parse_v2(std::string_view line, TimedFrame& out) {
  if (!columns_seen_) fail(line, line, "a version 2 file needs its ;$COLUMNS line before the first frame");
  const Tokens t(line);
  if (t.overflow) fail(line, t[Tokens::kMax - 1], "too many fields in the line");
  const auto col = [&](Column c) { return column_[c] < 0 ? std::string_view{} : t[static_cast<std::size_t>(column_[c])]; };
  const std::string_view type = col(kT);
  const bool error = type == "ER";
  if (type != "DT" && type != "RR" && !is_fd_type(type) && !error) {
    if (type.empty()) fail(line, line.substr(line.size()), "expected the message type");
    ++skipped_;  // ST (status), EC (error counters), EV (event) and others
    return false;
  }
  std::int64_t offset = 0;
  if (const std::string e = offset_error(parse_offset_ms(col(kO), offset), col(kO)); !e.empty()) fail(line, col(kO), e);
  const std::string_view bus = column_[kB] < 0 ? std::string_view("1") : col(kB);
  if (bus.empty()) fail(line, line.substr(line.size()), "expected the bus number");
  char direction = 0;
  if (column_[kd] >= 0) {
    const std::string_view d = col(kd);
    if (d != "Rx" && d != "Tx") fail(line, d, fmt::format("expected the direction Rx or Tx, found '{}'", d));
    direction = d[0];
  }
  if (TimeNs sum = 0; __builtin_add_overflow(start_ns_, offset, &sum))
    fail(line, col(kO), "time beyond what int64 nanoseconds hold");
  if (error) {
    std::array<std::uint8_t, 8> bytes{};
    bytes[2] = CAN_ERR_PROT_UNSPEC;
    bytes[3] = CAN_ERR_PROT_LOC_UNSPEC;
    out.frame = Frame::make_error(CAN_ERR_PROT | CAN_ERR_BUSERROR, bytes);
  } else {
    const std::string_view id_text = col(kI);
    if (id_text.empty() || id_text.size() > 8) {
      fail(line, id_text.empty() ? line.substr(line.size()) : id_text,
           fmt::format("expected the identifier (hex), found '{}'", id_text));
    }
    std::uint32_t id = 0;
    for (char c : id_text) {
      const int v = hex_value(c);
      if (v < 0) fail(line, id_text, fmt::format("expected the identifier (hex), found '{}'", id_text));
      id = id << 4 | static_cast<std::uint32_t>(v);
    }
    const bool extended = id_text.size() > 4;
    if (!id_in_range(id, extended)) {
      fail(line, id_text, fmt::format("identifier {} does not fit {} bits{}", id_text, extended ? 29 : 11, extended ? "" : " (a 29-bit identifier has more than 4 digits)"));
    }
    const bool fd = is_fd_type(type);
    std::uint32_t dlc = 0;
    std::size_t length = 0;
    if (column_[kL] >= 0) {
      if (!parse_decimal(col(kL), kMaxDlcCode, dlc)) {
        fail(line, col(kL), fmt::format("expected a DLC from 0 to 15, found '{}'", col(kL)));
      }
      length = fd ? fd_dlc_to_length(static_cast<std::uint8_t>(dlc)) : classical_dlc_to_length(static_cast<std::uint8_t>(dlc));
    } else {
      std::uint32_t n = 0;
      if (!parse_decimal(col(kl), 64, n) || (fd ? !is_fd_length(n) : n > 8)) {
        fail(line, col(kl), fmt::format("expected a data length ({}), found '{}'",
                                        fd ? "0..8, 12, 16, 20, 24, 32, 48 or 64" : "0 to 8", col(kl)));
      }
      length = n;
      dlc = fd ? fd_length_to_dlc(n) : n;
    }
    if (type == "RR") {
      out.frame = Frame::make_remote(id, 0, extended);
      out.frame.dlc = static_cast<std::uint8_t>(dlc);
    } else {
      std::array<std::uint8_t, kMaxFdData> bytes{};
      auto at = static_cast<std::size_t>(column_[kD]);
      for (std::size_t k = 0; k < length; ++k) {
        const std::string_view b = t[at++];
        if (b.size() != 2 || hex_value(b[0]) < 0 || hex_value(b[1]) < 0) {
          fail(line, b.empty() ? line.substr(line.size()) : b,
               b.empty() ? fmt::format("expected {} data bytes, found {}", length, k)
                         : fmt::format("expected a data byte (two hex digits), found '{}'", b));
        }
        bytes[k] = static_cast<std::uint8_t>(hex_value(b[0]) << 4 | hex_value(b[1]));
      }
      if (at < t.count) fail(line, t[at], fmt::format("unexpected text after the data: '{}'", t[at]));
      const std::span<const std::uint8_t> payload(bytes.data(), length);
      if (fd) {
        out.frame = Frame::make_fd(id, payload, extended, type == "FB" || type == "BI", type == "FE" || type == "BI");
      } else {
        out.frame = Frame::make_data_dlc(id, static_cast<std::uint8_t>(dlc), payload, extended);
      }
    }
  }
  out.time_ns = start_ns_ + offset;
  bus_.assign(bus);
  direction_ = direction;
  return true;
}

}  // namespace hil::can
