#pragma once
// Trace files as FrameSources, wrapping the readers of src/can. The format is recognised
// from the file's first bytes: the bench trace ("# hil-bench-trace" header, exact queue
// times), else whatever can::open_trace() recognises (candump log, pcapng, pcap, ASC).

#include <fstream>
#include <memory>
#include <string>

#include "analyzer/source.hpp"
#include "can/bench_trace.hpp"
#include "can/candump.hpp"
#include "can/trace_reader.hpp"
#include "can/socketcan.hpp"

namespace hil::analyzer {

/// A candump log. Records carry no queue times (latency is estimated) and no node.
class CandumpSource final : public FrameSource {
 public:
  explicit CandumpSource(const std::string& path);
  bool next(Record& out) override;
  std::string name() const override { return path_; }
  const std::string& bus() const override { return reader_.interface_name(); }
  std::uint64_t size() const override { return size_; }
  const can::CandumpReader& reader() const { return reader_; }
  can::CandumpReader& reader() { return reader_; }

 private:
  std::string path_;
  can::CandumpReader reader_;
  std::uint64_t size_ = 0;
};

/// Any trace reader of src/can (candump, pcapng, pcap, ASC): no queue times, no node.
/// (Progress figures are frames, the readers do not report bytes.)
class TraceReaderSource final : public FrameSource {
 public:
  explicit TraceReaderSource(std::unique_ptr<can::TraceReader> reader);
  bool next(Record& out) override;
  std::string name() const override { return reader_->path(); }
  const std::string& bus() const override { return reader_->interface_name(); }
  const char* format() const { return reader_->format_name(); }
  std::string why_empty() const override;
  /// The candump reader underneath, null for other formats.
  can::CandumpReader* candump() const { return candump_; }

 private:
  std::unique_ptr<can::TraceReader> reader_;
  can::CandumpReader* candump_ = nullptr;
};

/// The candump reader of a candump log's source (CandumpSource, or TraceReaderSource over
/// a candump log), null for every other source: what a loop over many records reads
/// directly, without a virtual call per record. Its records have no queue time, SOF or node.
can::CandumpReader* candump_reader_of(FrameSource& source);

/// The bench trace of the virtual bus: frames with queue time, SOF and sender (exact
/// latency), the transmitters' error frames and the controllers' state changes, by node.
/// Drops and RX overflows are counted, not analysed.
class BenchTraceSource final : public FrameSource {
 public:
  explicit BenchTraceSource(const std::string& path);
  /// Reads an input already open (its unread bytes first).
  explicit BenchTraceSource(can::InputFile file);
  bool next(Record& out) override;
  std::string name() const override { return path_; }
  bool has_queue_times() const override { return true; }
  std::uint64_t size() const override { return buffer_->file().size(); }
  TimeNs bit_ns() const { return reader_.bit_ns(); }
  std::uint64_t drops() const { return drops_; }
  std::uint64_t overflows() const { return overflows_; }

 private:
  // The input as a std::istream for BenchTraceReader, read through one buffer.
  class Buffer final : public std::streambuf {
   public:
    explicit Buffer(can::InputFile file) : file_(std::move(file)) {}
    const can::InputFile& file() const { return file_; }

   protected:
    int_type underflow() override;

   private:
    can::InputFile file_;
    char data_[1 << 16];
  };
  std::string path_;
  std::unique_ptr<Buffer> buffer_;
  std::istream in_;
  can::BenchTraceReader reader_;
  std::uint64_t drops_ = 0, overflows_ = 0;
};

/// True if the file starts with the bench trace header.
bool is_bench_trace(const std::string& path);
/// True if the next bytes of `file` are the bench trace header (peeked, not consumed).
bool is_bench_trace(can::InputFile& file);

/// A live SocketCAN interface (raw socket, every error class, kernel timestamps), read for
/// `duration_ns` (<= 0: until stop() or `*stop_flag` becomes non-zero). Frames carry the
/// kernel's receive timestamp; latency is estimated. The socket asks for a 4 MiB receive
/// queue and counts the frames the kernel still drops (SO_RXQ_OVFL).
class SocketCanSource final : public FrameSource {
 public:
  SocketCanSource(const std::string& interface, TimeNs duration_ns, const volatile int* stop_flag = nullptr);
  bool next(Record& out) override;
  std::string name() const override { return "socketcan:" + socket_.interface(); }
  const std::string& bus() const override { return socket_.interface(); }
  std::uint64_t own_frames() const { return own_frames_; }
  /// Frames the kernel dropped before this program could read them (the socket's receive
  /// queue was full): the analysis is of the frames received, these are missing.
  std::uint64_t dropped_frames() const { return dropped_frames_; }

 private:
  can::SocketCan socket_;
  TimeNs deadline_ns_ = 0;  // CLOCK_MONOTONIC; 0 = none
  const volatile int* stop_flag_ = nullptr;
  std::uint64_t own_frames_ = 0;
  std::uint64_t dropped_frames_ = 0;
};

/// Opens a trace by its content ("-": standard input); throws can::TraceParseError for an
/// unknown format and std::system_error when the file cannot be read. The input is
/// opened once and read once, as a stream: the format is recognised from its buffered
/// first bytes, so FIFOs and pipes work.
std::unique_ptr<FrameSource> open_trace(const std::string& path);

}  // namespace hil::analyzer
