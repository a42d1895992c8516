#include "analyzer/parallel.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <exception>
#include <map>
#include <mutex>
#include <system_error>
#include <thread>
#include <vector>

#include "analyzer/inputs.hpp"
#include "can/candump.hpp"
#include "can/trace_reader.hpp"

namespace hil::analyzer {
namespace {

// The offset just past the first '\n' at or after `from` (the start of the next line), or
// `size` when there is none.
std::uint64_t next_line_start(const std::string& path, int fd, std::uint64_t from, std::uint64_t size) {
  char block[1 << 16];
  std::uint64_t at = from;
  while (at < size) {
    const ssize_t n = ::pread(fd, block, sizeof block, static_cast<off_t>(at));
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::system_error(errno, std::generic_category(), "cannot read '" + path + "'");
    }
    if (n == 0) break;
    for (ssize_t i = 0; i < n; ++i)
      if (block[i] == '\n') return at + static_cast<std::uint64_t>(i) + 1;
    at += static_cast<std::uint64_t>(n);
  }
  return size;
}

// Feeds records of [begin, end) of the log into `set`; at most `limit` records (0: all).
std::uint64_t read_range(const std::string& path, std::uint64_t begin, std::uint64_t end, BusSet& set,
                         std::uint64_t limit = 0) {
  can::CandumpReadOptions options;
  options.begin_offset = begin;
  options.end_offset = end;
  can::CandumpReader reader(path, options);
  Record r;
  std::uint64_t n = 0;
  BusSet::Route route;
  while ((limit == 0 || n < limit) && reader.next(r.frame)) {
    set.add(route, reader.interface_index(), reader.interface_name(), r);
    ++n;
  }
  return n;
}

}  // namespace

ParallelResult analyse_candump_parallel(const std::string& path, int jobs,
                                        const std::function<std::unique_ptr<BusSet>()>& make,
                                        const ParallelOptions& options) {
  ParallelResult result;
  if (jobs < 2) {
    result.why_not = "one job";
    return result;
  }
  struct stat st {};
  if (path == "-" || ::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) {
    result.why_not = "not a regular file";
    return result;
  }
  if (is_bench_trace(path) || can::detect_trace_format(path) != can::TraceFormat::candump) {
    result.why_not = "not a candump log";
    return result;
  }
  const auto size = static_cast<std::uint64_t>(st.st_size);
  // More chunks than threads (ParallelOptions): with one chunk per thread the slowest
  // thread decides. Not too small: every chunk costs an engine and a merge.
  const std::uint64_t wanted = static_cast<std::uint64_t>(jobs) * static_cast<std::uint64_t>(std::max(1, options.chunks_per_job));
  const std::uint64_t pieces = std::max<std::uint64_t>(
      static_cast<std::uint64_t>(jobs), std::min<std::uint64_t>(wanted, size / std::max<std::uint64_t>(1, options.min_chunk_bytes)));
  std::vector<std::uint64_t> cuts{0};
  {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw std::system_error(errno, std::generic_category(), "cannot open '" + path + "'");
    try {
      // With more chunks than threads, chunk k (from 0) holds (pieces - k) / (pieces
      // (pieces + 1) / 2) of the file: the large chunks first, the small ones last, so that
      // a thread that runs out of chunks waits at most for a small one (with 8 chunks, 1/36
      // of the file instead of 1/8). One chunk per thread: equal chunks.
      const bool equal = pieces == static_cast<std::uint64_t>(jobs);
      const std::uint64_t total = equal ? pieces : pieces * (pieces + 1) / 2;
      std::uint64_t weight = 0;
      for (std::uint64_t k = 1; k < pieces; ++k) {
        weight += equal ? 1 : pieces - (k - 1);
        const auto target = static_cast<std::uint64_t>(static_cast<UInt128>(size) * weight / total);
        const std::uint64_t at = next_line_start(path, fd, target, size);
        if (at > cuts.back() && at < size) cuts.push_back(at);
      }
    } catch (...) {
      ::close(fd);
      throw;
    }
    ::close(fd);  // read-only: nothing to lose if close fails
  }
  cuts.push_back(size);
  const std::size_t chunks = cuts.size() - 1;
  result.chunks = static_cast<int>(chunks);
  if (chunks < 2) {
    result.why_not = "too small to cut";
    return result;
  }

  // The window grids of the buses the first chunk begins with: later chunks share them.
  std::map<std::string, std::vector<TimeNs>> origins;
  {
    std::unique_ptr<BusSet> probe = make();
    read_range(path, 0, cuts[1], *probe, 4096);
    origins = probe->window_origins();
  }

  std::vector<std::unique_ptr<BusSet>> sets(chunks);
  std::vector<std::uint64_t> counts(chunks, 0);
  std::vector<std::exception_ptr> errors(chunks);
  for (std::size_t k = 0; k < chunks; ++k) {
    sets[k] = make();
    if (k > 0) sets[k]->begin_continuation(origins);
  }
  // Chunks are merged into the first in file order as soon as they and every chunk before
  // them are read, by whichever thread finds them so (the other threads read on), so that
  // what is left after the threads is the merge of the last chunks only.
  std::unique_ptr<std::atomic<bool>[]> done(new std::atomic<bool>[chunks]);
  for (std::size_t k = 0; k < chunks; ++k) done[k].store(false);
  std::mutex merging;
  std::size_t merged = 1;      // the next chunk to merge into sets[0] (under `merging`)
  bool merge_failed = false;   // a merge was refused: sets[0] is unusable
  bool read_failed = false;
  const auto merge_ready = [&] {
    const std::unique_lock<std::mutex> lock(merging, std::try_to_lock);
    if (!lock.owns_lock()) return;  // the holder merges, or the merge after the threads does
    while (merged < chunks && !merge_failed && !read_failed && done[0].load(std::memory_order_acquire) &&
           done[merged].load(std::memory_order_acquire)) {
      if (errors[0] || errors[merged]) {
        read_failed = true;
        break;
      }
      if (!sets[0]->merge(*sets[merged])) {
        merge_failed = true;
        break;
      }
      sets[merged].reset();
      ++merged;
    }
  };
  const auto work = [&](std::size_t k) {
    try {
      counts[k] = read_range(path, cuts[k], cuts[k + 1], *sets[k]);
    } catch (...) {
      errors[k] = std::current_exception();
    }
    done[k].store(true, std::memory_order_release);
    merge_ready();
  };
  std::atomic<std::size_t> next{0};
  const auto worker = [&] {
    for (std::size_t k = next++; k < chunks; k = next++) work(k);
  };
  std::vector<std::thread> threads;
  const std::size_t helpers = std::min(chunks, static_cast<std::size_t>(jobs)) - 1;
  for (std::size_t t = 0; t < helpers; ++t) threads.emplace_back(worker);
  worker();
  for (std::thread& t : threads) t.join();
  for (std::size_t k = 0; k < chunks; ++k) {
    if (errors[k]) {
      result.why_not = "a chunk could not be read";  // one pass reports it with its line
      return result;
    }
  }
  if (merge_failed) {
    result.why_not = "the chunks do not merge exactly";
    return result;
  }
  for (std::size_t k = merged; k < chunks; ++k) {
    if (!sets[0]->merge(*sets[k])) {
      result.why_not = "the chunks do not merge exactly";
      return result;
    }
    sets[k].reset();
  }
  for (std::uint64_t n : counts) result.frames += n;
  result.set = std::move(sets[0]);
  return result;
}

}  // namespace hil::analyzer
