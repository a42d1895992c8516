// The mapped view of a file range: its bytes, the pages given back, and a file that
// shrinks under it (zero pages instead of SIGBUS for a live range, the old disposition for
// any other address).
#include "can/mapped_file.hpp"

#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <limits>
#include <string>

#include "can/unique_fd.hpp"
#include "trace_test_util.hpp"

namespace hil::can {
namespace {

std::string numbered_bytes(std::size_t n) {
  std::string s(n, '\0');
  for (std::size_t i = 0; i < n; ++i) s[i] = static_cast<char>('a' + (i * 7 + i / 4096) % 26);
  return s;
}

UniqueFd open_read(const std::string& path) {
  UniqueFd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  EXPECT_TRUE(fd.valid()) << path;
  return fd;
}

TEST(MappedRange, HoldsTheBytesOfARangeThatStartsInsideAPage) {
  test::TempDir dir;
  const std::string path = dir.file("bytes");
  const std::string text = numbered_bytes(5 * 4096 + 123);
  test::write_text(path, text);
  const UniqueFd fd = open_read(path);
  MappedRange r = MappedRange::map(fd.get(), 5000, 3 * 4096 + 77);
  ASSERT_TRUE(r.valid());
  ASSERT_EQ(r.size(), 3 * 4096 + 77 - 5000U);
  EXPECT_EQ(std::string(r.data(), r.size()), text.substr(5000, r.size()));
  EXPECT_EQ(r.end_offset(), 3 * 4096 + 77U);
  // Pages given back are read again from the file when touched.
  r.release_before(r.size() - 10);
  EXPECT_EQ(std::string(r.data(), r.size()), text.substr(5000, r.size()));
  EXPECT_FALSE(r.shrunk(fd.get()));
  // Moved, the range is the new owner's.
  MappedRange moved = std::move(r);
  EXPECT_FALSE(r.valid());
  EXPECT_EQ(std::string(moved.data(), 10), text.substr(5000, 10));
  EXPECT_THROW(MappedRange::map(fd.get(), 10, 10), std::invalid_argument);
}

TEST(MappedRange, AFileCutShortReadsZerosPastItsEndAndSaysItShrank) {
  test::TempDir dir;
  const std::string path = dir.file("bytes");
  const std::string text = numbered_bytes(16 * 4096);
  test::write_text(path, text);
  const UniqueFd fd = open_read(path);
  const MappedRange r = MappedRange::map(fd.get(), 0, text.size());
  ASSERT_TRUE(r.valid());
  ASSERT_EQ(::truncate(path.c_str(), 4 * 4096 + 100), 0);
  EXPECT_TRUE(r.shrunk(fd.get()));
  // Inside the last page: the kernel's zeros. Past it: the SIGBUS answered with zero pages.
  EXPECT_EQ(r.data()[4 * 4096 + 99], text[4 * 4096 + 99]);
  EXPECT_EQ(r.data()[4 * 4096 + 100], '\0');
  volatile const char* far = r.data() + 9 * 4096 + 5;
  EXPECT_EQ(*far, '\0');
  EXPECT_EQ(r.data()[16 * 4096 - 1], '\0');
  EXPECT_EQ(std::string(r.data(), 4 * 4096), text.substr(0, 4 * 4096));
}

TEST(MappedRange, AFileThatKeepsItsLengthHasNotShrunk) {
  test::TempDir dir;
  const std::string path = dir.file("bytes");
  test::write_text(path, numbered_bytes(3 * 4096));
  const UniqueFd fd = open_read(path);
  const MappedRange r = MappedRange::map(fd.get(), 4096, 3 * 4096);
  ASSERT_TRUE(r.valid());
  EXPECT_FALSE(r.shrunk(fd.get()));
  // Shrinking only below the range's start is still a shrink of the range.
  ASSERT_EQ(::truncate(path.c_str(), 3 * 4096 - 1), 0);
  EXPECT_TRUE(r.shrunk(fd.get()));
}

// /proc/self/status's VmLck is above 0 kB: the kernel holds locked pages of this process.
bool status_says_memory_locked() {
  std::ifstream in("/proc/self/status");
  std::string key;
  long kib = 0;
  while (in >> key) {
    if (key == "VmLck:") return (in >> kib) && kib > 0;
    in.ignore(std::numeric_limits<std::streamsize>::max(), '\n');
  }
  return false;
}

// A process with locked memory (mlockall, as the real-time bench runs) is not given a
// mapping: it would be read in and locked whole, its pages never given back. Before the
// lock the same file is mapped. In a child process, which the lock does not outlive.
TEST(MappedRange, AProcessWithLockedMemoryReadsInsteadOfMapping) {
  test::TempDir dir;
  const std::string path = dir.file("bytes");
  test::write_text(path, numbered_bytes(8 * 4096));
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    const UniqueFd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
    if (!fd.valid()) std::_Exit(3);
    if (!MappedRange::map(fd.get(), 0, 8 * 4096).valid()) std::_Exit(4);  // unlocked: mapped
    if (::mlockall(MCL_CURRENT | MCL_FUTURE) != 0) std::_Exit(5);
    // AddressSanitizer's mlockall returns 0 and locks nothing: what counts is VmLck.
    if (!status_says_memory_locked()) std::_Exit(7);
    std::_Exit(MappedRange::map(fd.get(), 0, 8 * 4096).valid() ? 6 : 0);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  if (WEXITSTATUS(status) == 5) GTEST_SKIP() << "mlockall is not permitted here";
  if (WEXITSTATUS(status) == 7) GTEST_SKIP() << "mlockall returned 0 and locked nothing (a sanitizer build)";
  EXPECT_EQ(WEXITSTATUS(status), 0) << "3: open failed, 4: not mapped unlocked, 6: mapped while locked";
}

// A SIGBUS at an address of no live range (here a mapping of our own) still ends the
// process: the handler passes it on to the default disposition.
TEST(MappedRangeDeathTest, ASigbusOutsideEveryRangeStillEndsTheProcess) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
#if defined(__SANITIZE_ADDRESS__)
  // What was there before is AddressSanitizer's handler: it reports the BUS and ends the
  // process (abort_on_error: SIGABRT, else exit code 1).
  const auto ended_as_before = [](int status) {
    return (WIFSIGNALED(status) && WTERMSIG(status) == SIGABRT) || (WIFEXITED(status) && WEXITSTATUS(status) == 1);
  };
  const char* const report = "AddressSanitizer: BUS";
#else
  const auto ended_as_before = ::testing::KilledBySignal(SIGBUS);
  const char* const report = "";
#endif
  // The threadsafe style runs this body again in a child that dies before any destructor
  // runs, so the child makes its file, opens it and removes it (and its folder) before the
  // fault: the descriptors keep the file alive and nothing is left behind.
  EXPECT_EXIT(
      {
        UniqueFd fd;
        UniqueFd writable;
        {
          test::TempDir dir;
          const std::string path = dir.file("bytes");
          test::write_text(path, numbered_bytes(4 * 4096));
          fd = open_read(path);
          writable = UniqueFd(::open(path.c_str(), O_RDWR | O_CLOEXEC));
        }
        const MappedRange live = MappedRange::map(fd.get(), 0, 4 * 4096);  // installs the handler
        void* p = ::mmap(nullptr, 4 * 4096, PROT_READ, MAP_PRIVATE, fd.get(), 0);
        if (!writable.valid() || p == MAP_FAILED || ::ftruncate(writable.get(), 100) != 0) std::_Exit(3);
        volatile const char* outside = static_cast<const char*>(p) + 3 * 4096;
        (void)*outside;
        std::_Exit(live.valid() ? 0 : 4);
      },
      ended_as_before, report);
}

}  // namespace
}  // namespace hil::can
