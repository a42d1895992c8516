#pragma once
// candump log files (`candump -L` / `candump -l`), read and written exactly as can-utils
// writes them:
//
//   (1436509052.249713) can0 123#DEADBEEF
//   (0000000012.000100) can1 12345678#R
//   (1436509052.249713123) can0 20000080#0000000000000000 R
//
// Line rules (docs/candump.md has the full list):
// - A line that does not begin with '(' is skipped, as canplayer skips it (comments,
//   blank lines, junk); skipped_lines() counts them. A line that begins with '(' must be
//   a frame line, else TraceParseError (canplayer aborts on it too).
// - Timestamp: decimal seconds, '.', 1 to 9 decimals (candump writes 6, or 9 for ns;
//   other tools and hand edits fewer), converted to int64 ns without floating point.
// - Then blanks, the interface name (1..15 characters, interned), blanks, the frame in
//   cansend syntax (can/cansend.hpp), and optionally a direction token "R" or "T"
//   (candump -x, asc2log). Trailing blanks and a '\r' are tolerated.
// - CAN FD lines ("123##1...", can/cansend.hpp) are read as CAN FD frames; with skip_fd
//   they are skipped and counted in skipped_fd_lines() instead. The len8_dlc suffix
//   ("_9".."_F", classical DLC 9..15) is read.
//
// Hand-written parser (no library fits, and it must not allocate per line): a regular file
// is mapped (can/mapped_file.hpp) and its lines parsed in place, a window of buffer_bytes
// at a time; standard input, pipes, FIFOs and files that cannot be mapped are read(2) in
// large blocks into one buffer. Both give the same frames, errors and limits.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "can/file_io.hpp"
#include "can/frame.hpp"
#include "can/mapped_file.hpp"

namespace hil::can {

struct CandumpReadOptions {
  /// false: CAN FD lines are read; true: they are skipped and counted.
  bool skip_fd = false;
  /// Size of the read buffer; also the longest line accepted.
  std::size_t buffer_bytes = std::size_t{1} << 20;
  /// Reads only bytes [begin_offset, end_offset) of a regular file (end_offset 0: to its
  /// end), for a chunk of a file analysed in parallel; begin_offset must be the start of a
  /// line. Line numbers in errors count from the chunk's first line.
  std::uint64_t begin_offset = 0;
  std::uint64_t end_offset = 0;
  /// false: a regular file is read(2) like a stream instead of mapped.
  bool map_file = true;
};

/// Streams the frames of a candump log file. Move-only; owns its file descriptor.
class CandumpReader {
 public:
  /// Opens `path` ("-" reads standard input); throws std::system_error (with errno) if it
  /// cannot be opened. Errors name the file as `path` ("-" as "<stdin>").
  explicit CandumpReader(const std::string& path, CandumpReadOptions options = {});
  /// Reads an input already open (its unread bytes first), e.g. after sniffing its format.
  explicit CandumpReader(InputFile file, CandumpReadOptions options = {});
  ~CandumpReader();
  CandumpReader(CandumpReader&& other) noexcept;
  CandumpReader& operator=(CandumpReader&& other) noexcept;
  CandumpReader(const CandumpReader&) = delete;
  CandumpReader& operator=(const CandumpReader&) = delete;

  /// The next frame, or false at the end of the file (`out` is then unspecified). Throws
  /// TraceParseError on a malformed frame line, std::system_error on a read error.
  bool next(TimedFrame& out);

  /// Of the frame last returned by next():
  const std::string& interface_name() const {
    return interfaces_.empty() ? no_interface() : interfaces_[interface_index_];
  }
  std::size_t interface_index() const { return interface_index_; }  // into interface_names()
  char direction() const { return direction_; }            // 'R', 'T', or '\0' if absent
  int timestamp_decimals() const { return decimals_; }     // 1 to 9
  std::uint64_t line_number() const { return line_; }      // 1-based

  /// Every interface name seen so far, in order of first appearance (skipped CAN FD
  /// lines included).
  const std::vector<std::string>& interface_names() const { return interfaces_; }
  std::uint64_t frames_read() const { return frames_; }
  /// Lines skipped because they do not begin with '(' (comments, blank lines, junk).
  std::uint64_t skipped_lines() const { return skipped_; }
  /// CAN FD lines skipped (only with skip_fd).
  std::uint64_t skipped_fd_lines() const { return skipped_fd_; }
  const std::string& path() const { return path_; }

