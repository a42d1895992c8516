#include "can/cansend.hpp"

#include <array>
#include <bit>
#include <cstring>

#include <fmt/format.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "can/error_frame.hpp"
#include "can/trace_error.hpp"

namespace hil::can {

namespace {

// -1 for anything that is not a hex digit; lib.c's asc2nibble() accepts both cases.
constexpr std::array<std::int8_t, 256> make_hex_table() {
  std::array<std::int8_t, 256> t{};
  for (auto& v : t) v = -1;
  for (int c = '0'; c <= '9'; ++c) t[static_cast<std::size_t>(c)] = static_cast<std::int8_t>(c - '0');
  for (int c = 'A'; c <= 'F'; ++c) t[static_cast<std::size_t>(c)] = static_cast<std::int8_t>(c - 'A' + 10);
  for (int c = 'a'; c <= 'f'; ++c) t[static_cast<std::size_t>(c)] = static_cast<std::int8_t>(c - 'a' + 10);
  return t;
}
constexpr auto kHex = make_hex_table();

inline int hex_value(char c) { return kHex[static_cast<unsigned char>(c)]; }

constexpr char kUpperHex[] = "0123456789ABCDEF";

// The two upper-case hex digits of every byte value, "00" to "FF".
constexpr std::array<char, 512> make_hex_pairs() {
  std::array<char, 512> t{};
  for (std::size_t b = 0; b < 256; ++b) {
    t[2 * b] = kUpperHex[b >> 4];
    t[2 * b + 1] = kUpperHex[b & 0xF];
  }
  return t;
}
constexpr auto kHexPairs = make_hex_pairs();

// Records a syntax error at `at` and returns nullptr, so callers can `return fail(...)`.
inline const char* fail(detail::FrameSyntaxError& error, const char* begin, const char* at,
                 const char* end, const char* message) {
  error.offset = static_cast<std::size_t>(at - begin);
  error.message = message;
  error.show_found = at < end && *at != '\n';
  error.found = error.show_found ? *at : '\0';
  error.unsupported_fd = false;
  return nullptr;
}

// Eight hex digits at once (SWAR): true if every byte of the little-endian load `v` is
// 0-9, A-F or a-f; then `bytes` receives the four decoded bytes in text order.
static_assert(std::endian::native == std::endian::little, "the SWAR hex decoder assumes little endian");
inline bool decode_eight_hex(std::uint64_t v, std::uint8_t* bytes) {
  constexpr std::uint64_t ones = 0x0101010101010101ULL;
  constexpr std::uint64_t high = 0x8080808080808080ULL;
  if (v & high) return false;
  // Per byte x < 0x80: x + (0x80 - lo) has bit 7 set iff x >= lo; x + (0x7F - hi) iff x > hi.
  const std::uint64_t digit = (v + 0x50 * ones) & ~(v + 0x46 * ones);  // '0'..'9'
  const std::uint64_t l = v | 0x20 * ones;                             // fold case
  const std::uint64_t alpha = (l + 0x1F * ones) & ~(l + 0x19 * ones);  // 'a'..'f'
  if (((digit | alpha) & high) != high) return false;
  // Nibble values: low 4 bits, plus 9 for letters (bit 6 set).
  const std::uint64_t nib = (v & 0x0F * ones) + 9 * ((v >> 6) & ones);
  std::uint64_t x = ((nib << 4) | (nib >> 8)) & 0x00FF00FF00FF00FFULL;  // pairs into bytes
  x = (x | (x >> 8)) & 0x0000FFFF0000FFFFULL;
  x = (x | (x >> 16)) & 0x00000000FFFFFFFFULL;
  const auto word = static_cast<std::uint32_t>(x);
  std::memcpy(bytes, &word, 4);
  return true;
}

// The hex digits at the start of sixteen characters: returns how many lead (0..16) and
// writes eight bytes to `bytes`, the pairs of those digits in text order and zeros after
// them. The 64-byte payloads of CAN FD lines are 128 digits, eight of these, and a
// payload's last chunk is decoded with the blank after it instead of being tried as 16,
// then 8 digits and again. SSE2 (every x86-64) where the compiler has it, else the
// eight-digit decoder above.
inline unsigned hex_run_sixteen(const char* text, std::uint8_t* bytes) {
#if defined(__SSE2__)
  const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(text));
  // Signed byte compares against a range moved to the bottom of the signed bytes.
  const __m128i bias = _mm_set1_epi8(static_cast<char>(0x80));
  const __m128i digit = _mm_sub_epi8(v, _mm_set1_epi8('0'));                                    // 0..9
  const __m128i alpha = _mm_sub_epi8(_mm_or_si128(v, _mm_set1_epi8(0x20)), _mm_set1_epi8('a'));  // 0..5
  const __m128i is_digit = _mm_cmplt_epi8(_mm_xor_si128(digit, bias), _mm_set1_epi8(static_cast<char>(0x80 + 10)));
  const __m128i is_alpha = _mm_cmplt_epi8(_mm_xor_si128(alpha, bias), _mm_set1_epi8(static_cast<char>(0x80 + 6)));
  const auto valid = static_cast<unsigned>(_mm_movemask_epi8(_mm_or_si128(is_digit, is_alpha)));
  const auto run = static_cast<unsigned>(std::countr_zero(~valid | 0x10000U));
  const __m128i nib = _mm_or_si128(_mm_and_si128(digit, is_digit),
                                   _mm_and_si128(_mm_add_epi8(alpha, _mm_set1_epi8(10)), is_alpha));
  // Per 16-bit lane (little endian: the byte's first digit low): first << 4 | second.
  const __m128i pairs = _mm_and_si128(_mm_or_si128(_mm_slli_epi16(nib, 4), _mm_srli_epi16(nib, 8)),
                                      _mm_set1_epi16(0x00FF));
  auto word = static_cast<std::uint64_t>(_mm_cvtsi128_si64(_mm_packus_epi16(pairs, pairs)));
#else
  std::uint64_t a;
  std::uint64_t b;
  std::memcpy(&a, text, 8);
  std::memcpy(&b, text + 8, 8);
  std::uint8_t out[8] = {};
  unsigned run = 0;
  if (decode_eight_hex(a, out)) {
    run = 8;
    if (decode_eight_hex(b, out + 4)) run = 16;
  }
  while (run < 16 && hex_value(text[run]) >= 0) ++run;
  for (unsigned i = (run / 8) * 4; i < run / 2; ++i) {
    out[i] = static_cast<std::uint8_t>((hex_value(text[2 * i]) << 4) | hex_value(text[2 * i + 1]));
  }
  std::uint64_t word;
  std::memcpy(&word, out, 8);
#endif
  const unsigned pairs_n = run / 2;
  if (pairs_n < 8) word &= (std::uint64_t{1} << (8 * pairs_n)) - 1;
  std::memcpy(bytes, &word, 8);
  return run;
}

inline std::uint64_t load8(const char* p) {
  std::uint64_t v;
  std::memcpy(&v, p, 8);
  return v;
}


// A frame ends at a blank or at the end of the line.
inline bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

#if defined(__x86_64__)
#define HIL_CAN_HEX_AVX2 1
// The CAN FD payload's digits 32 at a time with AVX2, where the processor has it: the
// chunks of hex_run_sixteen() twice over, with the pairs joined by one multiply-add
// (first digit x 16 + second). From `q`, while a whole chunk of 32 digits fits the 64
// bytes: `n` and `q` advance past every chunk taken, and the last chunk, shorter, is
// taken if its digits end at a blank (true: the payload is read). Anything else is left
// at `q` for the chunks of sixteen and the loop by digits, which read from there again.
__attribute__((target("avx2"))) bool hex_payload_avx2(const char*& q_io, const char* end, std::uint8_t* data,
                                                      std::size_t& n_io) {
  const char* q = q_io;
  std::size_t n = n_io;
  bool read = false;
  alignas(32) static constexpr std::uint8_t kKeep[32] = {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF,
                                                         0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};
  while (n + 16 <= kMaxFdData && end - q >= 32) {
    const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(q));
    const __m256i bias = _mm256_set1_epi8(static_cast<char>(0x80));
    const __m256i digit = _mm256_sub_epi8(v, _mm256_set1_epi8('0'));
    const __m256i alpha = _mm256_sub_epi8(_mm256_or_si256(v, _mm256_set1_epi8(0x20)), _mm256_set1_epi8('a'));
    const __m256i is_digit =
        _mm256_cmpgt_epi8(_mm256_set1_epi8(static_cast<char>(0x80 + 10)), _mm256_xor_si256(digit, bias));
    const __m256i is_alpha =
        _mm256_cmpgt_epi8(_mm256_set1_epi8(static_cast<char>(0x80 + 6)), _mm256_xor_si256(alpha, bias));
    const auto valid = static_cast<std::uint32_t>(_mm256_movemask_epi8(_mm256_or_si256(is_digit, is_alpha)));
    const unsigned run = valid == 0xFFFFFFFFU ? 32U : static_cast<unsigned>(std::countr_zero(~valid));
    if (run != 32 && (run % 2 != 0 || !is_blank(q[run]))) break;
    const __m256i nib = _mm256_or_si256(_mm256_and_si256(digit, is_digit),
                                        _mm256_and_si256(_mm256_add_epi8(alpha, _mm256_set1_epi8(10)), is_alpha));
    // Per 16-bit lane: first digit (low byte) x 16 + second digit, then the 16 bytes in order.
    const __m256i pairs = _mm256_maddubs_epi16(nib, _mm256_set1_epi16(0x0110));
    const __m256i packed = _mm256_permute4x64_epi64(_mm256_packus_epi16(pairs, pairs), 0x08);
    __m128i bytes = _mm256_castsi256_si128(packed);
    if (run != 32) {  // zeros after the digits, as the chunks of sixteen leave them
      bytes = _mm_and_si128(bytes, _mm_loadu_si128(reinterpret_cast<const __m128i*>(kKeep + 16 - run / 2)));
    }
    _mm_storeu_si128(reinterpret_cast<__m128i*>(data + n), bytes);
    n += run / 2;
    q += run;
    if (run != 32) {
      read = true;
      break;
    }
  }
  q_io = q;
  n_io = n;
  return read;
}

