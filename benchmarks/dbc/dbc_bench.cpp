// dbc benchmark: load_dbc() of one file, repeated; prints each run and the median, min
// and max in ms.   dbc_bench FILE.dbc [--repeat N]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "can/dbc.hpp"
#include "common/bench_stats.hpp"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: dbc_bench FILE.dbc [--repeat N]\n");
    return 1;
  }
  int repeat = 5;
  if (argc == 4 && std::string(argv[2]) == "--repeat") repeat = std::max(hil::bench::kMinRuns, std::atoi(argv[3]));
  std::vector<double> ms;
  std::size_t messages = 0, signals = 0;
  for (int i = 0; i < repeat; ++i) {
    const double t0 = hil::bench::wall_s();
    const hil::can::Database db = hil::can::load_dbc(argv[1]);
    const double t1 = hil::bench::wall_s();
    messages = db.messages.size();
    signals = 0;
    for (const auto& m : db.messages) signals += m.signals.size();
    ms.push_back((t1 - t0) * 1e3);
    std::printf("ours run %d: %.1f ms\n", i + 1, ms.back());
  }
  const hil::bench::Stats s = hil::bench::stats_of(ms);
  std::printf("ours: %zu messages, %zu signals; ms %s\n", messages, signals, hil::bench::describe(s, "%.1f").c_str());
  std::printf("OURS_MEDIAN_MS %.3f\n", s.median);
  return 0;
}
