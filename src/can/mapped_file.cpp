#include "can/mapped_file.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <cerrno>
#include <mutex>
#include <stdexcept>
#include <system_error>
#include <utility>

namespace hil::can {
namespace {

// The live ranges the SIGBUS handler may answer for. A slot is claimed with `used`, then
// filled; the handler reads only atomics (lock-free for these types on Linux).
struct Slot {
  std::atomic<bool> used{false};
  std::atomic<std::uintptr_t> begin{0};  // 0: not (yet, or any longer) a range
  std::atomic<std::uintptr_t> end{0};
  std::atomic<bool> faulted{false};
};
constexpr int kSlots = 64;
Slot g_slots[kSlots];
static_assert(std::atomic<std::uintptr_t>::is_always_lock_free && std::atomic<bool>::is_always_lock_free);

struct sigaction g_previous {};
std::uintptr_t g_page = 4096;
std::once_flag g_install_once;

void on_sigbus(int sig, siginfo_t* info, void* context) {
  const auto at = reinterpret_cast<std::uintptr_t>(info->si_addr);
  for (Slot& s : g_slots) {
    const std::uintptr_t begin = s.begin.load(std::memory_order_acquire);
    const std::uintptr_t end = s.end.load(std::memory_order_acquire);
    if (begin == 0 || at < begin || at >= end) continue;
    // Zero pages from the faulting page to the range's end: the access resumes and reads 0.
    const std::uintptr_t page = at & ~(g_page - 1);
    void* p = ::mmap(reinterpret_cast<void*>(page), end - page, PROT_READ,
                     MAP_PRIVATE | MAP_ANONYMOUS | MAP_FIXED, -1, 0);
    if (p != MAP_FAILED) {
      s.faulted.store(true, std::memory_order_release);
      return;
    }
    break;
  }
  // Not ours (or not mendable): what was there before.
  if ((g_previous.sa_flags & SA_SIGINFO) != 0 && g_previous.sa_sigaction != nullptr) {
    g_previous.sa_sigaction(sig, info, context);
    return;
  }
  if (g_previous.sa_handler != SIG_DFL && g_previous.sa_handler != SIG_IGN) {
    g_previous.sa_handler(sig);
    return;
  }
  // The default action: restored, the access faults again and the process ends with SIGBUS.
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  sigemptyset(&dfl.sa_mask);
  ::sigaction(SIGBUS, &dfl, nullptr);
}

void install_handler() {
  const long page = ::sysconf(_SC_PAGESIZE);
  if (page > 0) g_page = static_cast<std::uintptr_t>(page);
  struct sigaction sa {};
  sa.sa_sigaction = &on_sigbus;
  sa.sa_flags = SA_SIGINFO;
  sigemptyset(&sa.sa_mask);
  if (::sigaction(SIGBUS, &sa, &g_previous) != 0) {
    throw std::system_error(errno, std::generic_category(), "cannot install the SIGBUS handler of mapped files");
  }
}

int claim_slot() {
  for (int i = 0; i < kSlots; ++i) {
    bool expected = false;
    if (g_slots[i].used.compare_exchange_strong(expected, true, std::memory_order_acq_rel)) return i;
  }
  return -1;
}


// True if the process holds locked memory (mlock, mlockall: /proc/self/status VmLck). With
// mlockall(MCL_FUTURE), as a real-time bench runs, a new mapping would be read in and
// locked whole at once, and its pages could not be given back: such a process reads.
bool memory_locked() {
  const int fd = ::open("/proc/self/status", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;  // no /proc: nothing says so
  char buf[4096];
  ssize_t n;
  do {
    n = ::read(fd, buf, sizeof buf - 1);
  } while (n < 0 && errno == EINTR);
  ::close(fd);
  if (n <= 0) return false;
  buf[n] = '\0';
  const char* at = std::strstr(buf, "VmLck:");
  if (at == nullptr) return false;
  at += 6;
  while (*at == ' ' || *at == '\t') ++at;
  return *at != '0';
}

}  // namespace

MappedRange MappedRange::map(int fd, std::uint64_t begin, std::uint64_t end) {
  if (end <= begin) throw std::invalid_argument("an empty or reversed range cannot be mapped");
  MappedRange r;
  if (memory_locked()) return r;
  std::call_once(g_install_once, install_handler);
  const int slot = claim_slot();
  if (slot < 0) return r;  // more live ranges than the table holds: read(2) instead
  const std::uint64_t aligned = begin & ~static_cast<std::uint64_t>(g_page - 1);
  const auto length = static_cast<std::size_t>(end - aligned);
  void* p = ::mmap(nullptr, length, PROT_READ, MAP_PRIVATE, fd, static_cast<off_t>(aligned));
  if (p == MAP_FAILED) {  // ENODEV and the like: this file is read, not mapped
    g_slots[slot].used.store(false, std::memory_order_release);
    return r;
  }
  r.base_ = static_cast<char*>(p);
  r.length_ = length;
  r.data_ = r.base_ + (begin - aligned);
  r.size_ = static_cast<std::size_t>(end - begin);
  r.end_ = end;
  r.slot_ = slot;
  Slot& s = g_slots[slot];
  s.faulted.store(false, std::memory_order_relaxed);
  s.end.store(reinterpret_cast<std::uintptr_t>(r.base_) + length, std::memory_order_release);
  s.begin.store(reinterpret_cast<std::uintptr_t>(r.base_), std::memory_order_release);
  // Hints only: a kernel that ignores them reads the file all the same.
  (void)::madvise(p, length, MADV_SEQUENTIAL);
  (void)::madvise(p, length, MADV_WILLNEED);
  return r;
}

void MappedRange::unmap() noexcept {
  if (base_ == nullptr) return;
  Slot& s = g_slots[slot_];
  s.begin.store(0, std::memory_order_release);
  s.end.store(0, std::memory_order_release);
  ::munmap(base_, length_);  // fails only for a range that is not mapped
  s.used.store(false, std::memory_order_release);
  base_ = nullptr;
  data_ = nullptr;
}

MappedRange::~MappedRange() { unmap(); }

MappedRange::MappedRange(MappedRange&& o) noexcept
    : base_(std::exchange(o.base_, nullptr)), length_(o.length_), data_(std::exchange(o.data_, nullptr)),
      size_(o.size_), released_(o.released_), end_(o.end_), slot_(std::exchange(o.slot_, -1)) {}

MappedRange& MappedRange::operator=(MappedRange&& o) noexcept {
  if (this != &o) {
    unmap();
    base_ = std::exchange(o.base_, nullptr);
    length_ = o.length_;
    data_ = std::exchange(o.data_, nullptr);
    size_ = o.size_;
    released_ = o.released_;
    end_ = o.end_;
    slot_ = std::exchange(o.slot_, -1);
  }
  return *this;
}

void MappedRange::release_before(std::size_t offset) {
  if (base_ == nullptr) return;
  const std::size_t upto = (static_cast<std::size_t>(data_ - base_) + offset) & ~static_cast<std::size_t>(g_page - 1);
  if (upto <= released_) return;
  if (::madvise(base_ + released_, upto - released_, MADV_DONTNEED) != 0) {
    // EINVAL: the pages were locked since (mlockall after the mapping): they stay.
    if (errno == EINVAL) {
      released_ = length_;
      return;
    }
    throw std::system_error(errno, std::generic_category(), "cannot release pages of a mapped file");
  }
  released_ = upto;
}

void MappedRange::populate(std::size_t offset, std::size_t n) const {
  if (base_ == nullptr || n == 0) return;
  const std::size_t from = (static_cast<std::size_t>(data_ - base_) + offset) & ~static_cast<std::size_t>(g_page - 1);
  const std::size_t to = std::min(length_, static_cast<std::size_t>(data_ - base_) + offset + n);
  if (to > from) (void)::madvise(base_ + from, to - from, MADV_POPULATE_READ);
}

bool MappedRange::shrunk(int fd) const {
  if (slot_ >= 0 && g_slots[slot_].faulted.load(std::memory_order_acquire)) return true;
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw std::system_error(errno, std::generic_category(), "cannot stat a mapped file");
  return static_cast<std::uint64_t>(st.st_size) < end_;
}

}  // namespace hil::can
