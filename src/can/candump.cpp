#include "can/candump.hpp"

#include "can/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>

#include <bit>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <system_error>
#include <utility>

#include <fmt/format.h>

#include "can/cansend.hpp"
#include "can/fixed_point.hpp"
#include "can/trace_error.hpp"

namespace hil::can {

namespace {

constexpr std::size_t kMaxInterfaceName = 15;  // IFNAMSIZ - 1, as canplayer checks
constexpr std::int64_t kNsPerS = 1'000'000'000;

inline bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }
inline bool is_digit(char c) { return static_cast<unsigned char>(c - '0') < 10; }

// Past the blanks at `p` (none or more), stopping at `end`: one space before a character
// that is not a blank, as candump writes its fields, is taken in one step.
inline const char* skip_blanks(const char* p, const char* end) {
  if (end - p >= 2 && p[0] == ' ' && !is_blank(p[1])) return p + 1;
  while (p < end && is_blank(*p)) ++p;
  return p;
}

// Eight ASCII digits at once (SWAR, after D. Lemire's "fast number parsing"): the bytes of
// a little-endian 64-bit load, first character in the lowest byte.
static_assert(std::endian::native == std::endian::little, "the SWAR digit parser assumes little endian");
inline std::uint64_t load8(const char* p) {
  std::uint64_t v;
  std::memcpy(&v, p, 8);
  return v;
}
inline bool all_digits(std::uint64_t v) {
  return (((v & 0xF0F0F0F0F0F0F0F0ULL) | (((v + 0x0606060606060606ULL) & 0xF0F0F0F0F0F0F0F0ULL) >> 4)) ==
          0x3333333333333333ULL);
}
inline std::uint64_t digits_value(std::uint64_t v) {
  v -= 0x3030303030303030ULL;
  v = (v * 10) + (v >> 8);  // pairs of digits
  return (((v & 0x000000FF000000FFULL) * (100 + (1000000ULL << 32))) +
          (((v >> 16) & 0x000000FF000000FFULL) * (1 + (10000ULL << 32)))) >> 32;
}

[[noreturn]] void throw_errno(const std::string& what) {
  throw std::system_error(errno, std::generic_category(), what);
}

const std::string kNoInterface;

}  // namespace

// ----------------------------------------------------------------------------- reader

CandumpReader::CandumpReader(const std::string& path, CandumpReadOptions options)
    : path_(path), options_(options) {
  if (options_.buffer_bytes < 4096) options_.buffer_bytes = 4096;
  if (path == "-") {
    path_ = "<stdin>";
    fd_ = ::fcntl(STDIN_FILENO, F_DUPFD_CLOEXEC, 0);  // our own descriptor: closing it keeps stdin
    if (fd_ < 0) throw_errno("cannot duplicate standard input");
  } else {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) throw_errno("cannot open candump log '" + path + "'");
    if (options_.begin_offset > 0 &&
        ::lseek(fd_, static_cast<off_t>(options_.begin_offset), SEEK_SET) == static_cast<off_t>(-1)) {
      const int e = errno;
      ::close(fd_);
      fd_ = -1;
      errno = e;
      throw_errno("cannot seek in candump log '" + path + "'");
    }
  }
  if (options_.end_offset > options_.begin_offset) remaining_ = options_.end_offset - options_.begin_offset;
  capacity_ = options_.buffer_bytes;
  buffer_.reset(new char[capacity_ + 1]);  // + 1: a '\n' after a last line that lacks one
  data_ = buffer_.get();
  if (path != "-" && options_.map_file) map_from(options_.begin_offset);
}