 private:
  // Moves the unparsed tail to the front and reads until the buffer holds a whole line;
  // false when no data is left. A mapped file: the next window of whole lines.
  bool fill();
  bool fill_mapped();
  // Maps the regular file from `begin` (its offset now) to the end of the range.
  void map_from(std::uint64_t begin);
  // A mapped file is shorter than when it was mapped (checked on every parse error).
  bool shrank() const;
  [[noreturn]] void fail_shrank(std::uint64_t line) const;
  [[noreturn]] void fail(const char* line_begin, const char* at, const std::string& message) const;
  // Parses the line at `begin`; `limit` is a '\n' at or after its end. Returns the start of
  // the following line; `frame` false if the line was skipped (CAN FD with skip_fd).
  const char* parse_line(const char* begin, const char* limit, TimedFrame& out, bool& frame);
  std::size_t intern(std::string_view name);
  static const std::string& no_interface();
  // True if `name` is the interface of the previous frame (the common case), inline.
  bool same_name(std::string_view name) const {
    if (name.size() != last_name_size_) return false;
    for (std::size_t i = 0; i < name.size(); ++i) {
      if (name[i] != last_name_[i]) return false;
    }
    return true;
  }

  std::string path_;
  CandumpReadOptions options_;
  int fd_ = -1;
  std::unique_ptr<char[]> buffer_;
  MappedRange map_;               // a regular file's range, while it is parsed in place
  const char* data_ = nullptr;    // map_.data(), or buffer_ once reading through it
  std::uint64_t mapped_end_ = 0;  // the file offset the mapping ended at (0: never mapped)
  std::size_t capacity_ = 0;
  std::size_t pos_ = 0;       // start of the unparsed data
  std::size_t size_ = 0;      // end of the valid data
  std::size_t complete_ = 0;  // one past the last '\n' in the buffer: lines before it are whole
  bool eof_ = false;
  std::uint64_t remaining_ = ~std::uint64_t{0};  // bytes left to read (a chunk's end)
  std::uint64_t line_ = 0;
  std::uint64_t frames_ = 0;
  std::uint64_t skipped_ = 0;
  std::uint64_t skipped_fd_ = 0;
  std::vector<std::string> interfaces_;
  std::size_t interface_index_ = 0;
  char last_name_[16] = {};
  std::size_t last_name_size_ = 99;  // no name yet
  // Its first eight characters as a little-endian word and the mask of its length in
  // them (names of up to 8 characters are compared as one word).
  std::uint64_t last_name_word_ = 0;
  std::uint64_t last_name_mask_ = 0;
  std::size_t last_name_index_ = 0;   // index of last_name_ in interfaces_
  char direction_ = 0;
  int decimals_ = 6;
  // The seconds of the last timestamp read by the fast path: its first eight characters
  // as a little-endian word, the two after them (none yet: a value no two characters
  // give), and their value in ns.
  std::uint64_t last_sec_digits_ = 0;
  std::uint32_t last_sec_tail_ = ~std::uint32_t{0};
  std::int64_t last_sec_ns_ = 0;
};

struct CandumpWriteOptions {
  /// Timestamp decimals: 6 as candump writes (time floored to the microsecond) or 9.
  int decimals = 6;
  /// Seconds are zero-padded to this many digits: 10 as candump writes ("%010lu");
  /// 0 for no padding, as asc2log writes ("%lu").
  int seconds_width = 10;
  /// Interface names are right-aligned to this width, as candump does ("%*s") with the
  /// length of the longest interface name it was given; 0 for no padding.
  int interface_width = 0;
};

/// The longest line format_candump_line() writes, newline included.
inline constexpr std::size_t kMaxCandumpLineChars = 224;  // CAN FD: 64 bytes

/// Writes one log line (with '\n') into `out`, which must hold kMaxCandumpLineChars.
/// `direction` is 'R', 'T' or '\0' (none). Throws std::invalid_argument on a negative
/// time, an interface name that is empty, longer than 15 or contains a blank, or a bad
/// option. Returns the length.
std::size_t format_candump_line(char* out, const TimedFrame& frame, std::string_view interface_name,
                                char direction = '\0', const CandumpWriteOptions& options = {});
std::string format_candump_line(const TimedFrame& frame, std::string_view interface_name,
                                char direction = '\0', const CandumpWriteOptions& options = {});

/// Writes a candump log to a temporary file next to `path`; commit() renames it into
/// place, so a failed run leaves no partial log behind (the destructor removes it).
class CandumpWriter {
 public:
  explicit CandumpWriter(std::string path, CandumpWriteOptions options = {});
  ~CandumpWriter();
  CandumpWriter(CandumpWriter&& other) noexcept;
  CandumpWriter& operator=(CandumpWriter&&) = delete;
  CandumpWriter(const CandumpWriter&) = delete;
  CandumpWriter& operator=(const CandumpWriter&) = delete;

  void write(const TimedFrame& frame, std::string_view interface_name, char direction = '\0');
  /// Flushes, fsyncs and renames the temporary file to `path`. Throws std::system_error.
  void commit();
  std::uint64_t frames_written() const { return frames_; }

 private:
  void flush_buffer();

  std::string path_;
  std::string temp_path_;
  CandumpWriteOptions options_;
  int fd_ = -1;
  std::vector<char> buffer_;
  std::size_t used_ = 0;
  std::uint64_t frames_ = 0;
};

}  // namespace hil::can
