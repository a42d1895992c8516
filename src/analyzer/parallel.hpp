#pragma once
// Parallel analysis of one candump log file (cananalyze -j N): the file is cut into
// chunks at line boundaries (a few per thread, ParallelOptions), each chunk is read into
// its own BusSet by whichever of the N threads is free, and the sets are merged in file
// order (BusSet::merge, MetricsEngine::merge) into
// exactly the figures of one pass. Where a merge cannot be exact (records of a chunk
// earlier than the chunk before, a node not error-active at a cut, queue-time records,
// a bus whose window grid a later chunk cannot know), or a chunk fails to parse, the
// result is refused and the caller reads the file in one pass, which also reports any
// parse error with its true line number. Other formats are read in one pass.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "analyzer/buses.hpp"

namespace hil::analyzer {

struct ParallelResult {
  std::unique_ptr<BusSet> set;  // null: read the file in one pass
  std::uint64_t frames = 0;     // records read
  int chunks = 0;               // chunks the file was cut into
  std::string why_not;          // why the result was refused (set null)
};

/// How a file is cut. The file is cut into up to chunks_per_job x jobs chunks of
/// min_chunk_bytes on average (at least `jobs` chunks); with more chunks than threads the
/// first is the largest and each next one smaller by the same step (chunk k of n holds
/// (n - k) / (n (n + 1) / 2) of the file), else they are equal; each thread takes the next chunk when it is done with one, so a thread that gets
/// less of its core (a machine shared with other work) reads fewer chunks instead of
/// holding the merge up, and the last chunks, which decide when the threads end, are small.
/// Chunks are merged in file order as soon as they and the chunks before them are read.
struct ParallelOptions {
  int chunks_per_job = 4;
  std::uint64_t min_chunk_bytes = std::uint64_t{1} << 22;  // 4 MiB, ~100 000 lines
};

/// Reads candump log `path` with `jobs` threads. `make` makes an empty set configured as
/// for one pass (bitrates, buses, cycle times).
ParallelResult analyse_candump_parallel(const std::string& path, int jobs,
                                        const std::function<std::unique_ptr<BusSet>()>& make,
                                        const ParallelOptions& options = {});

}  // namespace hil::analyzer
