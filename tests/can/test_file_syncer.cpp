#include "can/file_syncer.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <filesystem>
#include <mutex>
#include <set>
#include <string>
#include <system_error>

namespace hil::can {
namespace {

namespace fs = std::filesystem;

std::size_t open_descriptors() {
  return static_cast<std::size_t>(std::distance(fs::directory_iterator("/proc/self/fd"), fs::directory_iterator()));
}

// The file a descriptor is open on.
std::string path_of(int fd) { return fs::read_symlink("/proc/self/fd/" + std::to_string(fd)).string(); }

struct FileSyncerTest : ::testing::Test {
  fs::path dir = fs::temp_directory_path() / ("agv-syncer-" + std::to_string(::getpid()));
  void SetUp() override { fs::create_directories(dir); }
  void TearDown() override { fs::remove_all(dir); }
  /// A new file `name` with a few bytes, open for writing.
  int written(const std::string& name) const {
    const int fd = ::open((dir / name).c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    EXPECT_GE(fd, 0) << name;
    EXPECT_EQ(::write(fd, "data", 4), 4);
    return fd;
  }
};

// Every file handed over is synced through a descriptor of it and closed, more files than
// may wait at once too; the descriptors held meanwhile stay within kMaxPending and three:
// the one being synced, and the test's file with its duplicate waiting for room.
TEST_F(FileSyncerTest, SyncsAndClosesEveryFileHandedOver) {
  std::mutex mu;
  std::set<std::string> synced;
  const std::size_t before = open_descriptors();
  std::size_t most_open = 0;
  {
    FileSyncer syncer([&](int fd) {
      std::lock_guard lock(mu);
      synced.insert(path_of(fd));
      most_open = std::max(most_open, open_descriptors());
      return ::fsync(fd);  // a real one: the hand-overs run ahead of it
    });
    for (int i = 0; i < 3 * static_cast<int>(FileSyncer::kMaxPending); ++i) {
      const std::string name = "f" + std::to_string(i);
      const int fd = written(name);
      syncer.sync_duplicate(fd, name);
      ASSERT_EQ(::close(fd), 0);
    }
    syncer.wait();
    EXPECT_EQ(synced.size(), 3 * FileSyncer::kMaxPending);
    EXPECT_EQ(synced.count((dir / "f7").string()), 1U);
    EXPECT_EQ(open_descriptors(), before);  // each closed once synced
    EXPECT_LE(most_open, before + FileSyncer::kMaxPending + 3);
  }
  EXPECT_EQ(open_descriptors(), before);
}

// A sync that fails is reported by wait(), with errno and the file's name, at every call;
// the files after it are still synced and closed.
TEST_F(FileSyncerTest, AFailedSyncIsReportedByWaitWithItsFile) {
  const std::size_t before = open_descriptors();
  int synced = 0;
  FileSyncer syncer([&](int fd) {
    if (path_of(fd) == (dir / "b").string()) {
      errno = EIO;
      return -1;
    }
    ++synced;
    return ::fsync(fd);
  });
  for (const char* name : {"a", "b", "c"}) syncer.sync(written(name), (dir / name).string());
  for (int call = 0; call < 2; ++call) {
    try {
      syncer.wait();
      ADD_FAILURE() << "expected the failed sync";
    } catch (const std::system_error& e) {
      EXPECT_EQ(e.code().value(), EIO);
      EXPECT_EQ(std::string(e.what()).rfind((dir / "b").string() + ": fsync", 0), 0U) << e.what();
    }
  }
  EXPECT_EQ(synced, 2);
  EXPECT_EQ(open_descriptors(), before);
}

TEST_F(FileSyncerTest, WaitWithNothingHandedOverReturns) {
  FileSyncer syncer;
  EXPECT_NO_THROW(syncer.wait());
}

}  // namespace
}  // namespace hil::can
