#pragma once
// A read-only view of a range of a regular file through mmap(2), for readers that parse a
// large file in place instead of copying it through read(2): MAP_PRIVATE, madvise
// SEQUENTIAL and WILLNEED, and the pages behind the reader given back as it goes
// (MADV_DONTNEED), so the resident set stays at about one window however large the file.
//
// A file that shrinks while it is mapped: the kernel raises SIGBUS on an access to a page
// past its new end. The first MappedRange installs a SIGBUS handler (once per process)
// that looks the faulting address up in a fixed table of the live ranges; for an address
// of one, it maps anonymous zero pages over the rest of that range (mmap with MAP_FIXED,
// a plain system call on Linux) and marks the range, and the access resumes and reads
// zeros. Any other SIGBUS goes to the disposition that was there before (default: the
// process dies as it would have). A reader sees the zeros as bytes that make no sense
// (no line end there) and asks shrunk(), which also compares the file's size by fstat(2)
// (a shrink within the last page reads zeros without any signal), so it reports the
// shrink as an error instead of parsing it.
//
// Written by hand: no Debian library maps a file with this guard.

#include <cstddef>
#include <cstdint>

namespace hil::can {

class MappedRange {
 public:
  MappedRange() = default;
  /// Maps bytes [begin, end) of the open regular file `fd` (not owned). Returns an empty
  /// range (valid() false) when the kernel cannot map this file (e.g. a file system
  /// without mmap), when the table of live ranges is full, or when the process holds
  /// locked memory (mlockall: a mapping would be read in and locked whole): the caller
  /// then reads the file as before. Throws std::invalid_argument for an empty or
  /// reversed range.
  static MappedRange map(int fd, std::uint64_t begin, std::uint64_t end);
  ~MappedRange();
  MappedRange(MappedRange&& other) noexcept;
  MappedRange& operator=(MappedRange&& other) noexcept;
  MappedRange(const MappedRange&) = delete;
  MappedRange& operator=(const MappedRange&) = delete;

  bool valid() const { return data_ != nullptr; }
  /// The first byte of the range (file offset `begin`) and its length.
  const char* data() const { return data_; }
  std::size_t size() const { return size_; }
  /// Gives back the pages wholly before data() + offset (they are read again from the
  /// file if touched later); none once they are locked (mlockall after the mapping).
  /// Throws std::system_error if madvise fails otherwise.
  void release_before(std::size_t offset);
  /// Maps the pages of bytes [offset, offset + n) of the range ahead of their use, in one
  /// system call instead of a page fault per few pages. A hint: failures are ignored (a
  /// page past a shrunk file's end is left to the SIGBUS answer).
  void populate(std::size_t offset, std::size_t n) const;
  /// True once the file is shorter than the mapped range's end (by fstat of `fd`, which
  /// must still be open) or an access past its end has been answered with zero pages.
  /// Throws std::system_error if fstat fails.
  bool shrunk(int fd) const;
  /// The file offset one past the range.
  std::uint64_t end_offset() const { return end_; }

 private:
  void unmap() noexcept;
  char* base_ = nullptr;        // page-aligned start of the mapping
  std::size_t length_ = 0;      // of the mapping
  const char* data_ = nullptr;  // base_ + (begin - page-aligned begin)
  std::size_t size_ = 0;
  std::size_t released_ = 0;    // bytes from base_ already given back
  std::uint64_t end_ = 0;
  int slot_ = -1;               // in the SIGBUS table
};

}  // namespace hil::can
