#include "analyzer/inputs.hpp"

#include <fmt/format.h>

#include <sys/stat.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <stdexcept>
#include <system_error>


namespace hil::analyzer {

CandumpSource::CandumpSource(const std::string& path) : path_(path), reader_(path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) size_ = static_cast<std::uint64_t>(st.st_size);
}

bool CandumpSource::next(Record& out) {
  if (!reader_.next(out.frame)) return false;
  out.queued_ns = kNoTime;
  out.sof_ns = kNoTime;
  out.node = -1;
  return true;
}

namespace {
TimeNs monotonic_ns() {
  timespec ts{};
  if (::clock_gettime(CLOCK_MONOTONIC, &ts) != 0) throw std::system_error(errno, std::generic_category(), "clock_gettime");
  return static_cast<TimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
}  // namespace

SocketCanSource::SocketCanSource(const std::string& interface, TimeNs duration_ns, const volatile int* stop_flag)
    : socket_(can::SocketCan::open(interface, [] {
        can::SocketCanOptions o;
        o.fd_frames = true;  // CAN FD frames as well as classical ones
        o.receive_buffer_bytes = 4 << 20;  // a busy host may not read for a while
        return o;
      }())),
      stop_flag_(stop_flag) {
  if (duration_ns > 0) deadline_ns_ = monotonic_ns() + duration_ns;
}

bool SocketCanSource::next(Record& out) {
  for (;;) {
    if (stop_flag_ && *stop_flag_) return false;
    int wait_ms = 200;  // wake up now and then to see the stop flag
    if (deadline_ns_ > 0) {
      const TimeNs left = deadline_ns_ - monotonic_ns();
      if (left <= 0) return false;
      wait_ms = static_cast<int>(std::min<TimeNs>(left / 1'000'000 + 1, 200));
    }
    auto received = socket_.receive(wait_ms);
    if (!received) continue;
    if (received->own_frame) ++own_frames_;  // ours, but on the bus all the same
    dropped_frames_ = received->dropped_total;  // the kernel's running count
    out.frame = received->frame;
    out.queued_ns = kNoTime;
    out.sof_ns = kNoTime;
    out.node = -1;
    return true;
  }
}

TraceReaderSource::TraceReaderSource(std::unique_ptr<can::TraceReader> reader) : reader_(std::move(reader)) {
  if (auto* c = dynamic_cast<can::TraceReaderOf<can::CandumpReader>*>(reader_.get())) candump_ = &c->reader();
}

can::CandumpReader* candump_reader_of(FrameSource& source) {
  if (auto* t = dynamic_cast<TraceReaderSource*>(&source)) return t->candump();
  if (auto* c = dynamic_cast<CandumpSource*>(&source)) return &c->reader();
  return nullptr;
}

bool TraceReaderSource::next(Record& out) {
  if (!reader_->next(out.frame)) return false;
  out.queued_ns = kNoTime;
  out.sof_ns = kNoTime;
  out.node = -1;
  return true;
}

std::string TraceReaderSource::why_empty() const {
  if (const std::uint64_t n = reader_->skipped_packets(); n > 0) {
    return fmt::format("{} holds no CAN frame: {} packet{} of other link types skipped (CAN is LINKTYPE_CAN_SOCKETCAN, 227)",
                       reader_->format_name(), n, n == 1 ? "" : "s");
  }
  return fmt::format("{} holds no CAN frame", reader_->format_name());
}

namespace {
constexpr std::string_view kBenchTraceTag = "# hil-bench-trace";
}  // namespace

bool is_bench_trace(can::InputFile& file) { return file.peek(kBenchTraceTag.size()) == kBenchTraceTag; }

bool is_bench_trace(const std::string& path) {
  can::InputFile file(path, 4096);
  return is_bench_trace(file);
}

BenchTraceSource::Buffer::int_type BenchTraceSource::Buffer::underflow() {
  if (gptr() < egptr()) return traits_type::to_int_type(*gptr());
  const std::size_t got = file_.read(data_, sizeof data_);  // throws std::system_error
  if (got == 0) return traits_type::eof();
  setg(data_, data_, data_ + got);
  return traits_type::to_int_type(*gptr());
}

BenchTraceSource::BenchTraceSource(const std::string& path) : BenchTraceSource(can::InputFile(path)) {}

BenchTraceSource::BenchTraceSource(can::InputFile file)
    : path_(file.path()), buffer_(std::make_unique<Buffer>(std::move(file))), in_(buffer_.get()),
      reader_(in_, path_) {
  in_.exceptions(std::ios::badbit);  // a read error (std::system_error) is not an end of file
}

bool BenchTraceSource::next(Record& out) {
  while (auto event = reader_.next()) {
    if (const auto* f = std::get_if<can::BenchFrameEvent>(&*event)) {
      out.frame.frame = f->frame;
      out.frame.time_ns = f->eof_ns;
      out.queued_ns = f->queued_ns;
      out.sof_ns = f->sof_ns;
      out.node = static_cast<std::int16_t>(f->node);
      return true;
    }
    if (const auto* e = std::get_if<can::BenchErrorEvent>(&*event)) {
      out.frame.frame = e->error_frame;
      out.frame.time_ns = e->end_ns;
      out.queued_ns = kNoTime;
      out.sof_ns = kNoTime;
      out.node = static_cast<std::int16_t>(e->node);
      return true;
    }
    if (const auto* st = std::get_if<can::BenchStateEvent>(&*event)) {
      out.frame.frame = st->error_frame;
      out.frame.time_ns = st->time_ns;
      out.queued_ns = kNoTime;
      out.sof_ns = kNoTime;
      out.node = static_cast<std::int16_t>(st->node);
      return true;
    }
    if (std::holds_alternative<can::BenchDropEvent>(*event)) ++drops_;
    if (std::holds_alternative<can::BenchOverflowEvent>(*event)) ++overflows_;
  }
  return false;
}

std::unique_ptr<FrameSource> open_trace(const std::string& path) {
  can::InputFile file(path);
  if (is_bench_trace(file)) return std::make_unique<BenchTraceSource>(std::move(file));
  const can::TraceFormat format = can::detect_trace_format(file);
  return std::make_unique<TraceReaderSource>(can::open_trace(std::move(file), format));
}

}  // namespace hil::analyzer