CandumpReader::CandumpReader(InputFile file, CandumpReadOptions options)
    : path_(file.path() == "-" ? "<stdin>" : file.path()), options_(options) {
  if (options_.buffer_bytes < 4096) options_.buffer_bytes = 4096;
  std::string unread;
  const bool standard_input = file.standard_input();
  fd_ = file.release(unread);
  capacity_ = std::max(options_.buffer_bytes, unread.size());
  buffer_.reset(new char[capacity_ + 1]);  // + 1: a '\n' after a last line that lacks one
  data_ = buffer_.get();
  if (!standard_input && options_.map_file) {
    // The bytes read to sniff the format are the mapping's first bytes.
    const off_t at = ::lseek(fd_, 0, SEEK_CUR);
    if (at >= 0 && static_cast<std::uint64_t>(at) >= unread.size()) {
      map_from(static_cast<std::uint64_t>(at) - unread.size());
      if (map_.valid()) return;
    }
  }
  std::memcpy(buffer_.get(), unread.data(), unread.size());
  size_ = unread.size();
  const void* last = size_ > 0 ? ::memrchr(buffer_.get(), '\n', size_) : nullptr;
  if (last != nullptr) complete_ = static_cast<std::size_t>(static_cast<const char*>(last) - buffer_.get()) + 1;
}

void CandumpReader::map_from(std::uint64_t begin) {
  struct stat st {};
  if (::fstat(fd_, &st) != 0) throw_errno("cannot stat candump log '" + path_ + "'");
  if (!S_ISREG(st.st_mode)) return;
  std::uint64_t end = static_cast<std::uint64_t>(st.st_size);
  if (remaining_ != ~std::uint64_t{0}) end = std::min(end, begin + remaining_);
  if (end <= begin) return;
  map_ = MappedRange::map(fd_, begin, end);
  if (!map_.valid()) return;  // read(2) as for a stream
  if (remaining_ != ~std::uint64_t{0}) remaining_ -= end - begin;
  mapped_end_ = end;
  data_ = map_.data();
  pos_ = 0;
  size_ = map_.size();
  complete_ = 0;
}

CandumpReader::~CandumpReader() {
  if (fd_ >= 0) ::close(fd_);  // read-only: nothing to lose if close fails
}

CandumpReader::CandumpReader(CandumpReader&& other) noexcept
    : path_(std::move(other.path_)),
      options_(other.options_),
      fd_(std::exchange(other.fd_, -1)),
      buffer_(std::move(other.buffer_)),
      map_(std::move(other.map_)),
      data_(std::exchange(other.data_, nullptr)),
      mapped_end_(other.mapped_end_),
      capacity_(other.capacity_),
      pos_(other.pos_),
      size_(other.size_),
      complete_(other.complete_),
      eof_(other.eof_),
      remaining_(other.remaining_),
      line_(other.line_),
      frames_(other.frames_),
      skipped_(other.skipped_),
      skipped_fd_(other.skipped_fd_),
      interfaces_(std::move(other.interfaces_)),
      interface_index_(other.interface_index_),
      last_name_size_(other.last_name_size_),
      last_name_word_(other.last_name_word_),
      last_name_mask_(other.last_name_mask_),
      last_name_index_(other.last_name_index_),
      direction_(other.direction_),
      decimals_(other.decimals_),
      last_sec_digits_(other.last_sec_digits_),
      last_sec_tail_(other.last_sec_tail_),
      last_sec_ns_(other.last_sec_ns_) {
  std::memcpy(last_name_, other.last_name_, sizeof last_name_);
}

CandumpReader& CandumpReader::operator=(CandumpReader&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    path_ = std::move(other.path_);
    options_ = other.options_;
    fd_ = std::exchange(other.fd_, -1);
    buffer_ = std::move(other.buffer_);
    map_ = std::move(other.map_);
    data_ = std::exchange(other.data_, nullptr);
    mapped_end_ = other.mapped_end_;
    capacity_ = other.capacity_;
    pos_ = other.pos_;
    size_ = other.size_;
    complete_ = other.complete_;
    eof_ = other.eof_;
    remaining_ = other.remaining_;
    line_ = other.line_;
    frames_ = other.frames_;
    skipped_ = other.skipped_;
    skipped_fd_ = other.skipped_fd_;
    interfaces_ = std::move(other.interfaces_);
    interface_index_ = other.interface_index_;
    std::memcpy(last_name_, other.last_name_, sizeof last_name_);
    last_name_size_ = other.last_name_size_;
    last_name_word_ = other.last_name_word_;
    last_name_mask_ = other.last_name_mask_;
    last_name_index_ = other.last_name_index_;
    direction_ = other.direction_;
    decimals_ = other.decimals_;
    last_sec_digits_ = other.last_sec_digits_;
    last_sec_tail_ = other.last_sec_tail_;
    last_sec_ns_ = other.last_sec_ns_;
  }
  return *this;
}

