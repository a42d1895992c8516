#include "can/file_syncer.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <system_error>

namespace hil::can {

FileSyncer::FileSyncer(FsyncCall fsync) : fsync_(fsync ? std::move(fsync) : FsyncCall([](int fd) { return ::fsync(fd); })) {}

FileSyncer::~FileSyncer() {
  {
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  changed_.notify_all();
  if (thread_.joinable()) thread_.join();  // the thread empties the queue before it ends
}

void FileSyncer::sync(int fd, std::string path) {
  std::unique_lock lock(mu_);
  if (!thread_.joinable()) {
    try {
      thread_ = std::thread([this] { loop(); });
    } catch (...) {
      ::close(fd);  // not synced: the caller's error stops the set
      throw;
    }
  }
  changed_.wait(lock, [this] { return queue_.size() < kMaxPending; });
  queue_.emplace_back(fd, std::move(path));
  lock.unlock();
  changed_.notify_all();
}

void FileSyncer::sync_duplicate(int fd, std::string path) {
  const int copy = ::fcntl(fd, F_DUPFD_CLOEXEC, 0);
  if (copy < 0) throw std::system_error(errno, std::generic_category(), path + ": cannot duplicate its descriptor");
  sync(copy, std::move(path));
}

void FileSyncer::wait() {
  std::unique_lock lock(mu_);
  changed_.wait(lock, [this] { return queue_.empty() && !busy_; });
  if (error_ != 0) throw std::system_error(error_, std::generic_category(), error_what_);
}

void FileSyncer::loop() {
  std::unique_lock lock(mu_);
  for (;;) {
    changed_.wait(lock, [this] { return !queue_.empty() || stop_; });
    if (queue_.empty()) return;  // stopped, and nothing left
    auto [fd, path] = std::move(queue_.front());
    queue_.pop_front();
    busy_ = true;
    lock.unlock();
    changed_.notify_all();  // room for another hand-over
    int error = 0;
    const char* what = nullptr;
    if (fsync_(fd) != 0) {
      error = errno;
      what = ": fsync";
    }
    if (::close(fd) != 0 && error == 0) {
      error = errno;
      what = ": close";
    }
    lock.lock();
    busy_ = false;
    if (error != 0 && error_ == 0) {
      error_ = error;
      error_what_ = path + what;
    }
    changed_.notify_all();
  }
}

}  // namespace hil::can
