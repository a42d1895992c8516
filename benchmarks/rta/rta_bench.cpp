// The rta benchmark: `cananalyze rta` on a seeded DBC of many messages at a bus utilisation
// above 100 % (the case where the analysis must find the unschedulable tail quickly).
//
//   rta_bench generate --out FILE.dbc [--messages N] [--utilisation U] [--seed S]
//   rta_bench time --cananalyze PATH --dbc FILE [--repeat R]
//
// generate: N standard identifiers drawn without repetition from 0..0x7FF, 1..8 data
// bytes, 8 senders, cycle times log-uniform over 10 ms .. 10 s, then scaled so that the
// worst-case utilisation at 125 kbit/s is U; cycle times are written as FLOAT with 0.1 ms
// resolution (GenMsgCycleTime FLOAT); jitter 0 and deadlines equal to the cycle times.
// time: runs `cananalyze rta --dbc FILE` R times (its output discarded), prints each run's
// wall and CPU time (user + system of the child, wait4), the median, min and max of both,
// and last "rta: MEDIAN s", the median CPU time (on a shared host the wall time measures
// the neighbours as much as the analysis).
#include <sys/resource.h>
#include <sys/wait.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "common/bench_stats.hpp"

#include "can/frame_length.hpp"

namespace {

int generate(const std::string& out, int messages, double utilisation, std::uint64_t seed) {
  if (messages < 1 || messages > 2048) throw std::invalid_argument("--messages must be 1..2048");
  std::mt19937_64 rng(seed);
  std::vector<std::uint32_t> ids(2048);
  std::iota(ids.begin(), ids.end(), 0U);
  std::shuffle(ids.begin(), ids.end(), rng);
  ids.resize(static_cast<std::size_t>(messages));
  std::sort(ids.begin(), ids.end());
  std::uniform_int_distribution<int> dlc(1, 8), node(1, 8);
  std::uniform_real_distribution<double> log_period(std::log(10.0), std::log(10'000.0));
  struct M { std::uint32_t id; int dlc; int node; double period_ms; };
  std::vector<M> set;
  double u = 0;
  for (std::uint32_t id : ids) {
    M m{id, dlc(rng), node(rng), std::exp(log_period(rng))};
    u += hil::can::frame_bits_worst_case(false, m.dlc) / 125'000.0 / (m.period_ms / 1e3);
    set.push_back(m);
  }
  const double scale = u / utilisation;  // periods x scale gives the utilisation asked for
  std::ofstream f(out);
  if (!f) throw std::system_error(errno, std::generic_category(), "cannot write " + out);
  f << "VERSION \"\"\n\nNS_ :\n\nBS_:\n\nBU_: N1 N2 N3 N4 N5 N6 N7 N8\n\n";
  for (const M& m : set) f << fmt::format("BO_ {} M{:03X}: {} N{}\n\n", m.id, m.id, m.dlc, m.node);
  f << "BA_DEF_ BO_ \"GenMsgCycleTime\" FLOAT 0 1000000;\nBA_DEF_DEF_ \"GenMsgCycleTime\" 0;\n";
  for (const M& m : set)
    f << fmt::format("BA_ \"GenMsgCycleTime\" BO_ {} {:.1f};\n", m.id, std::max(0.1, std::round(m.period_ms * scale * 10) / 10));
  f.close();
  if (!f) throw std::system_error(errno, std::generic_category(), "write failed: " + out);
  return 0;
}

struct Times {
  double wall_s = 0, cpu_s = 0;
};

Times run_once(const std::string& cananalyze, const std::string& dbc) {
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  if (pid < 0) throw std::system_error(errno, std::generic_category(), "fork");
  if (pid == 0) {
    const int devnull = ::open("/dev/null", O_WRONLY);
    if (devnull < 0 || ::dup2(devnull, STDOUT_FILENO) < 0) ::_exit(126);
    ::execl(cananalyze.c_str(), cananalyze.c_str(), "rta", "--dbc", dbc.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int status = 0;
  rusage usage{};
  if (::wait4(pid, &status, 0, &usage) < 0) throw std::system_error(errno, std::generic_category(), "wait4");
  Times t;
  t.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  t.cpu_s = static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
            static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec) / 1e6;
  // 0: schedulable, 2: not schedulable (expected above 100 %); anything else is a failure.
  if (!WIFEXITED(status) || (WEXITSTATUS(status) != 0 && WEXITSTATUS(status) != 2))
    throw std::runtime_error(fmt::format("{} rta --dbc {} failed (status {})", cananalyze, dbc, status));
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"rta benchmark"};
  app.require_subcommand(1);
  std::string out, dbc, cananalyze;
  int messages = 2000, repeat = 5;
  double utilisation = 1.18;
  std::uint64_t seed = 1;
  auto* gen = app.add_subcommand("generate", "write a seeded DBC");
  gen->add_option("--out", out)->required();
  gen->add_option("--messages", messages)->capture_default_str();
  gen->add_option("--utilisation", utilisation)->capture_default_str();
  gen->add_option("--seed", seed)->capture_default_str();
  auto* time = app.add_subcommand("time", "time cananalyze rta");
  time->add_option("--cananalyze", cananalyze)->required();
  time->add_option("--dbc", dbc)->required();
  time->add_option("--repeat", repeat)->capture_default_str()->check(CLI::Range(hil::bench::kMinRuns, 100));
  CLI11_PARSE(app, argc, argv);
  try {
    if (gen->parsed()) return generate(out, messages, utilisation, seed);
    std::vector<double> wall, cpu;
    for (int i = 0; i < repeat; ++i) {
      const Times t = run_once(cananalyze, dbc);
      wall.push_back(t.wall_s);
      cpu.push_back(t.cpu_s);
      std::printf("run %d: %.3f s wall, %.3f s CPU\n", i + 1, t.wall_s, t.cpu_s);
    }
    const hil::bench::Stats c = hil::bench::stats_of(cpu);
    std::printf("wall, s: %s\n", hil::bench::describe(hil::bench::stats_of(wall)).c_str());
    std::printf("CPU, s:  %s\n", hil::bench::describe(c).c_str());
    // The figure is CPU time: on a shared host the wall time measures the neighbours.
    std::printf("rta: %.3f s\n", c.median);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rta_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