const std::string& CandumpReader::no_interface() { return kNoInterface; }

bool CandumpReader::fill_mapped() {
  // Every whole line of the window before is parsed: pos_ is the start of a line.
  if (map_.shrunk(fd_)) fail_shrank(line_ + 1);
  map_.release_before(pos_);
  const std::size_t left = size_ - pos_;
  if (left > 0) {
    map_.populate(pos_, std::min(left, capacity_));
    const void* last = ::memrchr(data_ + pos_, '\n', std::min(left, capacity_));
    if (last != nullptr) {
      complete_ = static_cast<std::size_t>(static_cast<const char*>(last) - data_) + 1;
      return true;
    }
    if (left >= capacity_) {  // as read(2) into the buffer finds it
      throw TraceParseError(path_, line_ + 1, 0, fmt::format("line longer than {} bytes", capacity_));
    }
  }
  // The rest, a last line without its '\n' and whatever was appended to the file since it
  // was mapped, is read(2) after the mapping's end as for a stream.
  std::memcpy(buffer_.get(), data_ + pos_, left);
  if (map_.shrunk(fd_)) fail_shrank(line_ + 1);
  if (::lseek(fd_, static_cast<off_t>(map_.end_offset()), SEEK_SET) == static_cast<off_t>(-1)) {
    throw_errno("cannot seek in candump log '" + path_ + "'");
  }
  map_ = MappedRange();
  data_ = buffer_.get();
  pos_ = 0;
  size_ = left;
  complete_ = 0;
  return fill();
}

bool CandumpReader::shrank() const {
  if (mapped_end_ == 0) return false;
  if (map_.valid()) return map_.shrunk(fd_);
  struct stat st {};
  if (::fstat(fd_, &st) != 0) throw_errno("cannot stat candump log '" + path_ + "'");
  return static_cast<std::uint64_t>(st.st_size) < mapped_end_;
}

void CandumpReader::fail_shrank(std::uint64_t line) const {
  struct stat st {};
  if (::fstat(fd_, &st) != 0) throw_errno("cannot stat candump log '" + path_ + "'");
  throw TraceParseError(path_, line, 0,
                        fmt::format("the file shrank while it was read (now {} bytes, mapped up to byte {})",
                                    static_cast<std::uint64_t>(st.st_size), mapped_end_));
}

bool CandumpReader::fill() {
  if (map_.valid()) return fill_mapped();
  if (eof_) return false;
  const std::size_t tail = size_ - pos_;
  if (pos_ > 0) {
    std::memmove(buffer_.get(), buffer_.get() + pos_, tail);
    pos_ = 0;
    size_ = tail;
  }
  complete_ = 0;
  while (true) {
    if (size_ == capacity_) {
      throw TraceParseError(path_, line_ + 1, 0,
                            fmt::format("line longer than {} bytes", capacity_));
    }
    ssize_t n;
    const std::size_t want = static_cast<std::size_t>(std::min<std::uint64_t>(capacity_ - size_, remaining_));
    do {
      n = want == 0 ? 0 : ::read(fd_, buffer_.get() + size_, want);
    } while (n < 0 && errno == EINTR);
    if (n < 0) throw_errno("cannot read candump log '" + path_ + "'");
    remaining_ -= static_cast<std::uint64_t>(n);
    if (n == 0) {
      eof_ = true;
      if (size_ == 0) return false;
      buffer_[size_++] = '\n';  // the last line lacks its newline
      complete_ = size_;
      return true;
    }
    const std::size_t old = size_;
    size_ += static_cast<std::size_t>(n);
    const void* last = ::memrchr(buffer_.get() + old, '\n', static_cast<std::size_t>(n));
    if (last != nullptr) {
      complete_ = static_cast<std::size_t>(static_cast<const char*>(last) - buffer_.get()) + 1;
      return true;
    }
  }
}

