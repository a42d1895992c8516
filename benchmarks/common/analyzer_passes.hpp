#pragma once
// The timed passes of the analyzer benchmarks (analyzer, analyzer-fd) over a candump log:
// the parser alone (reference) and parse + every metric with the finished figures, each
// run `runs` times, on the calling thread's CPU clock (and the wall clock beside it).

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "analyzer/inputs.hpp"
#include "analyzer/metrics.hpp"
#include "common/bench_stats.hpp"

namespace hil::bench {

struct AnalyzerPasses {
  std::uint64_t frames = 0;                     // records of the log
  std::vector<double> parse_cpu;                // s per pass, parse only
  std::vector<double> all_cpu, all_wall;        // s per pass, parse + metrics
};

/// `setup` sets the engine's cycle times; `checked` sees the figures of the first pass.
inline AnalyzerPasses time_analyzer_passes(const std::string& path, int runs, const analyzer::MetricsConfig& config,
                                           const std::function<void(analyzer::MetricsEngine&)>& setup,
                                           const std::function<void(const analyzer::Metrics&)>& checked) {
  AnalyzerPasses out;
  for (int r = 0; r < runs; ++r) {
    {  // parse only (reference)
      const double a = thread_cpu_s();
      analyzer::CandumpSource source(path);
      analyzer::Record rec;
      std::uint64_t n = 0;
      while (source.next(rec)) ++n;
      out.parse_cpu.push_back(thread_cpu_s() - a);
      out.frames = n;
    }
    {  // parse + every metric, finished figures included
      const double wall = wall_s();
      const double cpu = thread_cpu_s();
      analyzer::MetricsEngine engine(config);
      setup(engine);
      analyzer::CandumpSource source(path);
      engine.add_source(source);
      const analyzer::Metrics m = engine.finish();
      out.all_cpu.push_back(thread_cpu_s() - cpu);
      out.all_wall.push_back(wall_s() - wall);
      if (r == 0) checked(m);
    }
  }
  return out;
}

}  // namespace hil::bench
