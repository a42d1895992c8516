#include "bench/io/telemetry.hpp"

#include <cerrno>
#include <cstdio>
#include <stdexcept>
#include <system_error>

#include <unistd.h>

#include <fmt/format.h>
#include <lcm/lcm-cpp.hpp>

#include "can/atomic_file.hpp"

namespace hil::bench {

TelemetryLog::TelemetryLog(std::string path) : path_(std::move(path)) {
  // A unique name, created with the umask's mode; LCM's writer then opens it by name.
  can::TemporaryFile t = can::create_temporary_beside(path_);
  ::close(t.fd);
  temp_path_ = std::move(t.path);
  errno = 0;
  log_ = std::make_unique<lcm::LogFile>(temp_path_, "w");
  if (!log_->good()) {
    const int e = errno;
    log_.reset();
    std::remove(temp_path_.c_str());
    throw std::system_error(e ? e : EIO, std::generic_category(), temp_path_ + ": cannot create LCM log");
  }
  // A run writes thousands of small events: a 64 KiB buffer instead of stdio's 4 KiB makes
  // a write(2) per 64 KiB. Not larger, so the kernel copies a buffer that is still in the
  // cache (with 1 MiB the run's system time rose). The bytes in the file are the same.
  constexpr std::size_t kBufferBytes = std::size_t{1} << 16;
  buffer_ = std::make_unique<char[]>(kBufferBytes);
  if (std::FILE* f = log_->getFilePtr(); f == nullptr || std::setvbuf(f, buffer_.get(), _IOFBF, kBufferBytes) != 0) {
    log_.reset();
    std::remove(temp_path_.c_str());
    throw std::system_error(EIO, std::generic_category(), temp_path_ + ": cannot set the LCM log's buffer");
  }
}

TelemetryLog::~TelemetryLog() {
  if (log_) {
    log_.reset();
    std::remove(temp_path_.c_str());  // not committed: leave nothing behind
  }
}

TelemetryLog::TelemetryLog(TelemetryLog&&) noexcept = default;
TelemetryLog& TelemetryLog::operator=(TelemetryLog&&) noexcept = default;

void TelemetryLog::publish_to(const std::string& lcm_url, std::string channel_suffix) {
  channel_suffix_ = std::move(channel_suffix);
  lcm_ = std::make_unique<lcm::LCM>(lcm_url);
  if (!lcm_->good()) {
    lcm_.reset();
    throw std::runtime_error(fmt::format("LCM: cannot open provider '{}'", lcm_url));
  }
}

void TelemetryLog::write_raw(const std::string& channel, can::TimeNs t_ns,
                             const std::string& bytes) {
  if (!log_) throw std::logic_error("TelemetryLog: write after commit");
  lcm::LogEvent ev{};
  ev.eventnum = static_cast<int64_t>(events_);
  ev.timestamp = t_ns / 1000;
  ev.channel = channel;
  ev.datalen = static_cast<int32_t>(bytes.size());
  ev.data = const_cast<char*>(bytes.data());
  if (log_->writeEvent(&ev) != 0) {
    throw std::system_error(errno, std::generic_category(), temp_path_ + ": LCM log write failed");
  }
  ++events_;
  // A message the provider refuses (a full socket buffer) is counted, not fatal: the log
  // keeps it, and the run reports the count.
  if (lcm_ && lcm_->publish(channel + channel_suffix_, bytes.data(), static_cast<unsigned>(bytes.size())) != 0) {
    ++publish_failures_;
  }
}

void TelemetryLog::commit() {
  if (!log_) return;
  std::FILE* f = log_->getFilePtr();
  if (f != nullptr && (std::fflush(f) != 0 || ::fsync(::fileno(f)) != 0)) {
    const int e = errno;
    log_.reset();
    std::remove(temp_path_.c_str());
    throw std::system_error(e, std::generic_category(), temp_path_ + ": flush failed");
  }
  log_.reset();
  if (std::rename(temp_path_.c_str(), path_.c_str()) != 0) {
    const int e = errno;
    std::remove(temp_path_.c_str());
    throw std::system_error(e, std::generic_category(), fmt::format("cannot rename {} to {}", temp_path_, path_));
  }
}

}  // namespace hil::bench
