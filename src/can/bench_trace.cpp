#include "can/bench_trace.hpp"

#include <charconv>
#include <cstring>
#include <iterator>
#include <string_view>
#include <vector>

#include <fmt/compile.h>
#include <fmt/format.h>

#include "can/cansend.hpp"

namespace hil::can {
namespace {

constexpr const char* kFieldNames[] = {
    "sof", "identifier", "srr", "ide", "identifier-ext", "rtr", "reserved", "dlc", "data",
    "crc", "crc-delimiter", "ack-slot", "ack-delimiter", "eof", "intermission"};

}  // namespace

const char* to_string(FrameField field) {
  const auto i = static_cast<std::size_t>(field);
  return i < std::size(kFieldNames) ? kFieldNames[i] : "unknown";
}

FrameField parse_frame_field(std::string_view name) {
  for (std::size_t i = 0; i < std::size(kFieldNames); ++i) {
    if (name == kFieldNames[i]) return static_cast<FrameField>(i);
  }
  throw std::invalid_argument("unknown frame field '" + std::string(name) + "'");
}

ControllerState parse_controller_state(std::string_view name) {
  for (ControllerState s : {ControllerState::error_active, ControllerState::error_warning,
                            ControllerState::error_passive, ControllerState::bus_off}) {
    if (name == to_string(s)) return s;
  }
  throw std::invalid_argument("unknown controller state '" + std::string(name) +
                              "': expected error-active, error-warning, error-passive or bus-off");
}

namespace {

void format_candump_frame(const Frame& frame, std::string& out) {
  char buf[kMaxCansendChars];
  out.append(buf, format_cansend(frame, buf));
}

}  // namespace

TimeNs event_time(const BenchEvent& event) {
  return std::visit(
      [](const auto& e) -> TimeNs {
        using T = std::decay_t<decltype(e)>;
        if constexpr (std::is_same_v<T, BenchFrameEvent>) return e.eof_ns;
        else if constexpr (std::is_same_v<T, BenchErrorEvent>) return e.end_ns;
        else return e.time_ns;
      },
      event);
}

std::string bench_trace_header(TimeNs bit_ns) {
  return fmt::format("# hil-bench-trace {} bit_ns={}\n", kBenchTraceVersion, bit_ns);
}

void format_bench_event(const BenchEvent& event, std::string& out) {
  auto o = std::back_inserter(out);
  std::visit(
      [&](const auto& e) {
        using T = std::decay_t<decltype(e)>;
        if constexpr (std::is_same_v<T, BenchFrameEvent>) {
          // The line of every frame: formatted into one buffer with a compiled format,
          // then appended once.
          char buf[8 * 21 + 6 + kMaxCansendChars];
          char* end = fmt::format_to(buf, FMT_COMPILE("frame {} {} {} {} {} {} {} {} "), e.eof_ns, e.node,
                                     e.buffer, e.queued_ns, e.sof_ns, e.bits, e.lost, e.errors);
          end += format_cansend(e.frame, end);
          out.append(buf, static_cast<std::size_t>(end - buf));
        } else if constexpr (std::is_same_v<T, BenchErrorEvent>) {
          fmt::format_to(o, FMT_COMPILE("error {} {} {} {} {} {} {} {} {} {} {} "), e.end_ns, e.segment, e.node,
                         e.buffer, e.sof_ns, e.flag_ns, e.kind, e.bit, to_string(e.field), e.tec, e.rec);
          format_candump_frame(e.error_frame, out);
        } else if constexpr (std::is_same_v<T, BenchStateEvent>) {
          fmt::format_to(o, FMT_COMPILE("state {} {} {} {} {} {} "), e.time_ns, e.node, to_string(e.from),
                         to_string(e.to), e.tec, e.rec);
          format_candump_frame(e.error_frame, out);
        } else if constexpr (std::is_same_v<T, BenchDropEvent>) {
          fmt::format_to(o, FMT_COMPILE("drop {} {} {} {} {} "), e.time_ns, e.node, e.buffer, e.queued_ns,
                         e.outcome);
          format_candump_frame(e.frame, out);
        } else {
          // An RX overflow: about as many lines as frames when the nodes fall behind.
          char buf[3 * 21 + 12 + kMaxCansendChars];
          char* end = fmt::format_to(buf, FMT_COMPILE("overflow {} {} {} "), e.time_ns, e.node, e.rx_buffer);
          end += format_cansend(e.frame, end);
          out.append(buf, static_cast<std::size_t>(end - buf));
        }
      },
      event);
}

BenchTraceReader::BenchTraceReader(std::istream& in, std::string name)
    : in_(in), name_(std::move(name)) {}

bool BenchTraceReader::read_line() {
  line_.clear();
  std::streambuf* sb = in_.rdbuf();
  for (;;) {
    const int c = sb->sbumpc();
    if (c == std::char_traits<char>::eof()) return !line_.empty();
    if (c == '\n') return true;
    if (line_.size() >= kMaxBenchTraceLine) {
      throw TraceParseError(name_, line_no_ + 1, 0,
                            "a line is longer than " + std::to_string(kMaxBenchTraceLine) + " bytes");
    }
    line_.push_back(static_cast<char>(c));
  }
}

namespace {

struct Fields {
  std::vector<std::string_view> items;
  std::vector<std::size_t> columns;  // 1-based column of each field
};

void split(std::string_view line, Fields& f) {
  f.items.clear();
  f.columns.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && line[i] == ' ') ++i;
    if (i >= line.size()) break;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ') ++i;
    f.items.push_back(line.substr(start, i - start));
    f.columns.push_back(start + 1);
  }
}

}  // namespace