void CandumpReader::fail(const char* line_begin, const char* at, const std::string& message) const {
  if (shrank()) fail_shrank(line_);  // the bytes were zeros where the file ended, not the file's
  throw TraceParseError(path_, line_, static_cast<std::uint64_t>(at - line_begin) + 1, message);
}

std::size_t CandumpReader::intern(std::string_view name) {
  std::memcpy(last_name_, name.data(), name.size());  // at most 15, checked by the caller
  last_name_size_ = name.size();
  last_name_word_ = load8(last_name_);
  last_name_mask_ = name.size() >= 8 ? ~std::uint64_t{0} : (std::uint64_t{1} << (8 * name.size())) - 1;
  for (std::size_t i = 0; i < interfaces_.size(); ++i) {
    if (interfaces_[i] == name) return last_name_index_ = i;
  }
  interfaces_.emplace_back(name);
  return last_name_index_ = interfaces_.size() - 1;
}

// Inline in next(), its one caller.
[[gnu::always_inline]] inline const char* CandumpReader::parse_line(const char* begin, const char* limit,
                                                                    TimedFrame& out, bool& frame) {
  // Every loop below stops at the '\n' that ends the line; `end` only bounds the
  // look-ahead of the fast paths. Reading past the line end stays inside the buffer.
  const char* const end = limit;
  const char* p = begin + 1;  // after '('

  // Timestamp: seconds '.' 1 to 9 decimals ')' (candump writes 6, or 9), within int64 ns.
  // Integer arithmetic only.
  std::int64_t ns = 0;
  std::size_t decimals = 0;  // 0 until the time is read
  // Fast path: 10 seconds digits as candump writes them ("%010lu"), '.', then 6 decimals
  // and ')' or 9 decimals and ')'. Anything else takes the general path below.
  if (end - p >= 19 && p[10] == '.') {
    const std::uint64_t s8 = load8(p);
    const std::uint64_t f6 = (load8(p + 11) << 16) | 0x3030;  // "00" + first 6 decimals
    // The ten digits of the seconds as one word (the first eight, then the two after): a
    // log's lines share their seconds for up to a second of traffic, and the seconds of
    // the line before are reused as they were read then.
    std::uint16_t s2;
    std::memcpy(&s2, p + 8, 2);
    if (s8 == last_sec_digits_ && std::uint32_t{s2} == last_sec_tail_ && all_digits(f6)) {
      std::uint64_t frac = digits_value(f6);
      if (p[17] == ')') {
        decimals = 6;
        ns = last_sec_ns_ + static_cast<std::int64_t>(frac) * 1000;
        p += 17;
      } else if (end - p >= 21 && is_digit(p[17]) && is_digit(p[18]) && is_digit(p[19]) && p[20] == ')') {
        frac = frac * 1000 + static_cast<std::uint64_t>((p[17] - '0') * 100 + (p[18] - '0') * 10 + (p[19] - '0'));
        decimals = 9;
        ns = last_sec_ns_ + static_cast<std::int64_t>(frac);
        p += 20;
      }
    } else if (all_digits(s8) && is_digit(p[8]) && is_digit(p[9]) && all_digits(f6)) {
      const std::uint64_t sec = digits_value(s8) * 100 + static_cast<std::uint64_t>(p[8] - '0') * 10 +
                                static_cast<std::uint64_t>(p[9] - '0');
      std::uint64_t frac = digits_value(f6);
      if (p[17] == ')') {
        decimals = 6;
      } else if (end - p >= 21 && is_digit(p[17]) && is_digit(p[18]) && is_digit(p[19]) && p[20] == ')') {
        frac = frac * 1000 + static_cast<std::uint64_t>((p[17] - '0') * 100 + (p[18] - '0') * 10 + (p[19] - '0'));
        decimals = 9;
      }
      if (decimals != 0) {
        if (!fixed_point_value(sec, frac, decimals, 9, ns)) fail(begin, p, "timestamp seconds out of range");
        // Reused only where no fraction can overflow them (every seconds value of ten digits
        // but those above 9223372035, which are still read in full on every line).
        if (std::int64_t whole = 0; fixed_point_value(sec, 999'999'999, 9, 9, whole)) {
          last_sec_digits_ = s8;
          last_sec_tail_ = s2;
          last_sec_ns_ = whole - 999'999'999;
        }
        p += decimals == 6 ? 17 : 20;
      }
    }
  }
  if (decimals == 0) {
    const char* const sec_begin = p;
    const DecimalDigits d = scan_decimal(std::string_view(p, static_cast<std::size_t>(end - p)));
    std::int64_t unused = 0;
    if (d.whole_overflow || !fixed_point_value(d.whole, 0, 0, 9, unused)) {  // the seconds alone
      fail(begin, sec_begin, "timestamp seconds out of range");
    }
    if (d.whole_digits == 0) fail(begin, p, "expected the seconds of the timestamp after '('");
    if (!d.point) fail(begin, sec_begin + d.whole_digits, "expected '.' in the timestamp");
    if (d.fraction_digits < 1 || d.fraction_digits > 9) {
      fail(begin, sec_begin + d.fraction_begin(), "expected 1 to 9 decimals in the timestamp");
    }
    if (!fixed_point_value(d, 9, ns)) fail(begin, sec_begin, "timestamp seconds out of range");
    decimals = d.fraction_digits;
    p = sec_begin + d.length;
  }
  if (p == end || *p != ')') fail(begin, p, "expected ')' after the timestamp");
  ++p;

  // Interface name, after one or more blanks (candump right-aligns names with "%*s").
  if (p == end || !is_blank(*p)) fail(begin, p, "expected a blank after the timestamp");
  p = skip_blanks(p, end);
  std::size_t interface_index;
  // The name of the line before, up to 8 characters compared as one word.
  const std::size_t k = last_name_size_;
  const bool same_as_last =
      k <= 8 && end - p >= 8
          ? is_blank(p[k]) && ((load8(p) ^ last_name_word_) & last_name_mask_) == 0
          : k <= kMaxInterfaceName && static_cast<std::size_t>(end - p) > k && is_blank(p[k]) &&
                same_name(std::string_view(p, k));
  if (same_as_last) {
    p += k;  // the interface of the line before, as most lines have it
    interface_index = last_name_index_;
  } else {
    const char* name_begin = p;
    while (p < end && !is_blank(*p) && *p != '\n') ++p;
    if (p == name_begin) fail(begin, p, "expected an interface name");
    if (static_cast<std::size_t>(p - name_begin) > kMaxInterfaceName) {
      fail(begin, name_begin, "interface name longer than 15 characters");
    }
    const std::string_view name(name_begin, static_cast<std::size_t>(p - name_begin));
    interface_index = same_name(name) ? last_name_index_ : intern(name);
  }
  p = skip_blanks(p, end);
  if (*p == '\n') fail(begin, p, "expected a frame after the interface name");

  // The frame, in cansend syntax; it ends at the first blank.
  const char* frame_begin = p;
  detail::FrameSyntaxError error;
  p = detail::parse_frame_text(frame_begin, end, out.frame, error);
  if (p == nullptr) fail(begin, frame_begin + error.offset, detail::describe(error));
  if (out.frame.fdf && options_.skip_fd) {
    ++skipped_fd_;
    const auto* nl =
        static_cast<const char*>(std::memchr(frame_begin, '\n', static_cast<std::size_t>(limit - frame_begin) + 1));
    if (nl == nullptr) [[unlikely]] fail_shrank(line_);  // zeros where a mapped line was
    frame = false;
    return nl + 1;
  }

  // Optional direction (candump -x, asc2log), then only blanks.
  while (p < end && is_blank(*p)) ++p;
  char direction = 0;
  if ((*p == 'R' || *p == 'T') && (p[1] == '\n' || is_blank(p[1]))) {
    direction = *p;
    ++p;
    while (p < end && is_blank(*p)) ++p;
  }
  if (*p != '\n') fail(begin, p, "unexpected text after the frame (expected 'R', 'T' or the end of the line)");

  out.time_ns = ns;
  interface_index_ = interface_index;
  direction_ = direction;
  decimals_ = static_cast<int>(decimals);
  frame = true;
  return p + 1;
}

