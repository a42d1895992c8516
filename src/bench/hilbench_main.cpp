// hilbench: runs campaigns of the HIL bench and joins sharded results.
//
//   hilbench run CAMPAIGN.yaml --out DIR [--jobs N] [--shard K/N] [--dbc FILE] [--pace X]
//                [--lcm-url URL] [--sched fifo|rr|other] [--cpus LIST] ...
//   hilbench merge SHARD_DIR... --out DIR
//   hilbench check CAMPAIGN.yaml
//   hilbench certify --firmware CMD --node N --campaign FILE --out DIR
//
// Exit status: 0 every scenario passed, 2 a scenario failed, 3 none failed but one is
// inconclusive (a timing measurement whose uncertainty straddles its limit,
// docs/verdicts.md), 1 bad usage or input.
#include <malloc.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <system_error>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "bench/campaign/campaign.hpp"
#include "bench/campaign/certificate.hpp"
#include "bench/campaign/criteria/table.hpp"
#include "bench/nodes/messages.hpp"
#include "bench/campaign/results.hpp"
#include "bench/campaign/runner.hpp"
#include "bench/campaign/senders.hpp"
#include "can/atomic_file.hpp"
#include "can/folder_lock.hpp"

namespace fs = std::filesystem;
using namespace hil::bench;

namespace {

// Creates --out and holds it for the run: a second run into it fails at once, naming the
// holder; a dangling symbolic link is named as such (not "File exists").
hil::can::FolderLock hold_output_folder(const std::string& out) {
  std::error_code ec;
  if (fs::is_symlink(fs::symlink_status(out, ec)) && !fs::exists(out, ec)) {
    throw std::system_error(std::make_error_code(std::errc::no_such_file_or_directory),
                            "--out " + out + " is a symbolic link to " + fs::read_symlink(out, ec).string() +
                                ", which does not exist");
  }
  fs::create_directories(out);
  hil::can::FolderLock lock(out);
  remove_stale_temporaries(out);  // a killed run's: the folder is ours now
  return lock;
}

// Real nodes sharing an interface must be told apart by the catalogue's senders
// (bench/campaign/senders.hpp): refused like any other error of the campaign file.
void check_senders(const Campaign& campaign, const Catalogue& catalogue) {
  std::vector<std::string> errors = check_real_nodes(campaign, catalogue);
  if (!errors.empty()) throw CampaignError(std::move(errors));
}

// The catalogue is read before the campaign, whose names are resolved against it.
Catalogue load_bench_catalogue(const std::string& dbc) { return Catalogue(dbc.empty() ? default_dbc_path() : dbc); }

// Once the campaign is read (and, for certify, its node under test put in): the real nodes
// are told apart by the catalogue's senders (check_senders), and the catalogue must hold
// what the nodes send. A bad --dbc is bad input (exit 1), never a scenario that fails.
void check_bench_catalogue(const Campaign& campaign, const Catalogue& catalogue, const std::string& dbc) {
  const std::string path = dbc.empty() ? default_dbc_path() : dbc;
  check_senders(campaign, catalogue);
  if (catalogue.db().messages.empty()) throw std::invalid_argument(path + ": error: the catalogue holds no messages");
  std::string missing;
  for (const std::string& name : agv_names::required_messages())
    if (catalogue.db().find(name) == nullptr) missing += (missing.empty() ? "" : ", ") + name;
  if (!missing.empty()) {
    throw std::invalid_argument(path + ": error: the catalogue lacks messages the bench's nodes send: " + missing);
  }
}

int exit_status(hil::Verdict v) {
  switch (v) {
    case hil::Verdict::pass: return 0;
    case hil::Verdict::fail: return 2;
    case hil::Verdict::inconclusive: return 3;
  }
  return 2;
}

// SIGINT/SIGTERM during a run: scenarios already running finish, the rest are reported as
// not run, and every report is written whole. A lock-free atomic is safe in a handler.
std::atomic<bool> g_interrupted{false};
static_assert(std::atomic<bool>::is_always_lock_free);
extern "C" void on_interrupt(int) { g_interrupted.store(true); }

void install_interrupt_handler() {
  struct sigaction action {};
  action.sa_handler = on_interrupt;
  if (::sigemptyset(&action.sa_mask) != 0 || ::sigaction(SIGINT, &action, nullptr) != 0 ||
      ::sigaction(SIGTERM, &action, nullptr) != 0) {
    throw std::system_error(errno, std::generic_category(), "sigaction");
  }
}

// The real-time scheduling options of `run` and `certify` (io/rt_scheduling.hpp).
// Default policy: fifo for certify (a certificate is why U must be small); other for run,
// whose real-time runs share the host with what watches them (captures, loggers, lcm-spy),
// which a bench behind real time at SCHED_FIFO would keep from the CPU.
// Default pacer wait: hybrid for certify (its lateness enters U; the spin costs about a
// tenth of a core at 1 kHz), sleep for run.
struct RtOptions {
  std::string policy;
  int priority = 10;
  bool no_mlockall = false;
  std::string cpus, firmware_cpus;
  std::string pacer_wait;