bool cpu_has_avx2() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2");
}
bool g_hex_avx2 = cpu_has_avx2();
#endif

constexpr const char* kLen8DlcDigit =
    "expected a DLC digit 9..F after '_' (len8_dlc: a classical DLC above 8 with 8 data bytes)";

}  // namespace

namespace detail {

const char* parse_frame_text(const char* begin, const char* end, Frame& out,
                             FrameSyntaxError& error) {
  // Identifier: 3 hex digits (standard) or 8 (extended or error frame), as lib.c decides
  // by the position of the '#'.
  const char* p = begin;
  std::uint32_t raw_id = 0;
  // Fast paths for the two widths the syntax has, then the digits one by one as lib.c
  // reads them (which finds the same identifier where a fast path does).
  if (end - begin > 3 && begin[3] == '#' &&
      (hex_value(begin[0]) | hex_value(begin[1]) | hex_value(begin[2])) >= 0) {
    raw_id = static_cast<std::uint32_t>((hex_value(begin[0]) << 8) | (hex_value(begin[1]) << 4) | hex_value(begin[2]));
    p = begin + 3;
  } else {
    std::uint8_t id_bytes[4];
    if (end - begin > 8 && begin[8] == '#' && decode_eight_hex(load8(begin), id_bytes)) {
      raw_id = (std::uint32_t{id_bytes[0]} << 24) | (std::uint32_t{id_bytes[1]} << 16) |
               (std::uint32_t{id_bytes[2]} << 8) | id_bytes[3];
      p = begin + 8;
    } else {
      while (p < end) {
        const int v = hex_value(*p);
        if (v < 0) break;
        raw_id = (raw_id << 4) | static_cast<std::uint32_t>(v);  // only kept if 3 or 8 digits
        ++p;
      }
    }
  }
  const auto id_digits = p - begin;
  if (p == end || *p != '#') {
    if (id_digits == 0) return fail(error, begin, p, end, "expected a hex CAN identifier");
    return fail(error, begin, p, end, "expected '#' after the identifier");
  }
  if (id_digits != 3 && id_digits != 8) {
    return fail(error, begin, begin, end,
                "expected an identifier of 3 hex digits (standard) or 8 (extended)");
  }

  out.extended = false;
  out.kind = FrameKind::data;
  out.dlc = 0;
  out.data = {};
  out.fdf = out.brs = out.esi = false;
  if (id_digits == 3) {
    if (raw_id > kMaxStandardId) {
      return fail(error, begin, begin, end, "standard identifier above 7FF");
    }
    out.id = raw_id;
  } else if (raw_id & kSocketCanErrFlag) {
    if (raw_id & (kSocketCanEffFlag | kSocketCanRtrFlag)) {
      return fail(error, begin, begin, end,
                  "error frame identifier with CAN_EFF_FLAG or CAN_RTR_FLAG set");
    }
    out.kind = FrameKind::error;
    out.id = raw_id & kErrorClassMask;
  } else {
    if (raw_id > kMaxExtendedId) {
      return fail(error, begin, begin, end, "extended identifier above 1FFFFFFF");
    }
    out.extended = true;
    out.id = raw_id;
  }

  const char* q = p + 1;
  auto at_end = [end](const char* x) { return x == end || is_blank(*x); };
  if (!at_end(q) && (*q == 'R' || *q == 'r')) {
    if (out.kind == FrameKind::error) {
      return fail(error, begin, q, end, "an error frame cannot be a remote frame");
    }
    out.kind = FrameKind::remote;
    ++q;
    if (!at_end(q)) {
      const int len = hex_value(*q);
      if (len < 0 || len > kMaxDlc) {
        return fail(error, begin, q, end, "expected a remote frame length digit 0..8");
      }
      out.dlc = static_cast<std::uint8_t>(len);
      ++q;
      if (!at_end(q) && *q == '_' && len == kMaxDlc) {
        const int dlc = q + 1 < end ? hex_value(q[1]) : -1;
        if (dlc <= kMaxDlc) return fail(error, begin, q + 1, end, kLen8DlcDigit);
        out.dlc = static_cast<std::uint8_t>(dlc);
        q += 2;
      }
      if (!at_end(q)) {
        return fail(error, begin, q, end, "unexpected character after the remote frame");
      }
    }
    return q;
  }
  if (!at_end(q) && *q == '#') {
    // CAN FD: "##", one hex digit of canfd_frame flags (CANFD_BRS 1, CANFD_ESI 2,
    // CANFD_FDF 4), 0..64 data bytes with the same optional '.' separators.
    if (out.kind == FrameKind::error) {
      return fail(error, begin, q, end, "an error frame cannot be a CAN FD frame");
    }
    ++q;
    const int flags = at_end(q) ? -1 : hex_value(*q);
    if (flags < 0) return fail(error, begin, q, end, "expected the CAN FD flags digit after '##'");
    ++q;
    std::size_t n = 0;
    bool read = false;
#if defined(HIL_CAN_HEX_AVX2)
    if (g_hex_avx2) read = hex_payload_avx2(q, end, out.data.data(), n);
#endif
    // Sixteen digits at a time; a chunk whose digits end at a blank ends the data. Anything
    // else ('.' separators, bad digits, the end of the buffer) is left to the loop below,
    // which reads the bytes from q again: what a chunk wrote there is what it writes.
    while (!read && n + 8 <= kMaxFdData && end - q >= 16) {
      const unsigned run = hex_run_sixteen(q, out.data.data() + n);
      if (run == 16) {
        n += 8;
        q += 16;
        continue;
      }
      if (run % 2 == 0 && is_blank(q[run])) {
        n += run / 2;
        q += run;
      }
      break;
    }
    while (q != end && !is_blank(*q)) {
      if (*q == '.') {
        ++q;
        if (at_end(q)) break;
      }
      const int hi = hex_value(*q);
      if (hi < 0) return fail(error, begin, q, end, "expected a hex digit in the data");
      if (n == kMaxFdData) return fail(error, begin, q, end, "more than 64 data bytes (CAN FD)");
      const int lo = q + 1 < end ? hex_value(q[1]) : -1;
      if (lo < 0) return fail(error, begin, q + 1, end, "expected the second hex digit of a data byte");
      out.data[n++] = static_cast<std::uint8_t>((hi << 4) | lo);
      q += 2;
    }
    // A length between the 16 FD lengths is padded with zeros, as the kernel sends it.
    out.fdf = true;
    out.brs = (flags & kCanFdBrs) != 0;
    out.esi = (flags & kCanFdEsi) != 0;
    out.dlc = fd_length_to_dlc(n);
    return q;
  }

  std::uint8_t n = 0;
  // Fast path: up to 16 hex digits (8 bytes) without separators, ended by a blank or the
  // end of the line; anything else is read by the loop below from q.
  if (end - q >= 16) {
    const unsigned run = hex_run_sixteen(q, out.data.data());
    if (run == 16 || (run % 2 == 0 && is_blank(q[run]))) {
      n = static_cast<std::uint8_t>(run / 2);
      q += run;
    }
  }
  while (q != end) {
    int hi = hex_value(*q);
    if (hi < 0) {
      if (*q == '.') {  // optional separator before each byte (and one at the end)
        ++q;
        if (at_end(q)) break;
        hi = hex_value(*q);
      } else if (is_blank(*q)) {
        break;
      }
      if (hi < 0) {
        if (*q == '_') {
          if (n != kMaxDlc) return fail(error, begin, q, end, "'_' (len8_dlc) may only follow 8 data bytes");
          const int dlc = q + 1 < end ? hex_value(q[1]) : -1;
          if (dlc <= kMaxDlc) return fail(error, begin, q + 1, end, kLen8DlcDigit);
          out.dlc = static_cast<std::uint8_t>(dlc);
          return q + 2;
        }
        return fail(error, begin, q, end, "expected a hex digit in the data");
      }
    }
    if (n == kMaxDlc) return fail(error, begin, q, end, "more than 8 data bytes (classical CAN)");
    const int lo = q + 1 < end ? hex_value(q[1]) : -1;
    if (lo < 0) return fail(error, begin, q + 1, end, "expected the second hex digit of a data byte");
    out.data[n++] = static_cast<std::uint8_t>((hi << 4) | lo);
    q += 2;
  }
  out.dlc = n;
  return q;
}

bool hex_avx2_available() {
#if defined(HIL_CAN_HEX_AVX2)
  return cpu_has_avx2();
#else
  return false;
#endif
}

bool use_hex_avx2(bool on) {
#if defined(HIL_CAN_HEX_AVX2)
  const bool before = g_hex_avx2;
  g_hex_avx2 = on && cpu_has_avx2();
  return before;
#else
  (void)on;
  return false;
#endif
}

std::string describe(const FrameSyntaxError& error) {
  std::string text = error.message ? error.message : "invalid frame";
  if (error.unsupported_fd) return text;
  if (error.show_found) {
    const auto c = static_cast<unsigned char>(error.found);
    if (c >= 0x21 && c < 0x7F) {
      text += fmt::format(", found '{}'", error.found);
    } else if (c == ' ') {
      text += ", found a space";
    } else {
      text += fmt::format(", found byte 0x{:02X}", c);
    }
  } else {
    text += ", found the end of the frame";
  }
  return text;
}

}  // namespace detail

