#include "can/file_io.hpp"

#include "can/atomic_file.hpp"
#include "can/file_syncer.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <system_error>
#include <utility>

namespace hil::can {
namespace {

[[noreturn]] void throw_errno(const std::string& what) {
  throw std::system_error(errno, std::generic_category(), what);
}

}  // namespace

InputFile::InputFile(const std::string& path, std::size_t buffer_bytes)
    : path_(path), buffer_(new char[buffer_bytes]), capacity_(buffer_bytes) {
  if (path == "-") {
    path_ = "<stdin>";
    standard_input_ = true;
    fd_ = ::fcntl(STDIN_FILENO, F_DUPFD_CLOEXEC, 0);  // our own descriptor: closing it keeps stdin
    if (fd_ < 0) throw_errno("cannot duplicate standard input");
  } else {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) throw_errno("cannot open " + path);
  }
  struct stat st {};
  if (::fstat(fd_, &st) != 0) {
    const int e = errno;
    ::close(fd_);
    fd_ = -1;
    errno = e;
    throw_errno("cannot stat " + path_);
  }
  if (S_ISDIR(st.st_mode)) {
    ::close(fd_);
    fd_ = -1;
    errno = EISDIR;
    throw_errno("cannot read " + path_);
  }
  if (S_ISREG(st.st_mode)) file_size_ = static_cast<std::uint64_t>(st.st_size);
}

std::string_view InputFile::peek(std::size_t n) {
  n = std::min(n, capacity_);
  if (pos_ > 0 && size_ - pos_ < n) {
    std::memmove(buffer_.get(), buffer_.get() + pos_, size_ - pos_);
    size_ -= pos_;
    pos_ = 0;
  }
  while (size_ - pos_ < n && !eof_) {
    const ssize_t got = ::read(fd_, buffer_.get() + size_, capacity_ - size_);
    if (got < 0) {
      if (errno == EINTR) continue;
      throw_errno("cannot read " + path_);
    }
    if (got == 0) eof_ = true;
    size_ += static_cast<std::size_t>(got);
  }
  return {buffer_.get() + pos_, std::min(n, size_ - pos_)};
}

int InputFile::release(std::string& unread) {
  unread.append(buffer_.get() + pos_, size_ - pos_);
  offset_ += size_ - pos_;
  pos_ = size_ = 0;
  return std::exchange(fd_, -1);
}

std::string read_text_file(const std::string& path, const TextLimits& limits) {
  InputFile file(path, 1 << 16);
  std::string text;
  std::uint64_t line = 1;
  std::size_t line_start = 0;  // in text
  char buf[1 << 16];
  for (;;) {
    const std::size_t got = file.read(buf, sizeof buf);
    if (got == 0) break;
    for (std::size_t i = 0; i < got; ++i) {
      if (buf[i] == '\n') {
        ++line;
        line_start = text.size() + i + 1;
      } else if (text.size() + i - line_start >= limits.max_line) {
        throw TextLimitError(line, limits.max_line + 1,
                             "a line is longer than " + std::to_string(limits.max_line) + " bytes");
      }
    }
    if (text.size() + got > limits.max_bytes) {
      throw TextLimitError(line, 1, "the file is larger than " + std::to_string(limits.max_bytes >> 20) + " MiB");
    }
    text.append(buf, got);
  }
  return text;
}

InputFile::~InputFile() {
  if (fd_ >= 0) ::close(fd_);
}

InputFile::InputFile(InputFile&& o) noexcept
    : path_(std::move(o.path_)), fd_(std::exchange(o.fd_, -1)), buffer_(std::move(o.buffer_)),
      capacity_(o.capacity_), pos_(o.pos_), size_(o.size_), eof_(o.eof_), offset_(o.offset_),
      file_size_(o.file_size_), standard_input_(o.standard_input_) {}

InputFile& InputFile::operator=(InputFile&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    path_ = std::move(o.path_);
    fd_ = std::exchange(o.fd_, -1);
    buffer_ = std::move(o.buffer_);
    capacity_ = o.capacity_;
    pos_ = o.pos_;
    size_ = o.size_;
    eof_ = o.eof_;
    offset_ = o.offset_;
    file_size_ = o.file_size_;
    standard_input_ = o.standard_input_;
  }
  return *this;
}

bool InputFile::fill() {
  if (eof_) return false;
  if (pos_ > 0) {
    std::memmove(buffer_.get(), buffer_.get() + pos_, size_ - pos_);
    size_ -= pos_;
    pos_ = 0;
  }
  if (size_ == capacity_) return false;
  for (;;) {
    const ssize_t got = ::read(fd_, buffer_.get() + size_, capacity_ - size_);
    if (got < 0) {
      if (errno == EINTR) continue;
      throw_errno("cannot read " + path_);
    }
    if (got == 0) {
      eof_ = true;
      return false;
    }
    size_ += static_cast<std::size_t>(got);
    return true;
  }
}