bool CandumpReader::next(TimedFrame& out) {
  while (true) {
    if (pos_ >= complete_) {
      if (!fill()) return false;
      continue;
    }
    const char* base = data_;
    const char* begin = base + pos_;
    __builtin_prefetch(begin + 1024);  // a mapped file is read from memory the kernel did not copy into cache
    const char* limit = base + complete_ - 1;  // a '\n'
    ++line_;
    // canplayer reads on until a line whose first character is '(' (canplayer.c).
    if (*begin != '(') {
      const auto* nl = static_cast<const char*>(
          std::memchr(begin, '\n', static_cast<std::size_t>(limit - begin) + 1));
      if (nl == nullptr) [[unlikely]] fail_shrank(line_);  // zeros where a mapped line was
      pos_ = static_cast<std::size_t>(nl - base) + 1;
      ++skipped_;
      continue;
    }
    bool frame = false;
    const char* next_line = parse_line(begin, limit, out, frame);
    pos_ = static_cast<std::size_t>(next_line - base);
    if (frame) {
      ++frames_;
      return true;
    }
  }
}

// ----------------------------------------------------------------------------- writer

namespace {
// "00" to "99": the two decimal digits of every value below 100.
constexpr std::array<char, 200> make_decimal_pairs() {
  std::array<char, 200> t{};
  for (std::size_t v = 0; v < 100; ++v) {
    t[2 * v] = static_cast<char>('0' + v / 10);
    t[2 * v + 1] = static_cast<char>('0' + v % 10);
  }
  return t;
}
constexpr auto kDecimalPairs = make_decimal_pairs();
}  // namespace

