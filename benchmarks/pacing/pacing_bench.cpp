// benchmarks/pacing: how late the real-time pacer (bench/io/realtime.hpp) runs events at
// 1 kHz, the rate of the bench's plant steps and encoder frames in a real-time run. The
// idle handler waits in poll(2) as the bridge's does.
//
// Lateness is what each event sees: CLOCK_MONOTONIC read first thing in the event,
// less the reading at which the pacer had it due (RealtimePacer::due_at, the run's start
// plus the event's scheduler time; never the time a sleep woke or was asked for). The
// pacer's own figure (its observer) is checked against it: never larger.
//
// Each mode runs N times for S/N seconds; per run the p50, p99, p99.9 and max lateness,
// the events over 500 us, the CPU the process used (its own CPU clock over the wall
// time: the share of a core the pacer costs), the share of that the hybrid wait's spins
// took, the thread's involuntary context switches (preemptions: getrusage), its wait on
// a run queue, woken but not running (/proc/thread-self/schedstat: a CPU held by a
// thread of equal or higher priority) and the time the hypervisor took the machine's
// CPUs away (steal, /proc/stat). Printed as the
// median of the runs with their min and max.
//
// Default: the plain sleep and the hybrid wait, first under SCHED_OTHER (timer slack
// 1 ns, as the bench sets it), then under SCHED_FIFO with mlockall and the stack
// prefaulted where the kernel grants it (else the refusal). The last line is
// "pacing: P99 us": the median p99 of certify's default, SCHED_FIFO with the hybrid wait
// (of SCHED_OTHER's hybrid wait when FIFO was refused).
//
// The peer: rt-tests' cyclictest, the field's measure of wake-up latency, runs between
// the runs of the figure's mode for as long, at the same rate, policy and priority, with
// locked memory when ours has it, and without writing /dev/cpu_dma_latency (--laptop),
// which would change the machine for it alone. Its lateness is the same quantity as the
// plain sleep's (a clock_nanosleep to an absolute time, then a clock read); its p50, p99
// and max come from its histogram (1 us buckets) by the same rank rule as ours, and its
// max is the host's own floor: no pacer on this machine can be sure to beat it.
//
// --ab KNOB measures one of the pacer's settings against its alternative, runs of the
// two interleaved (A, B, A, B, ...) so that a change of the machine's load falls on both:
// margin (mean + 4 deviations | 99th percentile), serve (the idle handler while spinning |
// nothing while spinning), mlock (munlockall | mlockall), priority (10 | --priority),
// pin (every CPU | --cpu), slack (50 us | 1 ns, under SCHED_OTHER, where it applies).
#include <fcntl.h>
#include <poll.h>
#include <spawn.h>
#include <sys/wait.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <map>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "bench/io/realtime.hpp"
#include "bench/io/rt_scheduling.hpp"
#include "bench/io/schedstat.hpp"
#include "common/bench_stats.hpp"

extern char** environ;