std::size_t InputFile::read(void* out, std::size_t n) {
  auto* dst = static_cast<char*>(out);
  std::size_t done = 0;
  while (done < n) {
    if (pos_ == size_ && !fill()) break;
    const std::size_t take = std::min(n - done, size_ - pos_);
    std::memcpy(dst + done, buffer_.get() + pos_, take);
    pos_ += take;
    done += take;
  }
  offset_ += done;
  return done;
}

std::size_t InputFile::skip(std::size_t n) {
  std::size_t done = 0;
  while (done < n) {
    if (pos_ == size_ && !fill()) break;
    const std::size_t take = std::min(n - done, size_ - pos_);
    pos_ += take;
    done += take;
  }
  offset_ += done;
  return done;
}

bool InputFile::read_line(std::string_view& line) {
  std::size_t scanned = 0;  // bytes after pos_ known to hold no '\n'
  for (;;) {
    const char* begin = buffer_.get() + pos_;
    const void* nl = std::memchr(begin + scanned, '\n', size_ - pos_ - scanned);
    if (nl != nullptr) {
      const auto* end = static_cast<const char*>(nl);
      const std::size_t length = static_cast<std::size_t>(end - begin);
      pos_ += length + 1;
      offset_ += length + 1;
      line = std::string_view(begin, length);
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      return true;
    }
    scanned = size_ - pos_;
    if (!fill()) {
      if (!eof_ && size_ == capacity_) {
        throw std::length_error(path_ + ": a line is longer than " + std::to_string(capacity_) +
                                " bytes");
      }
      if (size_ == pos_) return false;
      begin = buffer_.get() + pos_;
      const std::size_t length = size_ - pos_;
      pos_ = size_;
      offset_ += length;
      line = std::string_view(begin, length);
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      return true;
    }
  }
}

OutputFile::OutputFile(const std::string& path, std::size_t buffer_bytes)
    : path_(path), buffer_(new char[buffer_bytes]), capacity_(buffer_bytes) {
  TemporaryFile t = create_temporary_beside(path);  // the mode the umask gives
  fd_ = t.fd;
  temp_path_ = std::move(t.path);
}

OutputFile::~OutputFile() { discard(); }

OutputFile::OutputFile(OutputFile&& o) noexcept
    : path_(std::move(o.path_)), temp_path_(std::move(o.temp_path_)),
      fd_(std::exchange(o.fd_, -1)), buffer_(std::move(o.buffer_)), capacity_(o.capacity_),
      size_(o.size_), offset_(o.offset_) {}

OutputFile& OutputFile::operator=(OutputFile&& o) noexcept {
  if (this != &o) {
    discard();
    path_ = std::move(o.path_);
    temp_path_ = std::move(o.temp_path_);
    fd_ = std::exchange(o.fd_, -1);
    buffer_ = std::move(o.buffer_);
    capacity_ = o.capacity_;
    size_ = o.size_;
    offset_ = o.offset_;
  }
  return *this;
}

void OutputFile::discard() noexcept {
  if (fd_ >= 0) {
    ::close(fd_);
    ::unlink(temp_path_.c_str());
    fd_ = -1;
  }
}

void OutputFile::flush() {
  std::size_t done = 0;
  while (done < size_) {
    const ssize_t n = ::write(fd_, buffer_.get() + done, size_ - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw_errno("cannot write " + temp_path_);
    }
    done += static_cast<std::size_t>(n);
  }
  size_ = 0;
}

void OutputFile::write(const void* data, std::size_t n) {
  if (fd_ < 0) throw std::logic_error("write to " + path_ + " after commit");
  const auto* src = static_cast<const char*>(data);
  offset_ += n;
  while (n > 0) {
    if (size_ == capacity_) flush();
    const std::size_t take = std::min(n, capacity_ - size_);
    std::memcpy(buffer_.get() + size_, src, take);
    size_ += take;
    src += take;
    n -= take;
  }
}

void OutputFile::commit(FileSyncer* syncer) {
  if (fd_ < 0) throw std::logic_error("commit of " + path_ + " twice");
  flush();
  if (syncer != nullptr) {
    syncer->sync_duplicate(fd_, path_);  // named by where it goes: the rename below
  } else if (::fsync(fd_) != 0) {
    throw_errno("cannot fsync " + temp_path_);
  }
  if (::close(fd_) != 0) {
    fd_ = -1;
    const int e = errno;
    ::unlink(temp_path_.c_str());
    errno = e;
    throw_errno("cannot close " + temp_path_);
  }
  fd_ = -1;
  if (::rename(temp_path_.c_str(), path_.c_str()) != 0) {
    const int e = errno;
    ::unlink(temp_path_.c_str());
    errno = e;
    throw_errno("cannot rename " + temp_path_ + " to " + path_);
  }
}

}  // namespace hil::can