std::size_t format_candump_line(char* out, const TimedFrame& frame, std::string_view interface_name,
                                char direction, const CandumpWriteOptions& options) {
  if (frame.time_ns < 0) {
    throw std::invalid_argument(
        fmt::format("candump logs cannot hold a negative time ({} ns)", frame.time_ns));
  }
  if (interface_name.empty() || interface_name.size() > kMaxInterfaceName) {
    throw std::invalid_argument(
        fmt::format("interface name '{}' must have 1 to 15 characters", interface_name));
  }
  for (char c : interface_name) {
    if (is_blank(c) || c == '\n') {
      throw std::invalid_argument(fmt::format("interface name '{}' contains a blank", interface_name));
    }
  }
  if (options.decimals != 6 && options.decimals != 9) {
    throw std::invalid_argument("candump timestamps have 6 or 9 decimals");
  }
  if (options.seconds_width < 0 || options.seconds_width > 20 || options.interface_width < 0 ||
      options.interface_width > static_cast<int>(kMaxInterfaceName)) {
    throw std::invalid_argument("candump writer: seconds_width must be 0..20, interface_width 0..15");
  }
  if (direction != 0 && direction != 'R' && direction != 'T') {
    throw std::invalid_argument("candump direction must be 'R', 'T' or none");
  }

  std::size_t n = 0;
  out[n++] = '(';
  auto sec = static_cast<std::uint64_t>(frame.time_ns / kNsPerS);
  const auto sub_ns = static_cast<std::uint64_t>(frame.time_ns % kNsPerS);
  // 6 decimals: the time floored to the microsecond, as a struct timeval holds it.
  std::uint64_t frac = options.decimals == 6 ? sub_ns / 1000 : sub_ns;
  if (options.seconds_width == 10 && options.decimals == 6 && sec < 10'000'000'000) {
    // candump's own layout, "%010lu.%06lu" (every line of a log written before 2286):
    // two digits at a time.
    for (std::size_t i = 10; i > 0; i -= 2, sec /= 100) std::memcpy(out + n + i - 2, &kDecimalPairs[2 * (sec % 100)], 2);
    out[n + 10] = '.';
    for (std::size_t i = 6; i > 0; i -= 2, frac /= 100) std::memcpy(out + n + 11 + i - 2, &kDecimalPairs[2 * (frac % 100)], 2);
    n += 17;
  } else {
    char digits[20];
    int count = 0;
    do {
      digits[count++] = static_cast<char>('0' + sec % 10);
      sec /= 10;
    } while (sec != 0);
    for (int i = count; i < options.seconds_width; ++i) out[n++] = '0';
    while (count > 0) out[n++] = digits[--count];
    out[n++] = '.';
    for (int i = options.decimals - 1; i >= 0; --i) {
      out[n + static_cast<std::size_t>(i)] = static_cast<char>('0' + frac % 10);
      frac /= 10;
    }
    n += static_cast<std::size_t>(options.decimals);
  }
  out[n++] = ')';
  out[n++] = ' ';
  for (auto i = interface_name.size(); i < static_cast<std::size_t>(options.interface_width); ++i) {
    out[n++] = ' ';
  }
  std::memcpy(out + n, interface_name.data(), interface_name.size());
  n += interface_name.size();
  out[n++] = ' ';
  n += format_cansend(frame.frame, out + n);
  if (direction != 0) {
    out[n++] = ' ';
    out[n++] = direction;
  }
  out[n++] = '\n';
  return n;
}