  RtOptions(std::string default_policy, std::string default_wait)
      : policy(std::move(default_policy)), pacer_wait(std::move(default_wait)) {}
  void add_to(CLI::App& command) {
    command.add_option("--sched", policy,
                       "Real-time runs: the bench's scheduling policy, fifo, rr or other; a firmware process gets it "
                       "one priority higher (where the kernel refuses, the run goes on without and says why)")
        ->capture_default_str()
        ->check(CLI::IsMember({"fifo", "rr", "other"}));
    command.add_option("--sched-priority", priority, "Priority of --sched fifo or rr")
        ->capture_default_str()
        ->check(CLI::Range(1, 99));
    command.add_flag("--no-mlockall", no_mlockall, "Real-time runs: do not lock the bench's memory (mlockall)");
    command.add_option("--cpus", cpus, "Real-time runs: the CPUs the bench runs on, e.g. 1 or 0,2-3 (default: all)");
    command.add_option("--firmware-cpus", firmware_cpus,
                       "Real-time runs: the CPUs a firmware process runs on (default: the bench's)");
    command.add_option("--pacer-wait", pacer_wait,
                       "Real-time runs: how the bench waits for an event's time: sleep (clock_nanosleep to it), or "
                       "hybrid (sleep to a margin before it, adapted to the measured wake-up lateness, then spin on "
                       "CLOCK_MONOTONIC: on time within microseconds, at the CPU cost of the spins)")
        ->capture_default_str()
        ->check(CLI::IsMember({"sleep", "hybrid"}));
  }
  RtRequest request() const {
    RtRequest r;
    r.policy = parse_rt_policy(policy);
    r.priority = priority;
    r.lock_memory = !no_mlockall;
    if (!cpus.empty()) r.cpus = parse_cpu_list(cpus);
    if (!firmware_cpus.empty()) r.firmware_cpus = parse_cpu_list(firmware_cpus);
    return r;
  }
};

/// Asks the kernel for the real-time scheduling of a paced run (before any scenario thread
/// starts, so they inherit it) and says on stderr what it got and what it refused.
void apply_rt(RunOptions& opt, const RtOptions& rt, bool quiet) {
  opt.rt_request = rt.request();
  opt.pacer.wait = parse_pacer_wait(rt.pacer_wait);
  const std::string got = apply_rt_scheduling(opt);
  // The hybrid wait spins: under SCHED_OTHER the spin spends the bench's share of the CPU
  // and is preempted in it (benchmarks/run pacing: later than the plain sleep), so without
  // the real-time policy it was asked with, the pacer sleeps.
  const bool policy_refused = std::any_of(opt.rt_outcome.refused.begin(), opt.rt_outcome.refused.end(),
                                          [](const std::string& r) { return r.starts_with("SCHED_"); });
  const bool no_policy = opt.rt_request.policy == RtPolicy::other || policy_refused;
  if (opt.pacer.wait == PacerWait::hybrid && no_policy) {
    opt.pacer.wait = PacerWait::sleep;
    if (!quiet) fmt::print(stderr, "hilbench: pacer wait hybrid needs a real-time policy; sleeping instead\n");
  }
  if (quiet) return;
  fmt::print(stderr, "hilbench: real-time scheduling: asked for {}; got {}; pacer wait {}\n", opt.rt_outcome.requested,
             got, pacer_wait_name(opt.pacer.wait));
  for (const auto& r : opt.rt_outcome.refused) fmt::print(stderr, "hilbench: refused: {}\n", r);
}

bool plays_outside(const Campaign& c) {
  for (const Scenario& s : c.scenarios)
    for (std::size_t i = 0; i < s.nodes.size(); ++i)
      if (s.played_outside(i)) return true;
  return false;
}

int cmd_run(const std::string& campaign_path, const std::string& out, int jobs, const std::string& shard,
            const std::string& dbc, const std::string& lcm_url, double pace, double max_lateness_ms,
            const RtOptions& rt, bool quiet) {
  const Catalogue catalogue = load_bench_catalogue(dbc);
  const Campaign campaign = load_campaign(campaign_path, &catalogue);
  check_bench_catalogue(campaign, catalogue, dbc);
  // Before the output folder is made: a bad campaign leaves nothing.
  if (auto errors = check_plot_signals(campaign, catalogue.db()); !errors.empty()) throw CampaignError(std::move(errors));
  RunOptions opt;
  opt.out_dir = out;
  opt.version = PROJECT_VERSION_TEXT;
  opt.jobs = jobs > 0 ? jobs : static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));
  if (!shard.empty()) std::tie(opt.shard_index, opt.shard_count) = parse_shard(shard);
  opt.lcm_url = lcm_url;
  // Published telemetry is for watching: real time unless --pace says otherwise.
  opt.pace = pace >= 0 ? pace : lcm_url.empty() ? 0.0 : 1.0;
  opt.max_lateness_ms = max_lateness_ms;
  opt.stop = &g_interrupted;
  install_interrupt_handler();
  const hil::can::FolderLock out_lock = hold_output_folder(out);  // one run per --out
  RunFiles files;  // the whole of --out, put in place in one step (after the lock: destroyed before it)
  opt.files = &files;
  if (!quiet) {
    fmt::print(stderr, "hilbench: campaign {} ({} scenarios{}), {} job(s), output in {}{}\n", campaign.name,
               campaign.scenarios.size(), shard.empty() ? "" : ", shard " + shard, opt.jobs, out,
               opt.pace > 0 ? fmt::format(", {} x real time", format_number(opt.pace)) : std::string());
  }
  if (opt.pace > 0 || plays_outside(campaign)) apply_rt(opt, rt, quiet);
  const CampaignResult result = run_campaign(campaign, catalogue, opt, [&](const ScenarioResult& r, int done, int total) {
    if (quiet) return;
    fmt::print(stderr, "[{}/{}] {:<22} {}  {:.1f} s simulated in {:.2f} s{}\n", done, total, r.name,
               hil::verdict_label(r.verdict), r.sim_s, r.wall_s, r.error.empty() ? "" : "  error: " + r.error);
  });
  write_campaign_outputs(result, out, {}, &files);
  std::cout << summary_table(result);
  if (g_interrupted.load()) {
    const auto not_run = std::count_if(result.scenarios.begin(), result.scenarios.end(),
                                       [](const ScenarioResult& r) { return r.not_run; });
    fmt::print(stderr, "hilbench: interrupted: {} of {} scenarios finished, {} reported as not run\n",
               result.scenarios.size() - static_cast<std::size_t>(not_run), result.scenarios.size(), not_run);
    return 130;
  }
  return exit_status(result.verdict());
}