Frame parse_cansend(std::string_view text, std::string_view origin) {
  Frame f;
  detail::FrameSyntaxError error;
  const char* end = text.data() + text.size();
  const char* stop = detail::parse_frame_text(text.data(), end, f, error);
  if (stop == nullptr) {
    throw TraceParseError(std::string(origin), 1, error.offset + 1, detail::describe(error));
  }
  if (stop != end) {
    throw TraceParseError(std::string(origin), 1, static_cast<std::uint64_t>(stop - text.data()) + 1,
                          "unexpected blank in the frame");
  }
  return f;
}

std::size_t format_cansend(const Frame& frame, char* out) {
  std::size_t n = 0;
  auto put_id = [&](std::uint32_t value, int digits) {
    for (int i = digits - 1; i >= 0; --i) {
      out[n + static_cast<std::size_t>(i)] = kUpperHex[value & 0xF];
      value >>= 4;
    }
    n += static_cast<std::size_t>(digits);
  };
  if (frame.kind == FrameKind::error) {
    put_id(kSocketCanErrFlag | (frame.id & kErrorClassMask), 8);
  } else if (frame.extended) {
    put_id(frame.id & kMaxExtendedId, 8);
  } else {
    put_id(frame.id & kMaxStandardId, 3);
  }
  out[n++] = '#';
  if (frame.is_fd()) {  // sprint_canframe: "##", the flags digit (FDF, BRS, ESI), the data
    out[n++] = '#';
    out[n++] = kUpperHex[frame.socketcan_fd_flags() & 0xF];
    for (std::uint8_t byte : frame.payload()) {
      out[n++] = kUpperHex[byte >> 4];
      out[n++] = kUpperHex[byte & 0xF];
    }
    return n;
  }
  const std::uint8_t len = frame.dlc > kMaxDlc ? kMaxDlc : frame.dlc;
  if (frame.kind == FrameKind::remote) {
    out[n++] = 'R';
    if (len != 0) out[n++] = static_cast<char>('0' + len);  // sprint_canframe: "R%d" if nonzero
    if (frame.dlc > kMaxDlc) {  // len8_dlc: "R8_F"
      out[n++] = '_';
      out[n++] = kUpperHex[frame.dlc & 0xF];
    }
    return n;
  }
  // Two digits per byte from a table, read from a copy of the bytes (the writes through
  // `out` could otherwise alias them and reload each).
  std::array<std::uint8_t, kMaxDlc> bytes;
  std::memcpy(bytes.data(), frame.data.data(), bytes.size());
  char* p = out + n;
  for (std::size_t i = 0; i < len; ++i) std::memcpy(p + 2 * i, &kHexPairs[2 * std::size_t{bytes[i]}], 2);
  n += 2 * std::size_t{len};
  if (frame.dlc > kMaxDlc) {  // len8_dlc: "_9".."_F" after the 8 bytes
    out[n++] = '_';
    out[n++] = kUpperHex[frame.dlc & 0xF];
  }
  return n;
}

std::string format_cansend(const Frame& frame) {
  char buf[kMaxCansendChars];
  return std::string(buf, format_cansend(frame, buf));
}

}  // namespace hil::can
