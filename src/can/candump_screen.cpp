#include "can/candump_screen.hpp"

#include <array>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include "can/fixed_point.hpp"
#include "can/trace_error.hpp"

namespace hil::can {
namespace {

constexpr std::size_t kLookAheadFrames = 4096;
constexpr std::size_t kAbsoluteSecondsDigits = 7;

bool blank(char c) { return c == ' ' || c == '\t'; }

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Splits off the next blank-separated token of `rest`.
std::string_view take(std::string_view& rest) {
  std::size_t i = 0;
  while (i < rest.size() && blank(rest[i])) ++i;
  std::size_t j = i;
  while (j < rest.size() && !blank(rest[j])) ++j;
  const std::string_view token = rest.substr(i, j - i);
  rest.remove_prefix(j);
  return token;
}

bool is_length_token(std::string_view t) {
  return t.size() >= 3 && ((t.front() == '[' && t.back() == ']') || (t.front() == '{' && t.back() == '}'));
}

}  // namespace

bool is_candump_screen_line(std::string_view line) {
  std::size_t i = 0;
  while (i < line.size() && blank(line[i])) ++i;
  line.remove_prefix(i);
  if (line.size() < 3 || line[0] != '(' || hex_value(line[1]) < 0 || line[1] > '9') return false;
  const std::size_t close = line.find(')');
  if (close == std::string_view::npos) return false;
  std::string_view rest = line.substr(close + 1);
  if (rest.find('#') != std::string_view::npos) return false;
  for (int k = 0; k < 6; ++k) {
    const std::string_view t = take(rest);
    if (t.empty()) return false;
    if (k >= 2 && is_length_token(t)) return true;
  }
  return false;
}

CandumpScreenReader::CandumpScreenReader(const std::string& path) : CandumpScreenReader(InputFile(path)) {}

CandumpScreenReader::CandumpScreenReader(InputFile file) : file_(std::move(file)) {
  // Choose the time mode from the first frame lines, looked at through the read buffer
  // so that a pipe or FIFO is read once.
  std::string_view ahead = file_.peek(file_.buffer_size());
  std::uint64_t number = 0;
  std::size_t frames = 0;
  std::int64_t last = std::numeric_limits<std::int64_t>::min();
  bool relative = false, decreasing = false;
  TimedFrame scratch;
  while (frames < kLookAheadFrames && !ahead.empty()) {
    const std::size_t nl = ahead.find('\n');
    if (nl == std::string_view::npos) break;  // a partial last line: judged when read
    std::string_view line = ahead.substr(0, nl);
    ahead.remove_prefix(nl + 1);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    ++number;
    std::int64_t t = 0;
    if (!parse(line, scratch, t, number, nullptr, nullptr)) continue;
    if (frames == 0) {
      std::size_t i = line.find('(') + 1;
      std::size_t digits = 0;
      while (i + digits < line.size() && line[i + digits] >= '0' && line[i + digits] <= '9') ++digits;
      relative = digits < kAbsoluteSecondsDigits;
    }
    if (t < last) decreasing = true;
    last = t;
    ++frames;
  }
  times_ = !relative ? Times::absolute : decreasing ? Times::delta : Times::since_start;
}

void CandumpScreenReader::fail(std::uint64_t line, std::string_view text, std::string_view at,
                               const std::string& message) const {
  const std::uint64_t column =
      at.data() != nullptr && at.data() >= text.data() && at.data() <= text.data() + text.size()
          ? static_cast<std::uint64_t>(at.data() - text.data()) + 1
          : text.size() + 1;
  throw TraceParseError(file_.path(), line, column, message);
}

bool CandumpScreenReader::next(TimedFrame& out) {
  std::string_view line;
  while (file_.read_line(line)) {
    ++line_;
    std::int64_t t = 0;
    if (!parse(line, out, t, line_, &interface_, &direction_)) {
      ++skipped_;
      continue;
    }
    if (times_ == Times::delta) {
      if (t > std::numeric_limits<std::int64_t>::max() - sum_ns_) {
        fail(line_, line, line, "the times of -td add up beyond what int64 nanoseconds hold");
      }
      sum_ns_ += t;
      t = sum_ns_;
    }
    out.time_ns = t;
    ++frames_;
    return true;
  }
  return false;
}

bool CandumpScreenReader::parse(std::string_view line, TimedFrame& out, std::int64_t& time_ns,
                                std::uint64_t number, std::string* interface, char* direction) const {
  std::size_t i = 0;
  while (i < line.size() && blank(line[i])) ++i;
  if (i == line.size() || line[i] != '(') return false;
  const std::string_view full = line;
  ++i;
  // Timestamp: seconds '.' 1 to 9 decimals, within int64 ns.
  const std::size_t sec_begin = i;
  const DecimalDigits d = scan_decimal(line.substr(i));
  std::int64_t unused = 0;
  if (d.whole_overflow || !fixed_point_value(d.whole, 0, 0, 9, unused)) {  // the seconds alone
    fail(number, full, full.substr(sec_begin), "timestamp seconds out of range");
  }
  if (d.whole_digits == 0) fail(number, full, full.substr(i), "expected the seconds of the timestamp after '('");
  i += d.whole_digits;
  if (!d.point && i < line.size() && line[i] == '-') {
    fail(number, full, full.substr(sec_begin), "a date (candump -tA, local time) is not supported: use -ta, -td or -tz");
  }
  if (!d.point) fail(number, full, full.substr(i), "expected '.' in the timestamp");
  const std::size_t frac_begin = sec_begin + d.fraction_begin();
  if (d.fraction_digits < 1 || d.fraction_digits > 9) {
    fail(number, full, full.substr(frac_begin), "expected 1 to 9 decimals in the timestamp");
  }
  if (!fixed_point_value(d, 9, time_ns)) fail(number, full, full.substr(sec_begin), "timestamp seconds out of range");
  i = sec_begin + d.length;
  if (i == line.size() || line[i] != ')') fail(number, full, full.substr(i), "expected ')' after the timestamp");
  ++i;

  std::string_view rest = line.substr(i);
  const std::string_view name = take(rest);
  if (name.empty()) fail(number, full, rest, "expected an interface name after the timestamp");
  if (name.size() > 15) fail(number, full, name, "interface name longer than 15 characters");
  std::string_view token = take(rest);
  char dir = 0;
  std::uint8_t fd_flags = 0;
  if (token == "RX" || token == "TX") {
    dir = token[0] == 'R' ? 'R' : 'T';
    const std::string_view b = take(rest);
    const std::string_view e = take(rest);
    if ((b != "-" && b != "B") || (e != "-" && e != "E")) {
      fail(number, full, b, "expected the flags of candump -x after RX/TX: '- -', 'B -', '- E' or 'B E'");
    }
    fd_flags = static_cast<std::uint8_t>((b == "B" ? kCanFdBrs : 0) | (e == "E" ? kCanFdEsi : 0));
    token = take(rest);
  }
  // Identifier.
  const std::string_view id_text = token;
  if (id_text.size() != 3 && id_text.size() != 8) {
    fail(number, full, id_text.empty() ? rest : id_text,
         fmt::format("expected the identifier: 3 hex digits (standard) or 8 (extended), found '{}'", id_text));
  }
  std::uint32_t can_id = 0;
  for (char c : id_text) {
    const int v = hex_value(c);
    if (v < 0) fail(number, full, id_text, fmt::format("expected a hex identifier, found '{}'", id_text));
    can_id = can_id << 4 | static_cast<std::uint32_t>(v);
  }
  if (id_text.size() == 3) {
    if (can_id > kMaxStandardId) fail(number, full, id_text, "standard identifier above 7FF");
  } else if ((can_id & kSocketCanErrFlag) == 0) {
    if (can_id > kMaxExtendedId) fail(number, full, id_text, "extended identifier above 1FFFFFFF");
    can_id |= kSocketCanEffFlag;
  } else if ((can_id & 0xC0000000U) != 0) {
    fail(number, full, id_text, "error frame identifier with bits above CAN_ERR_FLAG");
  }
  // Length: [n] classical, [nn] CAN FD, {X} classical DLC (-8).
  const std::string_view len_text = take(rest);
  if (!is_length_token(len_text)) {
    fail(number, full, len_text.empty() ? rest : len_text,
         fmt::format("expected the length '[n]', '[nn]' (CAN FD) or '{{X}}' (DLC), found '{}'", len_text));
  }
  const std::string_view digits = len_text.substr(1, len_text.size() - 2);
  bool fd = false;
  std::uint32_t len = 0, dlc = 0;
  if (len_text.front() == '{') {
    const int v = digits.size() == 1 ? hex_value(digits[0]) : -1;
    if (v < 0) fail(number, full, len_text, fmt::format("expected one hex DLC digit in '{}'", len_text));
    dlc = static_cast<std::uint32_t>(v);
    len = dlc > kMaxDlc ? kMaxDlc : dlc;
  } else {
    for (char c : digits) {
      if (c < '0' || c > '9') fail(number, full, len_text, fmt::format("expected a decimal length in '{}'", len_text));
      len = len * 10 + static_cast<std::uint32_t>(c - '0');
    }
    fd = digits.size() == 2;
    if (digits.size() > 2 || (fd ? len > kMaxFdData : len > kMaxDlc)) {
      fail(number, full, len_text, fmt::format("length {}: at most {}", len_text, fd ? 64 : 8));
    }
    dlc = len;
  }
  const std::string_view after = rest;
  std::string_view peek = after;
  if (take(peek) == "remote") {
    if (fd) fail(number, full, after, "CAN FD has no remote frames");
    if (take(peek) != "request") fail(number, full, after, "expected 'remote request'");
    const std::array<std::uint8_t, 8> none{};
    out.frame = Frame::from_socketcan(can_id | kSocketCanRtrFlag, static_cast<std::uint8_t>(len), none.data());
    out.frame.dlc = static_cast<std::uint8_t>(dlc);
    rest = peek;
  } else {
    std::array<std::uint8_t, kMaxFdData> bytes{};
    for (std::uint32_t k = 0; k < len; ++k) {
      const std::string_view b = take(rest);
      if (b.size() != 2 || hex_value(b[0]) < 0 || hex_value(b[1]) < 0) {
        fail(number, full, b.empty() ? rest : b,
             b.empty() ? fmt::format("expected {} data bytes, found {}", len, k)
                       : fmt::format("expected a data byte (two hex digits), found '{}'", b));
      }
      bytes[k] = static_cast<std::uint8_t>(hex_value(b[0]) << 4 | hex_value(b[1]));
    }
    try {
      if (fd) {
        out.frame = Frame::from_socketcan_fd(can_id, static_cast<std::uint8_t>(len), fd_flags, bytes.data());
      } else {
        out.frame = Frame::from_socketcan(can_id, static_cast<std::uint8_t>(len), bytes.data(),
                                          static_cast<std::uint8_t>(dlc > kMaxDlc ? dlc : 0));
      }
    } catch (const std::invalid_argument& e) {
      fail(number, full, id_text, e.what());
    }
  }
  // What may follow: the ASCII column of -a and ERRORFRAME.
  std::string_view tail = rest;
  while (!tail.empty() && blank(tail.front())) tail.remove_prefix(1);
  if (!tail.empty() && tail.front() != '\'' && !tail.starts_with("ERRORFRAME")) {
    fail(number, full, tail, fmt::format("unexpected text after the frame: '{}'", tail));
  }
  if (interface != nullptr) interface->assign(name);
  if (direction != nullptr) *direction = dir;
  return true;
}

}  // namespace hil::can