int cmd_merge(const std::vector<std::string>& dirs, const std::string& out, bool allow_partial) {
  std::vector<CampaignResult> shards;
  for (const auto& d : dirs) {
    const fs::path p = fs::path(d) / "summary.json";
    std::ifstream in(p);
    if (!in) throw std::runtime_error(fmt::format("{}: cannot open", p.string()));
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(in);
    } catch (const nlohmann::json::parse_error& e) {
      throw std::runtime_error(fmt::format("{}: {}", p.string(), e.what()));
    }
    shards.push_back(campaign_from_json(j, p.string()));
  }
  const CampaignResult merged = merge_results(shards, allow_partial);
  const hil::can::FolderLock out_lock = hold_output_folder(out);  // one run per --out
  write_merged_outputs(dirs, shards, merged, out);
  std::cout << summary_table(merged);
  if (!merged.shard.empty()) std::cerr << "hilbench merge: " << merged.shard << "\n";
  return exit_status(merged.verdict());
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  if (::gmtime_r(&t, &tm) == nullptr) throw std::system_error(errno, std::generic_category(), "gmtime_r");
  return fmt::format("{:04}-{:02}-{:02}T{:02}:{:02}:{:02}Z", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday, tm.tm_hour,
                     tm.tm_min, tm.tm_sec);
}