std::optional<BenchEvent> BenchTraceReader::next() {
  Fields f;
  while (read_line()) {
    ++line_no_;
    std::string_view line(line_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty()) continue;
    if (line[0] == '#') {
      const std::string_view tag = "# hil-bench-trace ";
      if (line.substr(0, tag.size()) == tag) {
        const auto pos = line.find("bit_ns=");
        if (pos != std::string_view::npos) {
          std::string_view v = line.substr(pos + 7);
          TimeNs b = 0;
          const auto r = std::from_chars(v.data(), v.data() + v.size(), b);
          if (r.ec != std::errc() || b <= 0) {
            throw TraceParseError(name_, line_no_, pos + 8, "expected a positive bit time after bit_ns=");
          }
          bit_ns_ = b;
        }
        const std::string_view ver = line.substr(tag.size());
        if (ver.substr(0, 1) != std::to_string(kBenchTraceVersion)) {
          throw TraceParseError(name_, line_no_, tag.size() + 1,
                                fmt::format("unsupported bench trace version, expected {}", kBenchTraceVersion));
        }
      }
      continue;
    }
    split(line, f);
    std::size_t k = 0;
    auto fail = [&](std::size_t field, const std::string& what) -> TraceParseError {
      const std::size_t col = field < f.columns.size() ? f.columns[field] : line.size() + 1;
      return TraceParseError(name_, line_no_, col, what);
    };
    auto integer = [&](const char* what) -> std::int64_t {
      if (k >= f.items.size()) throw fail(k, fmt::format("expected {} (an integer), found end of line", what));
      const std::string_view s = f.items[k];
      std::int64_t v = 0;
      const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
      if (r.ec != std::errc() || r.ptr != s.data() + s.size()) {
        throw fail(k, fmt::format("expected {} (an integer), found '{}'", what, s));
      }
      ++k;
      return v;
    };
    auto word = [&](const char* what) -> std::string_view {
      if (k >= f.items.size()) throw fail(k, fmt::format("expected {}, found end of line", what));
      return f.items[k++];
    };
    auto frame = [&](const char* what) -> Frame {
      const std::string_view s = word(what);
      Frame out;
      detail::FrameSyntaxError err;
      const char* end = detail::parse_frame_text(s.data(), s.data() + s.size(), out, err);
      if (end == nullptr) {
        throw TraceParseError(name_, line_no_, f.columns[k - 1] + err.offset,
                              fmt::format("bad {}: {}", what, detail::describe(err)));
      }
      if (end != s.data() + s.size()) throw fail(k - 1, fmt::format("bad {}: trailing characters", what));
      return out;
    };
    auto small = [&](const char* what) { return static_cast<int>(integer(what)); };
    const std::string_view type = word("an event type");
    BenchEvent event;
    if (type == "frame") {
      BenchFrameEvent e;
      e.eof_ns = integer("eof_ns");
      e.node = small("node");
      e.buffer = small("buffer");
      e.queued_ns = integer("queued_ns");
      e.sof_ns = integer("sof_ns");
      e.bits = small("bits");
      e.lost = small("lost rounds");
      e.errors = small("error count");
      e.frame = frame("frame");
      event = e;
    } else if (type == "error") {
      BenchErrorEvent e;
      e.end_ns = integer("end_ns");
      e.segment = small("segment");
      e.node = small("node");
      e.buffer = small("buffer");
      e.sof_ns = integer("sof_ns");
      e.flag_ns = integer("flag_ns");
      e.kind = std::string(word("error kind"));
      e.bit = small("bit");
      try {
        e.field = parse_frame_field(word("frame field"));
      } catch (const std::invalid_argument& ex) {
        throw fail(k - 1, ex.what());
      }
      e.tec = small("tec");
      e.rec = small("rec");
      e.error_frame = frame("error frame");
      event = e;
    } else if (type == "state") {
      BenchStateEvent e;
      e.time_ns = integer("time_ns");
      e.node = small("node");
      try {
        e.from = parse_controller_state(word("state"));
        e.to = parse_controller_state(word("state"));
      } catch (const std::invalid_argument& ex) {
        throw fail(k - 1, ex.what());
      }
      e.tec = small("tec");
      e.rec = small("rec");
      e.error_frame = frame("error frame");
      event = e;
    } else if (type == "drop") {
      BenchDropEvent e;
      e.time_ns = integer("time_ns");
      e.node = small("node");
      e.buffer = small("buffer");
      e.queued_ns = integer("queued_ns");
      e.outcome = std::string(word("outcome"));
      e.frame = frame("frame");
      event = e;
    } else if (type == "overflow") {
      BenchOverflowEvent e;
      e.time_ns = integer("time_ns");
      e.node = small("node");
      e.rx_buffer = small("rx buffer");
      e.frame = frame("frame");
      event = e;
    } else {
      throw fail(0, fmt::format("unknown event type '{}': expected frame, error, state, drop or overflow", type));
    }
    if (k != f.items.size()) throw fail(k, "unexpected field after the end of the event");
    return event;
  }
  if (in_.bad()) throw TraceParseError(name_, line_no_, 0, "read error");
  return std::nullopt;
}

}  // namespace hil::can