namespace {

using hil::bench::MarginRule;
using hil::bench::PacerWait;
using hil::bench::TimeNs;

constexpr TimeNs kPeriodNs = 1'000'000;

struct RunFigures {
  double p50_us = 0, p99_us = 0, p999_us = 0, max_us = 0;
  double over_500us = 0;  // events later than 500 us
  double cpu_pct = 0;     // process CPU time over wall time, % of one core
  double spin_pct = 0;    // wall time the hybrid wait spent spinning, % (preempted spins included)
  double margin_us = 0;   // the hybrid wait's margin at the end
  double preempted = 0;   // the thread's involuntary context switches
  double steal_ms = 0;    // CPU time the hypervisor took from this machine (all CPUs)
  double queued_ms = 0;   // the thread's wait on a run queue, woken but not running (schedstat)
  std::uint64_t observer_above = 0;  // events the pacer saw later than they did (must be 0)
  std::string scheduling;            // what the kernel gave the thread (schedstat.hpp)
};

/// How one run is set up: the wait, the margin's rule and whether the idle handler is
/// served while spinning; the policy, priority, CPU, timer slack and memory lock are
/// applied to the thread before the run.
struct Setup {
  std::string name;
  bool fifo = false;
  int priority = 10;
  PacerWait wait = PacerWait::sleep;
  MarginRule margin = MarginRule::quantile;
  bool serve = false;
  int cpu = -1;  // -1: every CPU
  unsigned long slack_ns = 1;
  bool lock = true;
  bool peer = false;  // rt-tests' cyclictest, not the pacer: no spin, no run-queue wait measured
};

void check(bool ok, const std::string& what) {
  if (!ok) throw std::system_error(errno, std::generic_category(), what);
}

void apply(const Setup& s) {
  sched_param p{};
  p.sched_priority = s.fifo ? s.priority : 0;
  check(::sched_setscheduler(0, s.fifo ? SCHED_FIFO : SCHED_OTHER, &p) == 0,
        fmt::format("sched_setscheduler({} priority {})", s.fifo ? "SCHED_FIFO" : "SCHED_OTHER", p.sched_priority));
  cpu_set_t set;
  CPU_ZERO(&set);
  const long n = ::sysconf(_SC_NPROCESSORS_ONLN);
  for (int c = 0; c < n; ++c) {
    if (s.cpu < 0 || c == s.cpu) CPU_SET(c, &set);
  }
  check(::sched_setaffinity(0, sizeof set, &set) == 0, fmt::format("sched_setaffinity(CPU {})", s.cpu));
  check(::prctl(PR_SET_TIMERSLACK, s.slack_ns, 0UL, 0UL, 0UL) == 0, "prctl(PR_SET_TIMERSLACK)");
  if (s.lock) {
    check(::mlockall(MCL_CURRENT | MCL_FUTURE) == 0, "mlockall");
  } else {
    check(::munlockall() == 0, "munlockall");
  }
}

/// Steal time of all CPUs so far, ms (/proc/stat's 8th field of "cpu", in USER_HZ).
double steal_ms() {
  std::ifstream in("/proc/stat");
  std::string cpu;
  unsigned long long v[8] = {};
  if (!(in >> cpu) || cpu != "cpu") return 0;
  for (auto& x : v) in >> x;
  return static_cast<double>(v[7]) * 1000.0 / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

double involuntary_switches() {
  rusage u{};
  check(::getrusage(RUSAGE_THREAD, &u) == 0, "getrusage(RUSAGE_THREAD)");
  return static_cast<double>(u.ru_nivcsw);
}

double percentile_us(std::vector<TimeNs>& v, double q) {
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return static_cast<double>(v[k]) / 1e3;
}

RunFigures one_run(double seconds, const Setup& setup) {
  apply(setup);
  hil::bench::Scheduler sched;
  hil::bench::PacerOptions options;
  options.wait = setup.wait;
  options.margin_rule = setup.margin;
  options.serve_while_spinning = setup.serve;
  hil::bench::RealtimePacer pacer(sched, 1.0, options);
  const auto events = static_cast<std::size_t>(seconds * 1000.0);
  std::vector<TimeNs> late, observed;
  late.reserve(events + 1);
  observed.reserve(events + 1);
  pacer.observe([&](TimeNs l) { observed.push_back(l); });
  hil::bench::PacerClock& clock = hil::bench::system_pacer_clock();
  std::function<void(TimeNs)> tick = [&](TimeNs at) {
    late.push_back(std::max<TimeNs>(0, clock.monotonic_ns() - pacer.due_at(at)));
    sched.schedule_at(at + kPeriodNs, [&, next = at + kPeriodNs] { tick(next); });
  };
  sched.schedule_at(kPeriodNs, [&] { tick(kPeriodNs); });
  const auto idle = [](int timeout_ms) {
    if (::poll(nullptr, 0, timeout_ms) < 0 && errno != EINTR) throw std::system_error(errno, std::generic_category(), "poll");
  };
  const double cpu0 = hil::bench::process_cpu_s(), wall0 = hil::bench::wall_s();
  const double steal0 = steal_ms(), switches0 = involuntary_switches();
  const TimeNs queued0 = hil::bench::system_pacer_clock().run_delay_ns();
  const std::string scheduling = hil::bench::scheduling_of(0);
  pacer.start();
  pacer.run_until(static_cast<TimeNs>(events) * kPeriodNs, idle);
  const double wall = hil::bench::wall_s() - wall0;
  RunFigures f;
  f.scheduling = scheduling;
  f.cpu_pct = 100.0 * (hil::bench::process_cpu_s() - cpu0) / wall;
  f.steal_ms = steal_ms() - steal0;
  f.queued_ms = static_cast<double>(hil::bench::system_pacer_clock().run_delay_ns() - queued0) / 1e6;
  f.preempted = involuntary_switches() - switches0;
  f.spin_pct = 100.0 * static_cast<double>(pacer.stats().spin_ns) / 1e9 / wall;
  f.margin_us = static_cast<double>(pacer.stats().margin_ns) / 1e3;
  for (std::size_t i = 0; i < late.size() && i < observed.size(); ++i) f.observer_above += observed[i] > late[i];
  f.over_500us = static_cast<double>(std::count_if(late.begin(), late.end(), [](TimeNs l) { return l > 500'000; }));
  f.max_us = static_cast<double>(*std::max_element(late.begin(), late.end())) / 1e3;
  f.p999_us = percentile_us(late, 0.999);
  f.p99_us = percentile_us(late, 0.99);
  f.p50_us = percentile_us(late, 0.50);
  return f;
}

/// Where cyclictest is, or empty (PATH, then /usr/bin).
std::string cyclictest_path() {
  for (const char* c : {"/usr/bin/cyclictest", "/usr/local/bin/cyclictest"}) {
    if (::access(c, X_OK) == 0) return c;
  }
  return {};
}

/// The lateness at rank q of a histogram of whole microseconds (bucket -> count), with
/// `above` samples beyond its last bucket (returned as that bucket's edge).
double histogram_percentile_us(const std::map<long, std::uint64_t>& buckets, std::uint64_t above, long edge_us,
                               double q) {
  std::uint64_t n = above;
  for (const auto& [us, count] : buckets) n += count;
  if (n == 0) return 0;
  const auto k = static_cast<std::uint64_t>(q * static_cast<double>(n - 1));  // 0-based, as percentile_us
  std::uint64_t seen = 0;
  for (const auto& [us, count] : buckets) {
    seen += count;
    if (seen > k) return static_cast<double>(us);
  }
  return static_cast<double>(edge_us);
}

/// One cyclictest run of `seconds` at 1 kHz (SCHED_FIFO at `priority` when fifo, memory
/// locked when lock); its figures, CPU from the child's rusage.
RunFigures peer_run(const std::string& tool, double seconds, bool fifo, int priority, bool lock) {
  constexpr long kEdgeUs = 100'000;  // histogram up to 100 ms; cyclictest counts the rest as overflows
  char json_path[] = "/tmp/pacing-cyclictest-XXXXXX";
  const int fd = ::mkstemp(json_path);
  check(fd >= 0, "mkstemp(/tmp/pacing-cyclictest-XXXXXX)");
  ::close(fd);
  std::vector<std::string> args = {tool, "--quiet", "--laptop", "--interval=1000", "--distance=0",
                                   fmt::format("--loops={}", static_cast<long>(seconds * 1000.0)),
                                   fmt::format("--histogram={}", kEdgeUs), "--histfile=/dev/null",
                                   fmt::format("--json={}", json_path)};
  if (fifo) args.push_back(fmt::format("--priority={}", priority));
  if (lock) args.emplace_back("--mlockall");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  check(::posix_spawn_file_actions_init(&actions) == 0, "posix_spawn_file_actions_init");
  // Its banner (/dev/cpu_dma_latency, the summary) would interleave with ours.
  ::posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  ::posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  const double wall0 = hil::bench::wall_s(), steal0 = steal_ms();
  pid_t pid = 0;
  const int spawned = ::posix_spawn(&pid, tool.c_str(), &actions, nullptr, argv.data(), environ);
  ::posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) {
    ::unlink(json_path);
    throw std::system_error(spawned, std::generic_category(), "posix_spawn " + tool);
  }
  int status = 0;
  rusage u{};
  while (::wait4(pid, &status, 0, &u) < 0) check(errno == EINTR, "wait4(cyclictest)");
  RunFigures f;
  const double wall = hil::bench::wall_s() - wall0;
  f.steal_ms = steal_ms() - steal0;
  f.cpu_pct = 100.0 * (static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
                       static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) / 1e6) / wall;
  f.preempted = static_cast<double>(u.ru_nivcsw);
  f.scheduling = fifo ? fmt::format("SCHED_FIFO {}", priority) : "SCHED_OTHER";
  nlohmann::json j;
  {
    std::ifstream in(json_path);
    if (in) j = nlohmann::json::parse(in, nullptr, false);
  }
  ::unlink(json_path);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || j.is_discarded() || !j.contains("thread")) {
    throw std::runtime_error(fmt::format("{} exited with status {} and no readable --json", tool, status));
  }
  const nlohmann::json& t = j["thread"]["0"];
  std::map<long, std::uint64_t> buckets;
  std::uint64_t counted = 0;
  for (const auto& [us, count] : t["histogram"].items()) {
    buckets[std::stol(us)] = count.get<std::uint64_t>();
    counted += count.get<std::uint64_t>();
  }
  const auto cycles = t["cycles"].get<std::uint64_t>();
  const std::uint64_t above = cycles > counted ? cycles - counted : 0;
  f.p50_us = histogram_percentile_us(buckets, above, kEdgeUs, 0.50);
  f.p99_us = histogram_percentile_us(buckets, above, kEdgeUs, 0.99);
  f.p999_us = histogram_percentile_us(buckets, above, kEdgeUs, 0.999);
  f.max_us = t["max"].get<double>();
  for (const auto& [us, count] : buckets) f.over_500us += us > 500 ? static_cast<double>(count) : 0.0;
  f.over_500us += static_cast<double>(above);
  return f;
}

struct Summary {
  hil::bench::Stats p50, p99, p999, max, over, cpu, spin, preempted, steal, queued;
  std::string scheduling;  // the last run's
  std::string name;        // the mode's
};

void print_run(const Setup& s, int i, const RunFigures& f) {
  if (s.peer) {
    fmt::print("  {} run {}: p50 {:.1f} us, p99 {:.1f} us, p99.9 {:.1f} us, max {:.1f} us, {:.0f} over 500 us; CPU {:.1f} %; "
               "{:.0f} preemptions, steal {:.0f} ms\n",
               s.name, i, f.p50_us, f.p99_us, f.p999_us, f.max_us, f.over_500us, f.cpu_pct, f.preempted, f.steal_ms);
    std::fflush(stdout);
    return;
  }
  fmt::print("  {} run {}: p50 {:.1f} us, p99 {:.1f} us, p99.9 {:.1f} us, max {:.1f} us, {:.0f} over 500 us; CPU {:.1f} % "
             "(spin {:.1f} %){}; {:.0f} preemptions, {:.1f} ms on a run queue, steal {:.0f} ms{}\n",
             s.name, i, f.p50_us, f.p99_us, f.p999_us, f.max_us, f.over_500us, f.cpu_pct, f.spin_pct,
             s.wait == PacerWait::hybrid ? fmt::format(", margin at the end {:.0f} us", f.margin_us) : "", f.preempted,
             f.queued_ms, f.steal_ms,
             f.observer_above ? fmt::format("; the pacer's own figure above the event's {} times", f.observer_above) : "");
  std::fflush(stdout);
}

Summary summarize(const std::vector<RunFigures>& runs) {
  std::vector<double> v[10];
  for (const RunFigures& f : runs) {
    const double x[10] = {f.p50_us, f.p99_us,    f.p999_us,  f.max_us,   f.over_500us,
                          f.cpu_pct, f.spin_pct, f.preempted, f.steal_ms, f.queued_ms};
    for (int k = 0; k < 10; ++k) v[k].push_back(x[k]);
  }
  using hil::bench::stats_of;
  return {stats_of(v[0]), stats_of(v[1]), stats_of(v[2]), stats_of(v[3]), stats_of(v[4]), stats_of(v[5]),
          stats_of(v[6]), stats_of(v[7]), stats_of(v[8]), stats_of(v[9]), runs.empty() ? std::string() : runs.back().scheduling, {}};
}

std::string range(const hil::bench::Stats& s, const char* unit, int digits = 1) {
  return fmt::format("{:.{}f}{} [{:.{}f}..{:.{}f}]", s.median, digits, unit, s.min, digits, s.max, digits);
}

void print_summary(const Setup& s, const Summary& m, double seconds_per_run) {
  if (s.peer) {
    fmt::print("{}: lateness p50 {}, p99 {}, p99.9 {}, max {}; over 500 us {}; CPU {} of a core; preemptions {}, steal {} "
               "(median [min..max] of {} runs of {:.0f} s at 1 kHz; {})\n",
               s.name, range(m.p50, " us"), range(m.p99, " us"), range(m.p999, " us"), range(m.max, " us"),
               range(m.over, "", 0), range(m.cpu, " %"), range(m.preempted, "", 0), range(m.steal, " ms", 0),
               m.p99.runs, seconds_per_run, m.scheduling);
    std::fflush(stdout);
    return;
  }
  fmt::print("{}: lateness p50 {}, p99 {}, p99.9 {}, max {}; over 500 us {}; CPU {} of a core, spinning {} of the "
             "time; preemptions {}, run-queue wait {}, steal {} (median [min..max] of {} runs of {:.0f} s at 1 kHz; {})\n",
             s.name, range(m.p50, " us"), range(m.p99, " us"), range(m.p999, " us"), range(m.max, " us"),
             range(m.over, "", 0), range(m.cpu, " %"), range(m.spin, " %"), range(m.preempted, "", 0),
             range(m.queued, " ms"), range(m.steal, " ms", 0), m.p99.runs, seconds_per_run, m.scheduling);
  std::fflush(stdout);
}

/// The peer's runs, made between the runs of one of our modes.
struct Peer {
  std::string tool;  // empty: not measured
  Setup setup;       // its name and policy, for the printed lines
  std::vector<RunFigures> runs;
};

Summary mode(const Setup& s, int runs, double seconds, Peer* peer = nullptr) {
  std::vector<RunFigures> figures;
  for (int i = 0; i < runs; ++i) {
    figures.push_back(one_run(seconds / runs, s));
    print_run(s, i + 1, figures.back());
    if (peer != nullptr && !peer->tool.empty()) {
      Setup plain = peer->setup;
      plain.fifo = false;
      apply(plain);  // this process only waits for the peer meanwhile
      peer->runs.push_back(peer_run(peer->tool, seconds / runs, peer->setup.fifo, peer->setup.priority, peer->setup.lock));
      print_run(peer->setup, i + 1, peer->runs.back());
    }
  }
  Summary m = summarize(figures);
  m.name = s.name;
  print_summary(s, m, seconds / runs);
  if (peer != nullptr && !peer->runs.empty()) print_summary(peer->setup, summarize(peer->runs), seconds / runs);
  return m;
}

/// The ratio lines of ours against the peer (lower lateness is better: ours / peer).
void print_peer_ratio(const Summary& ours, const Peer& peer) {
  if (peer.tool.empty()) {
    fmt::print("peer: not measured ({})\n", peer.setup.name);
    return;
  }
  const Summary p = summarize(peer.runs);
  const auto ratio = [](double a, double b) { return b > 0 ? fmt::format("{:.2f}", a / b) : std::string("-"); };
  fmt::print("{} against {} on the same machine, runs interleaved: p99 {:.1f} us against {:.1f} us (ratio {}); max {:.1f} "
             "against {:.1f} us (ratio {}); over 500 us {:.0f} against {:.0f} per run (medians)\n",
             ours.name, peer.setup.name, ours.p99.median, p.p99.median, ratio(ours.p99.median, p.p99.median), ours.max.median,
             p.max.median, ratio(ours.max.median, p.max.median), ours.over.median, p.over.median);
}

std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

/// `--ab`: the two setups of a knob, A the alternative, B what the pacer does by default.
bool ab_setups(const std::string& knob, int priority, int cpu, Setup& a, Setup& b) {
  Setup base;
  base.fifo = true;
  base.wait = PacerWait::hybrid;
  a = b = base;
  if (knob == "margin") {
    a.margin = MarginRule::mean_deviation;
    a.name = "margin mean+4dev";
    b.name = "margin p99";
  } else if (knob == "serve") {
    a.serve = true;
    a.name = "spin serving input";
    b.name = "spin without serving";
  } else if (knob == "mlock") {
    a.lock = false;
    a.name = "memory not locked";
    b.name = "memory locked";
  } else if (knob == "priority") {
    a.name = "priority 10";
    b.priority = priority;
    b.name = fmt::format("priority {}", priority);
  } else if (knob == "pin") {
    a.name = "every CPU";
    b.cpu = cpu;
    b.name = fmt::format("pinned to CPU {}", cpu);
  } else if (knob == "slack") {
    a.fifo = b.fifo = false;  // a real-time thread's sleeps have no slack whatever it is set to
    a.wait = b.wait = PacerWait::sleep;
    a.slack_ns = 50'000;
    a.name = "SCHED_OTHER sleep, slack 50 us";
    b.name = "SCHED_OTHER sleep, slack 1 ns";
  } else {
    return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"pacing: the real-time pacer's lateness at 1 kHz, without and with SCHED_FIFO"};
  double seconds = 60;
  int runs = 5;
  int priority = 10;
  int cpu = -1;
  std::string ab;
  bool no_peer = false;
  app.add_flag("--no-peer", no_peer, "Do not run cyclictest (rt-tests) beside the figure's mode");
  app.add_option("--seconds", seconds, "Seconds per mode, split over the runs")->capture_default_str()->check(CLI::Range(1.0, 3600.0));
  app.add_option("--runs", runs, "Runs per mode (the figure is their median)")->capture_default_str()->check(CLI::Range(hil::bench::kMinRuns, 100));
  app.add_option("--priority", priority, "SCHED_FIFO priority of the pacer")->capture_default_str()->check(CLI::Range(1, 99));
  app.add_option("--cpu", cpu, "The CPU the pacer thread is pinned to (default: none; --ab pin: the last CPU)");
  app.add_option("--ab", ab, "Measure one setting against its alternative, runs interleaved: margin, serve, mlock, "
                             "priority, pin or slack")
      ->check(CLI::IsMember({"margin", "serve", "mlock", "priority", "pin", "slack"}));
  CLI11_PARSE(app, argc, argv);
  using namespace hil::bench;
  const long cpus = ::sysconf(_SC_NPROCESSORS_ONLN);
  if (cpu >= cpus) {
    fmt::print(stderr, "pacing: --cpu {}: this machine has CPUs 0 to {}\n", cpu, cpus - 1);
    return 2;
  }
  fmt::print("pacing: {} s per mode at 1 kHz on a machine that may be shared (figures vary with its load); load "
             "average {}\n",
             seconds, load_average());
  // What the bench asks for in a certify run: the policy, locked memory with the stack
  // prefaulted, the timer slack. Refusals are printed; SCHED_OTHER is measured anyway.
  RtRequest fifo;
  fifo.policy = RtPolicy::fifo;
  fifo.priority = priority;
  fifo.lock_memory = true;
  const RtOutcome got = apply_realtime(fifo);
  bool fifo_ok = true, lock_ok = got.memory_locked;
  for (const auto& r : got.refused) {
    fmt::print("  refused: {}\n", r);
    if (r.rfind("SCHED_FIFO", 0) == 0) fifo_ok = false;
  }
  if (got.memory_locked) fmt::print("  mlockall granted; {} KiB of stack prefaulted\n", got.stack_prefaulted_bytes / 1024);

  if (!ab.empty()) {
    Setup a, b;
    ab_setups(ab, priority, cpu >= 0 ? cpu : static_cast<int>(cpus - 1), a, b);
    if ((a.fifo && !fifo_ok) || ((!a.lock || !b.lock) && !lock_ok)) {
      fmt::print("pacing --ab {}: not measured (refused, above)\n", ab);
      return 1;
    }
    a.lock = a.lock && lock_ok;
    b.lock = b.lock && lock_ok;
    if (cpu >= 0 && ab != "pin") a.cpu = b.cpu = cpu;
    std::vector<RunFigures> fa, fb;
    for (int i = 0; i < runs; ++i) {
      fa.push_back(one_run(seconds / runs, a));
      print_run(a, i + 1, fa.back());
      fb.push_back(one_run(seconds / runs, b));
      print_run(b, i + 1, fb.back());
    }
    const Summary ma = summarize(fa), mb = summarize(fb);
    print_summary(a, ma, seconds / runs);
    print_summary(b, mb, seconds / runs);
    fmt::print("load average at the end {}\n", load_average());
    fmt::print("pacing --ab {}: p99 {:.1f} us ({}) against {:.1f} us ({}); max {:.1f} against {:.1f} us; CPU {:.1f} "
               "against {:.1f} % of a core\n",
               ab, mb.p99.median, b.name, ma.p99.median, a.name, mb.max.median, ma.max.median, mb.cpu.median,
               ma.cpu.median);
    return 0;
  }

  Peer peer;
  peer.tool = no_peer ? std::string() : cyclictest_path();
  peer.setup.name = no_peer ? "--no-peer" : peer.tool.empty() ? "cyclictest not installed: Debian's rt-tests" : "cyclictest";
  peer.setup.lock = lock_ok;
  peer.setup.fifo = fifo_ok;
  peer.setup.priority = priority;
  peer.setup.peer = true;
  Setup other;
  other.lock = lock_ok;
  other.cpu = cpu;
  other.name = "SCHED_OTHER sleep";
  mode(other, runs, seconds);
  other.name = "SCHED_OTHER hybrid";
  other.wait = PacerWait::hybrid;
  const Summary m_other = mode(other, runs, seconds, fifo_ok ? nullptr : &peer);
  if (!fifo_ok) {
    fmt::print("SCHED_FIFO: not measured (refused, above); the figure is SCHED_OTHER's with the hybrid wait\n");
    print_peer_ratio(m_other, peer);
    fmt::print("load average at the end {}\n", load_average());
    fmt::print("pacing cost: {:.1f} % of a core\n", m_other.cpu.median);
    fmt::print("pacing: {:.1f} us\n", m_other.p99.median);
    return 0;
  }
  Setup rt = other;
  rt.fifo = true;
  rt.priority = priority;
  rt.wait = PacerWait::sleep;
  rt.name = "SCHED_FIFO sleep";
  // The peer beside both: the sleep is its mechanism (what the pacer adds to the kernel's
  // wake-up), the hybrid wait is the figure.
  Peer beside_sleep = peer;
  const Summary m_sleep = mode(rt, runs, seconds, &beside_sleep);
  print_peer_ratio(m_sleep, beside_sleep);
  rt.wait = PacerWait::hybrid;
  rt.name = "SCHED_FIFO hybrid";
  const Summary m = mode(rt, runs, seconds, &peer);
  print_peer_ratio(m, peer);
  fmt::print("load average at the end {}\n", load_average());
  fmt::print("the figure: p99 of SCHED_FIFO with the hybrid wait (certify's default); it costs {} of a core\n",
             range(m.cpu, " %"));
  fmt::print("pacing: {:.1f} us\n", m.p99.median);
  return 0;
}