/// One certify attempt: when it started, its verdict and every criterion's.
nlohmann::json attempt_json(int attempt, const std::string& started, const CampaignResult& r) {
  nlohmann::json scenarios = nlohmann::json::array();
  for (const auto& s : r.scenarios) {
    nlohmann::json crit = nlohmann::json::array();
    for (const auto& c : s.criteria) crit.push_back(criterion_json(c));
    scenarios.push_back({{"name", s.name}, {"verdict", hil::verdict_name(s.verdict)}, {"error", s.error}, {"criteria", crit}});
  }
  return {{"attempt", attempt}, {"started_utc", started}, {"verdict", hil::verdict_name(r.verdict())}, {"scenarios", scenarios}};
}

std::string inconclusive_names(const CampaignResult& r) {
  std::string names;
  for (const auto& s : r.scenarios)
    for (const auto& c : s.criteria)
      if (c.verdict == hil::Verdict::inconclusive) names += fmt::format("{}{} {}", names.empty() ? "" : ", ", s.name, c.name);
  return names;
}

/// The executable a command names: a path, or searched in PATH like posix_spawnp.
std::string resolve_executable(const std::string& command) {
  if (command.find('/') != std::string::npos) {
    if (!fs::is_regular_file(command)) throw std::runtime_error(fmt::format("--firmware {}: no such file", command));
    return fs::canonical(command).string();
  }
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "");
  for (std::string d; std::getline(dirs, d, ':');) {
    const fs::path p = fs::path(d.empty() ? "." : d) / command;
    if (fs::is_regular_file(p)) return fs::canonical(p).string();
  }
  throw std::runtime_error(fmt::format("--firmware {}: not found in PATH", command));
}

