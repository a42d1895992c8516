#include "bench/io/telemetry.hpp"

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <system_error>

#include <fmt/format.h>
#include <lcm/lcm-cpp.hpp>

#include "can/file_syncer.hpp"

namespace hil::bench {

namespace lcm_log {
namespace {

constexpr std::uint32_t kSyncWord = 0xEDA1DA01;  // LCM's, before every event
constexpr std::size_t kHeaderBytes = 4 + 8 + 8 + 4 + 4;
constexpr std::uint32_t kMaxChannelBytes = 999;            // LCM's reader refuses longer ones
constexpr std::uint32_t kMaxDataBytes = std::uint32_t{64} << 20;  // far beyond any message of ours

void put_be(char* at, std::uint64_t value, int bytes) {
  for (int i = bytes - 1; i >= 0; --i) {
    at[i] = static_cast<char>(value & 0xFF);
    value >>= 8;
  }
}

std::uint64_t get_be(const unsigned char* at, int bytes) {
  std::uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | at[i];
  return v;
}

}  // namespace

void append_event(std::string& out, std::int64_t eventnum, std::int64_t timestamp_us, std::string_view channel,
                  std::string_view channel_suffix, std::string_view data) {
  char header[kHeaderBytes];
  put_be(header, kSyncWord, 4);
  put_be(header + 4, static_cast<std::uint64_t>(eventnum), 8);
  put_be(header + 12, static_cast<std::uint64_t>(timestamp_us), 8);
  put_be(header + 20, channel.size() + channel_suffix.size(), 4);
  put_be(header + 24, data.size(), 4);
  out.append(header, sizeof header);
  out.append(channel);
  out.append(channel_suffix);
  out.append(data);
}

Reader::Reader(const std::string& path) : in_(path, std::size_t{1} << 16) {}

bool Reader::next(Event& out) {
  const std::uint64_t at = in_.offset();
  const auto bad = [&](const char* what) {
    return std::system_error(EBADMSG, std::generic_category(),
                             fmt::format("{}: byte {}: not a whole LCM log event ({})", in_.path(), at, what));
  };
  unsigned char header[kHeaderBytes];
  const std::size_t got = in_.read(header, sizeof header);
  if (got == 0) return false;
  if (got < sizeof header) throw bad("the file ends in its header");
  if (get_be(header, 4) != kSyncWord) throw bad("no sync word");
  const std::uint64_t channel_bytes = get_be(header + 20, 4);
  const std::uint64_t data_bytes = get_be(header + 24, 4);
  if (channel_bytes == 0 || channel_bytes > kMaxChannelBytes) throw bad("channel length");
  if (data_bytes > kMaxDataBytes) throw bad("data length");
  channel_.resize(channel_bytes);
  data_.resize(data_bytes);
  if (in_.read(channel_.data(), channel_bytes) != channel_bytes || in_.read(data_.data(), data_bytes) != data_bytes) {
    throw bad("the file ends in its channel or data");
  }
  out.eventnum = static_cast<std::int64_t>(get_be(header + 4, 8));
  out.timestamp_us = static_cast<std::int64_t>(get_be(header + 12, 8));
  out.channel = channel_;
  out.data = data_;
  return true;
}

}  // namespace lcm_log

TelemetryLog::TelemetryLog(std::string path) : path_(std::move(path)) {
  file_.emplace(path_, std::size_t{1} << 16);  // PATH.tmp.PID.N, with the umask's mode
}

TelemetryLog::~TelemetryLog() = default;  // an uncommitted file_ removes its temporary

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
  if (!file_) throw std::logic_error("TelemetryLog: write after commit");
  event_.clear();
  lcm_log::append_event(event_, static_cast<std::int64_t>(events_), t_ns / 1000, channel, {}, bytes);
  file_->write(event_.data(), event_.size());
  ++events_;
  // A message the provider refuses (a full socket buffer) is counted, not fatal: the log
  // keeps it, and the run reports the count.
  if (lcm_ && lcm_->publish(channel + channel_suffix_, bytes.data(), static_cast<unsigned>(bytes.size())) != 0) {
    ++publish_failures_;
  }
}

void TelemetryLog::commit(can::FileSyncer* syncer) {
  if (!file_) return;
  std::optional<can::OutputFile> file = std::move(file_);
  file_.reset();
  file->commit(syncer);
}

}  // namespace hil::bench
