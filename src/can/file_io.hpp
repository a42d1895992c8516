#pragma once
// Buffered file access for the trace readers and writers: every system call checked, errors
// as std::system_error carrying errno and the path; handles move-only.
//
// InputFile reads through one fixed buffer (no allocation per record). OutputFile writes a
// temporary file next to the target and renames it over the target in commit(), so a
// failed or abandoned write never leaves a partial file under the real name.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>

namespace hil::can {

class FileSyncer;

class InputFile {
 public:
  /// Opens `path` for reading ("-": standard input, named "<stdin>"); throws
  /// std::system_error if it cannot. Pipes, FIFOs and terminals are read as streams:
  /// nothing is ever read twice or reopened.
  explicit InputFile(const std::string& path, std::size_t buffer_bytes = std::size_t{1} << 18);
  ~InputFile();
  InputFile(InputFile&& other) noexcept;
  InputFile& operator=(InputFile&& other) noexcept;
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;

  /// Reads up to `n` bytes into `out`; returns how many (less than n only at end of file).
  std::size_t read(void* out, std::size_t n);
  /// Skips `n` bytes; returns how many were skipped (less only at end of file).
  std::size_t skip(std::size_t n);
  /// The next line without its '\n' (and without a trailing '\r'), valid until the next
  /// call; false at end of file. A last line without '\n' is returned too. Lines longer
  /// than the buffer throw std::length_error.
  bool read_line(std::string_view& line);
  /// The next bytes without consuming them: reads until `n` bytes are buffered (at most
  /// the buffer's size) or the input ends; the view is valid until the next call.
  std::string_view peek(std::size_t n);
  /// Gives up the descriptor to another reader: returns it and appends the bytes read
  /// but not yet consumed to `unread`. The InputFile is empty afterwards.
  int release(std::string& unread);
  /// Bytes consumed so far: the offset of the next byte read.
  std::uint64_t offset() const { return offset_; }
  /// The file's size for progress, 0 when it is not a regular file (a pipe, stdin).
  std::uint64_t size() const { return file_size_; }
  const std::string& path() const { return path_; }
  /// True when opened as "-": standard input, read as a stream even if it is a file.
  bool standard_input() const { return standard_input_; }
  std::size_t buffer_size() const { return capacity_; }

 private:
  bool fill();  // moves the unread tail to the front, reads more; false if nothing new
  std::string path_;
  int fd_ = -1;
  std::unique_ptr<char[]> buffer_;
  std::size_t capacity_ = 0;
  std::size_t pos_ = 0;
  std::size_t size_ = 0;
  bool eof_ = false;
  std::uint64_t offset_ = 0;
  std::uint64_t file_size_ = 0;
  bool standard_input_ = false;
};

/// Limits of read_text_file().
struct TextLimits {
  std::size_t max_bytes = std::size_t{64} << 20;  // a catalogue or configuration file
  std::size_t max_line = 65536;
};

/// What read_text_file() throws when a limit is passed: `line` (1-based) is the line
/// that was too long, or the line reached when the file grew past max_bytes.
class TextLimitError : public std::runtime_error {
 public:
  TextLimitError(std::uint64_t line, std::uint64_t column, const std::string& what)
      : std::runtime_error(what), line_(line), column_(column) {}
  std::uint64_t line() const { return line_; }
  std::uint64_t column() const { return column_; }  // the first byte past the limit

 private:
  std::uint64_t line_, column_;
};

/// Reads a whole text file ("-": standard input) in bounded memory and time: stops at
/// the first line longer than max_line or when the file passes max_bytes. Throws
/// std::system_error (errno and path) and TextLimitError.
std::string read_text_file(const std::string& path, const TextLimits& limits = {});

class OutputFile {
 public:
  /// Creates a temporary file in the directory of `path`; throws std::system_error.
  explicit OutputFile(const std::string& path, std::size_t buffer_bytes = std::size_t{1} << 16);
  /// Removes the temporary file unless commit() succeeded.
  ~OutputFile();
  OutputFile(OutputFile&& other) noexcept;
  OutputFile& operator=(OutputFile&& other) noexcept;
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  void write(const void* data, std::size_t n);
  /// Flushes, syncs, closes and renames the temporary file to the target path. With
  /// `syncer`, the sync is left to its thread: only for a target that is itself a
  /// temporary of an AtomicFileSet sharing that syncer, whose commit waits for it.
  void commit(FileSyncer* syncer = nullptr);
  std::uint64_t offset() const { return offset_; }
  const std::string& path() const { return path_; }

 private:
  void flush();
  void discard() noexcept;
  std::string path_;
  std::string temp_path_;
  int fd_ = -1;
  std::unique_ptr<char[]> buffer_;
  std::size_t capacity_ = 0;
  std::size_t size_ = 0;
  std::uint64_t offset_ = 0;
};

}  // namespace hil::can