int cmd_certify(const std::string& firmware, int node, const std::string& campaign_path, const std::string& out,
                const std::string& dbc, bool restart, double max_lateness_ms, int attempts, const RtOptions& rt,
                bool quiet) {
  const std::string exe = resolve_executable(firmware);
  const Catalogue catalogue = load_bench_catalogue(dbc);
  Campaign campaign = load_campaign(campaign_path, &catalogue);
  // Node `node` of every scenario is the firmware under test. The campaign's process
  // template (nodes.external as a map, on any node) is used with {firmware} replaced;
  // without one the command is FIRMWARE --node {node} --bus {bus} --io {io}.
  for (auto& sc : campaign.scenarios) {
    ExternalProcess proc{{"{firmware}", "--node", "{node}", "--bus", "{bus}", "--io", "{io}"}, restart};
    for (int n = 1; n <= kNodeCount; ++n) {
      const auto i = static_cast<std::size_t>(n - 1);
      if (sc.processes[i]) {
        proc = *sc.processes[i];
        proc.restart = proc.restart || restart;
        sc.processes[i].reset();
        sc.nodes[i] = NodeMode::emulated;
      }
    }
    for (auto& a : proc.argv) {
      for (auto at = a.find("{firmware}"); at != std::string::npos; at = a.find("{firmware}", at + exe.size())) {
        a.replace(at, 10, exe);
      }
    }
    sc.nodes[static_cast<std::size_t>(node - 1)] = NodeMode::external;
    sc.processes[static_cast<std::size_t>(node - 1)] = proc;
    sc.interfaces[static_cast<std::size_t>(node - 1)].reset();  // the build under test plays it
  }
  check_bench_catalogue(campaign, catalogue, dbc);
  if (auto errors = check_plot_signals(campaign, catalogue.db()); !errors.empty()) throw CampaignError(std::move(errors));
  RunOptions opt;
  opt.out_dir = out;
  opt.version = PROJECT_VERSION_TEXT;
  opt.jobs = 1;  // real time: one scenario at a time
  opt.realtime = true;
  opt.max_lateness_ms = max_lateness_ms;
  opt.stop = &g_interrupted;
  install_interrupt_handler();  // the firmware processes are stopped on the way out
  const hil::can::FolderLock out_lock = hold_output_folder(out);  // one run per --out
  RunFiles files;  // each attempt's folders staged; the last one's put in place with the certificate
  if (!quiet) {
    fmt::print(stderr, "hilbench certify: {} as node {} (sha256 {}), campaign {} ({} scenarios, real time)\n", exe,
               node, sha256_file(exe), campaign.name, campaign.scenarios.size());
  }
  apply_rt(opt, rt, quiet);
  // An attempt whose verdict is inconclusive (the host's delays straddle a limit, or the
  // bench fell behind real time) says nothing certain about the firmware's timing: it is
  // run again, up to `attempts` times in all; every attempt is kept in the certificate.
  CampaignResult result;
  int attempt = 0;
  nlohmann::json attempt_log = nlohmann::json::array();
  do {
    ++attempt;
    const std::string started = utc_now();
    files.set().discard();  // an earlier attempt's scenario folders: not this one's
    opt.files = &files;
    result = run_campaign(campaign, catalogue, opt, [&](const ScenarioResult& r, int done, int total) {
      if (quiet) return;
      fmt::print(stderr, "[{}/{}] {:<22} {}  {:.1f} s in {:.2f} s, event lateness mean {:.3f} ms max {:.3f} ms{}\n",
                 done, total, r.name, hil::verdict_label(r.verdict), r.sim_s, r.wall_s, r.lateness_mean_ms,
                 r.lateness_max_ms, r.error.empty() ? "" : "  error: " + r.error);
    });
    if (g_interrupted.load()) {
      // An interrupted certification certifies nothing: no certificate is written.
      fmt::print(stderr, "hilbench certify: interrupted; no certificate written\n");
      return 130;
    }
    attempt_log.push_back(attempt_json(attempt, started, result));
    if (result.verdict() == hil::Verdict::inconclusive && attempt < attempts) {
      fmt::print(stderr, "hilbench certify: attempt {} of {} is inconclusive ({}); running again\n", attempt,
                 attempts, inconclusive_names(result));
    }
  } while (result.verdict() == hil::Verdict::inconclusive && attempt < attempts);
  if (result.verdict() == hil::Verdict::inconclusive) {
    fmt::print(stderr, "hilbench certify: still inconclusive after {} attempts ({})\n", attempt,
               inconclusive_names(result));
  }
  {
    Certification c;
    c.firmware_path = exe;
    c.firmware_sha256 = sha256_file(exe);
    c.node = node;
    const auto& nodes = catalogue.db().nodes;
    c.node_name = static_cast<std::size_t>(node) <= nodes.size() ? nodes[static_cast<std::size_t>(node - 1)].name : "";
    c.dbc_path = dbc.empty() ? default_dbc_path() : dbc;
    c.dbc_sha256 = sha256_file(c.dbc_path);
    for (const auto& a : attempt_log) {
      Certification::Attempt at;
      at.number = a.at("attempt").get<int>();
      at.started_utc = a.at("started_utc").get<std::string>();
      at.verdict = hil::verdict_from_name(a.at("verdict").get<std::string>()).value_or(hil::Verdict::fail);
      for (const auto& s : a.at("scenarios"))
        at.scenarios.emplace_back(s.at("name").get<std::string>(),
                                  hil::verdict_from_name(s.at("verdict").get<std::string>()).value_or(hil::Verdict::fail));
      c.attempts.push_back(std::move(at));
    }
    result.certification = std::move(c);
  }
  nlohmann::json cert = certificate_json({firmware, exe, node, campaign_path, PROJECT_VERSION_TEXT,
                                          dbc.empty() ? default_dbc_path() : dbc},
                                         result);
  cert["attempts"] = attempt_log;
  cert["attempt_count"] = attempt;
  // The certificate is one member of the report set: never beside another run's junit.xml.
  write_campaign_outputs(result, out, {{"certificate.json", cert.dump(2) + "\n"}}, &files);
  for (const auto& s : result.scenarios) {
    for (const auto& c : s.criteria) {
      fmt::print("{} {:<28} {:<12}  measured {}  {}\n", s.name, c.name, hil::verdict_label(c.verdict),
                 format_measure(c), c.evidence);
    }
    if (!s.error.empty()) fmt::print("{} ERROR {}\n", s.name, s.error);
  }
  fmt::print("certificate: {} ({}, {} attempt{})\n", (fs::path(out) / "certificate.json").string(),
             hil::verdict_label(result.verdict()), attempt, attempt == 1 ? "" : "s");
  return exit_status(result.verdict());
}

}  // namespace