std::string format_candump_line(const TimedFrame& frame, std::string_view interface_name,
                                char direction, const CandumpWriteOptions& options) {
  char buf[kMaxCandumpLineChars];
  return std::string(buf, format_candump_line(buf, frame, interface_name, direction, options));
}

CandumpWriter::CandumpWriter(std::string path, CandumpWriteOptions options)
    : path_(std::move(path)), options_(options), buffer_(std::size_t{1} << 20) {
  // Validate the options once, before any file exists.
  TimedFrame probe;
  char line[kMaxCandumpLineChars];
  format_candump_line(line, probe, "can0", '\0', options_);

  TemporaryFile t = create_temporary_beside(path_);  // the mode the umask gives
  fd_ = t.fd;
  temp_path_ = std::move(t.path);
}

CandumpWriter::CandumpWriter(CandumpWriter&& other) noexcept
    : path_(std::move(other.path_)),
      temp_path_(std::move(other.temp_path_)),
      options_(other.options_),
      fd_(std::exchange(other.fd_, -1)),
      buffer_(std::move(other.buffer_)),
      used_(other.used_),
      frames_(other.frames_) {
  other.temp_path_.clear();
}

CandumpWriter::~CandumpWriter() {
  if (fd_ >= 0) {
    ::close(fd_);
    ::unlink(temp_path_.c_str());  // not committed: leave no partial log behind
  }
}

void CandumpWriter::write(const TimedFrame& frame, std::string_view interface_name, char direction) {
  if (fd_ < 0) throw std::logic_error("CandumpWriter::write after commit");
  if (buffer_.size() - used_ < kMaxCandumpLineChars) flush_buffer();
  used_ += format_candump_line(buffer_.data() + used_, frame, interface_name, direction, options_);
  ++frames_;
}

void CandumpWriter::flush_buffer() {
  std::size_t done = 0;
  while (done < used_) {
    const ssize_t n = ::write(fd_, buffer_.data() + done, used_ - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw_errno("cannot write '" + temp_path_ + "'");
    }
    done += static_cast<std::size_t>(n);
  }
  used_ = 0;
}

void CandumpWriter::commit() {
  if (fd_ < 0) throw std::logic_error("CandumpWriter::commit called twice");
  flush_buffer();
  if (::fsync(fd_) != 0) throw_errno("cannot fsync '" + temp_path_ + "'");
  const int fd = std::exchange(fd_, -1);
  if (::close(fd) != 0) {
    const int saved = errno;
    ::unlink(temp_path_.c_str());
    errno = saved;
    throw_errno("cannot close '" + temp_path_ + "'");
  }
  if (::rename(temp_path_.c_str(), path_.c_str()) != 0) {
    const int saved = errno;
    ::unlink(temp_path_.c_str());
    errno = saved;
    throw_errno("cannot rename '" + temp_path_ + "' to '" + path_ + "'");
  }
}

}  // namespace hil::can
