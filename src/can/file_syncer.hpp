#pragma once
// Syncs finished output files on a thread of its own (fsync(2), then close), so that a run
// writing many files does not wait for the disk file by file: a campaign hands each
// scenario's files over when the scenario ends and runs the next one while the disk
// catches up (each fsync on ext4 waits for a journal commit, about 4 ms here, and a paper
// campaign made 84 of them in line, 0.33 s of its 1.5 s by strace -T). AtomicFileSet::commit waits for
// every file its members handed over (wait()) before it renames any into place, so a file
// put in place is on disk whole, as with an fsync in line.
//
// What is handed over is a descriptor the file was written through (a duplicate of it,
// sync_duplicate): fsync reports a write-back error to the open file it happened under,
// whereas a file closed before its sync and opened again later may lose that error with
// its inode evicted from the cache. At most kMaxPending files wait at once (a hand-over
// beyond that blocks until one is done), so the descriptors held stay bounded whatever
// the number of files: 16, two scenarios' worth, so that a run of many short scenarios
// keeps under the soak test's 64 descriptors (with 64 waiting it held 87) and waits for
// the disk once it is that far ahead of it.

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <utility>

namespace hil::can {

class FileSyncer {
 public:
  /// The system call that syncs a descriptor (::fsync; tests make it fail or log it).
  using FsyncCall = std::function<int(int fd)>;
  explicit FileSyncer(FsyncCall fsync = {});
  FileSyncer(const FileSyncer&) = delete;
  FileSyncer& operator=(const FileSyncer&) = delete;
  /// Syncs and closes what is still handed over (an error then is dropped: wait() is where
  /// errors are reported).
  ~FileSyncer();

  /// Takes `fd`, a descriptor of the written and flushed file that `path` names in an
  /// error: synced and closed on the syncer's thread. Throws std::system_error when the
  /// thread cannot be started (`fd` is then closed).
  void sync(int fd, std::string path);
  /// Hands over a duplicate of `fd` (F_DUPFD_CLOEXEC): the caller closes its own. Throws
  /// std::system_error with errno and `path`.
  void sync_duplicate(int fd, std::string path);
  /// Waits until every file handed over is synced and closed. Throws std::system_error
  /// (errno and "PATH: fsync", or "PATH: close") of the first one that failed, at this and
  /// every later call.
  void wait();

  static constexpr std::size_t kMaxPending = 16;

 private:
  void loop();
  FsyncCall fsync_;
  std::mutex mu_;
  std::condition_variable changed_;  // a file handed over or done, or the end
  std::deque<std::pair<int, std::string>> queue_;
  bool busy_ = false;  // the thread is syncing one it took from the queue
  bool stop_ = false;
  int error_ = 0;      // errno of the first failure
  std::string error_what_;
  std::thread thread_;  // started at the first hand-over
};

}  // namespace hil::can