int main(int argc, char** argv) {
  // Scenario after scenario allocates and frees the same large buffers (the bench trace's
  // 1 MiB pieces, the candump text, the frames, the reports' texts). glibc would map each
  // anew and give freed memory back at once, so every scenario faulted its pages in again
  // (a paper campaign: 22,000 page faults; with the memory kept in the heap for reuse,
  // 4,700). Only a speed setting: should glibc refuse it, the run goes on as before.
  constexpr int kHeapKeepBytes = 64 << 20;
  if (mallopt(M_MMAP_THRESHOLD, kHeapKeepBytes) != 1 || mallopt(M_TRIM_THRESHOLD, kHeapKeepBytes) != 1) {
    std::fprintf(stderr, "hilbench: note: glibc refused the heap settings (mallopt); memory is mapped as by default\n");
  }
  CLI::App app{"hilbench: HIL test bench for the Mecanum AGV's CAN nodes"};
  app.require_subcommand(1);
  std::string campaign, out, shard, dbc, lcm_url;
  int jobs = 0;
  bool quiet = false;
  auto* run = app.add_subcommand("run", "Run a campaign's scenarios and write their reports into --out");
  run->add_option("campaign", campaign, "Campaign file (YAML)")->required()->check(CLI::ExistingFile);
  run->add_option("--out", out, "Output directory")->required();
  run->add_option("-j,--jobs", jobs, "Scenarios run side by side (default: all cores)")->check(CLI::NonNegativeNumber);
  run->add_option("--shard", shard, "Run slice K of N (1-based), e.g. 2/4, for job arrays");
  run->add_option("--dbc", dbc, "Message catalogue (default: fixtures/agv.dbc of the source tree)");
  run->add_option("--lcm-url", lcm_url,
                  "Also publish telemetry on this LCM provider, e.g. udpm://239.255.76.67:7667?ttl=0 (implies --pace 1 "
                  "unless --pace is given)");
  double pace = -1;
  run->add_option("--pace", pace,
                  "Run simulated time at X times real time (1 = as it happens, to watch; 0 = as fast as the machine "
                  "goes, the default without --lcm-url); scenarios with external nodes run at 1 only")
      ->check(CLI::NonNegativeNumber);
  RtOptions run_rt("other", "sleep");
  run_rt.add_to(*run);
  double run_max_lateness_ms = 0;
  run->add_option("--max-lateness-ms", run_max_lateness_ms,
                  "Scenarios in real time (with external nodes) get the verdict realtime_kept: no event later "
                  "than this against CLOCK_MONOTONIC (default: not judged)")
      ->check(CLI::NonNegativeNumber);
  run->add_flag("-q,--quiet", quiet, "No progress lines");
  std::vector<std::string> shard_dirs;
  std::string merge_out;
  auto* merge = app.add_subcommand("merge", "Join the outputs of --shard runs into one report");
  merge->add_option("dirs", shard_dirs, "Output directories of the shards")->required()->check(CLI::ExistingDirectory);
  merge->add_option("--out", merge_out, "Output directory of the joined report")->required();
  bool allow_partial = false;
  merge->add_flag("--allow-partial", allow_partial,
                  "Merge even when scenarios are missing; they are reported as not run");
  std::string check_path, check_dbc;
  auto* check = app.add_subcommand("check", "Check a campaign file (its names against the DBC) and list its scenarios "
                                            "with the criteria each is judged by; runs nothing");
  check->add_option("campaign", check_path, "Campaign file (YAML)")->required()->check(CLI::ExistingFile);
  check->add_option("--dbc", check_dbc, "Message catalogue: the names the campaign uses, and the senders that tell "
                                        "real nodes on one interface apart (default: fixtures/agv.dbc of the source tree)");
  std::string firmware, cert_campaign, cert_out, cert_dbc;
  int cert_node = 0;
  bool restart = false;
  auto* certify = app.add_subcommand("certify", "Certify a wheel-node firmware build: run a campaign in real time "
                                                "with the build as node N, write DIR/certificate.json and junit.xml");
  certify->add_option("--firmware", firmware, "The firmware executable (path, or a name found in PATH)")->required();
  certify->add_option("--node", cert_node, "The wheel node it plays (1-4)")->required()->check(CLI::Range(1, 4));
  certify->add_option("--campaign", cert_campaign, "Certification campaign (YAML)")->required()->check(CLI::ExistingFile);
  certify->add_option("--out", cert_out, "Output directory")->required();
  certify->add_option("--dbc", cert_dbc, "Message catalogue (default: fixtures/agv.dbc of the source tree)");
  double max_lateness_ms = 20.0;
  int attempts = 3;
  certify->add_option("--max-lateness-ms", max_lateness_ms,
                      "Latest an event may run against the wall clock for a valid run (verdict realtime_kept)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  certify->add_option("--attempts", attempts, "Runs at most, while the verdict is inconclusive (the host's delays straddle a limit)")
      ->capture_default_str()
      ->check(CLI::Range(1, 10));
  certify->add_flag("--restart", restart, "Restart the firmware when it ends (default: the node is failed)");
  RtOptions cert_rt("fifo", "hybrid");
  cert_rt.add_to(*certify);
  certify->add_flag("-q,--quiet", quiet, "No progress lines");
  app.footer(
      "Examples:\n"
      "  hilbench run fixtures/campaigns/paper.yaml --out out/paper\n"
      "  hilbench run paper.yaml --out out/s1 --shard 1/2 && hilbench run paper.yaml --out out/s2 --shard 2/2\n"
      "  hilbench merge out/s1 out/s2 --out out/paper\n"
      "  hilbench run paper.yaml --out out/watch --pace 1 --lcm-url 'udpm://239.255.76.67:7667?ttl=0' -j 2\n"
      "  hilbench certify --firmware build/fixtures/firmware/wheel_node --node 2 \\\n"
      "      --campaign fixtures/campaigns/certify-wheel.yaml --out out/cert\n"
      "Exit status: 0 all scenarios pass, 2 some fail, 3 none fails but some are inconclusive (a timing\n"
      "measurement's uncertainty straddles its limit: measured - U <= limit < measured + U; docs/verdicts.md),\n"
      "1 bad usage or input.");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 1;
  }
  try {
    if (*run) return cmd_run(campaign, out, jobs, shard, dbc, lcm_url, pace, run_max_lateness_ms, run_rt, quiet);
    if (*merge) return cmd_merge(shard_dirs, merge_out, allow_partial);
    if (*certify) {
      return cmd_certify(firmware, cert_node, cert_campaign, cert_out, cert_dbc, restart, max_lateness_ms, attempts,
                         cert_rt, quiet);
    }
    if (*check) {
      const Catalogue catalogue = load_bench_catalogue(check_dbc);
      const Campaign c = load_campaign(check_path, &catalogue);
      // What a run refuses too, in the run's order: real nodes sharing an interface the
      // catalogue cannot tell apart, then signals to plot that the catalogue lacks.
      check_bench_catalogue(c, catalogue, check_dbc);
      if (auto errors = check_plot_signals(c, catalogue.db()); !errors.empty()) throw CampaignError(std::move(errors));
      for (const auto& s : c.scenarios) {
        fmt::print("{:<24} {:>3} faults  {:>6.1f} s  seed {}\n", s.name, s.faults.size(),
                   static_cast<double>(s.duration_ns) * 1e-9, s.seed);
        fmt::print("    criteria: {}\n", hil::bench::criteria::describe(s));
      }
      return 0;
    }
  } catch (const CampaignError& e) {
    std::cerr << e.what() << "\n";
    return 1;
  } catch (const hil::can::AtomicFileSetError& e) {
    // The run's set (OUT's files and every scenario folder) could not be put in place.
    const std::string dir = *run ? out : *merge ? merge_out : cert_out;
    std::cerr << "hilbench: error: " << e.what() << "\nhilbench: no report written; " << e.holds_text("run", dir) << "\n";
    return 1;
  } catch (const OutputError& e) {
    // A scenario's files could not be written: nothing of the run was put in place.
    const std::string dir = *run ? out : *merge ? merge_out : cert_out;
    std::cerr << "hilbench: error: " << e.what() << "\n";
    if (!e.folder_holds().empty()) {
      std::cerr << "hilbench: no report written; " << e.folder_holds() << "\n";
    } else {
      std::error_code ec;
      const bool previous = fs::is_regular_file(fs::path(dir) / "summary.json", ec);
      std::cerr << "hilbench: no report written; " << dir << (previous ? " holds the previous run" : " holds no run") << "\n";
    }
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "hilbench: " << e.what() << "\n";
    return 1;
  }
  return 1;
}
