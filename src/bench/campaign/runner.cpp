#include "bench/campaign/runner.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <thread>

#include <fmt/format.h>

#include "bench/campaign/certificate.hpp"
#include "bench/campaign/detail_store.hpp"
#include "bench/campaign/run/common.hpp"
#include "bench/campaign/run/scenario_run.hpp"
#include "bench/io/schedstat.hpp"
#include "bench/io/telemetry.hpp"
#include "can/atomic_file.hpp"
#include "can/candump.hpp"
#include "can/file_io.hpp"
#include "can/pcapng.hpp"

namespace hil::bench {

namespace fs = std::filesystem;
using run::kInterface;
using run::kPcapngOptions;

std::string RunFiles::give_up(const std::string& out, const std::vector<std::string>& scenarios) {
  set_.discard();
  // Nothing of the run is in place: what is there is of an earlier run, or nothing.
  const auto there = [](const fs::path& p) {
    std::error_code ec;
    const fs::file_status st = fs::symlink_status(p, ec);
    return !ec && fs::exists(st) && !fs::is_directory(st);
  };
  bool previous = false;
  for (const char* name : kCampaignFiles) previous = previous || there(fs::path(out) / name);
  for (const std::string& s : scenarios) {
    for (const char* name : kScenarioFiles) previous = previous || there(fs::path(out) / "scenarios" / s / name);
  }
  return previous ? fmt::format("{} holds the previous run", out)
                  : fmt::format("{} holds no run (there was none before)", out);
}

ScenarioRun run_scenario(const Campaign& campaign, int index, const Catalogue& catalogue, const RunOptions& options) {
  run::Run run(campaign, index, catalogue, options);
  return run.run();
}

std::pair<int, int> parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  int k = 0, n = 0;
  try {
    if (slash == std::string::npos) throw std::invalid_argument("");
    std::size_t a = 0, b = 0;
    k = std::stoi(text.substr(0, slash), &a);
    n = std::stoi(text.substr(slash + 1), &b);
    if (a != slash || b != text.size() - slash - 1) throw std::invalid_argument("");
  } catch (const std::exception&) {
    throw std::invalid_argument(fmt::format("--shard '{}': expected K/N with integers, e.g. 2/4", text));
  }
  if (n < 1 || k < 1 || k > n) {
    throw std::invalid_argument(fmt::format("--shard '{}': expected 1 <= K <= N", text));
  }
  return {k, n};
}

std::string apply_rt_scheduling(RunOptions& options) {
  options.rt_outcome = apply_realtime(options.rt_request);
  return scheduling_of(0);
}

std::string telemetry_channel_suffix(const Campaign& campaign, int index) {
  if (campaign.scenarios.size() <= 1) return {};
  return "/" + campaign.scenarios.at(static_cast<std::size_t>(index)).name;
}

CampaignResult run_campaign(const Campaign& campaign, const Catalogue& catalogue, const RunOptions& options,
                            const ProgressFn& progress) {
  if (options.pace < 0 || !std::isfinite(options.pace)) {
    throw std::invalid_argument(fmt::format("--pace {}: expected a positive number (or 0: not paced)", options.pace));
  }
  if (options.pace > 0 && options.pace != 1.0) {
    // A firmware process or a real node keeps its own (real) time: its scenario cannot
    // run faster or slower than the wall clock.
    for (const Scenario& s : campaign.scenarios) {
      for (std::size_t i = 0; i < s.nodes.size(); ++i) {
        if (s.played_outside(i)) {
          throw std::invalid_argument(fmt::format(
              "--pace {}: scenario '{}' plays node {} outside the bench, which runs in real time: only --pace 1",
              format_number(options.pace), s.name, i + 1));
        }
      }
    }
  }
  const auto wall0 = std::chrono::steady_clock::now();
  if (auto errors = check_plot_signals(campaign, catalogue.db()); !errors.empty()) throw CampaignError(std::move(errors));
  CampaignResult result;
  result.campaign = campaign.name;
  result.source = campaign.path;
  result.scenario_count = static_cast<int>(campaign.scenarios.size());
  if (!campaign.path.empty() && std::filesystem::is_regular_file(campaign.path)) {
    result.campaign_sha256 = sha256_file(campaign.path);
  }
  result.version = options.version;
  for (const Scenario& s : campaign.scenarios) {
    result.scenario_names.push_back(s.name);
    result.seeds.push_back(s.seed);
  }
  if (options.shard_count > 1) result.shard = fmt::format("{}/{}", options.shard_index, options.shard_count);
  std::vector<int> mine;
  for (int i = 0; i < result.scenario_count; ++i) {
    if (i % options.shard_count == options.shard_index - 1) mine.push_back(i);
  }
  std::vector<ScenarioResult> results(mine.size());
  std::atomic<std::size_t> next{0};
  std::mutex mu;
  int done = 0;
  std::atomic<bool> output_failed{false};
  std::exception_ptr output_error;  // the first OutputError: rethrown after the workers end
  std::shared_ptr<DetailStore> details;  // made at the first scenario's end
  auto worker = [&] {
    for (;;) {
      const std::size_t k = next.fetch_add(1);
      if (k >= mine.size()) return;
      ScenarioResult r;
      if (options.stop != nullptr && options.stop->load()) {
        r.index = mine[k];
        r.name = campaign.scenarios[static_cast<std::size_t>(mine[k])].name;
        r.error = "not run: the campaign was interrupted";
        r.not_run = true;
        std::lock_guard lock(mu);
        results[k] = std::move(r);
        continue;
      }
      if (output_failed.load()) {  // the run's files cannot be written: start nothing more
        r.index = mine[k];
        r.name = campaign.scenarios[static_cast<std::size_t>(mine[k])].name;
        r.error = "not run: the campaign's files could not be written";
        r.not_run = true;
        std::lock_guard lock(mu);
        results[k] = std::move(r);
        continue;
      }
      try {
        r = run_scenario(campaign, mine[k], catalogue, options).result;
      } catch (const OutputError&) {
        std::lock_guard lock(mu);
        if (!output_error) output_error = std::current_exception();
        output_failed.store(true);
        continue;
      } catch (const std::exception& e) {
        r.index = mine[k];
        r.name = campaign.scenarios[static_cast<std::size_t>(mine[k])].name;
        r.error = e.what();
        r.verdict = Verdict::fail;
      }
      {
        std::lock_guard lock(mu);
        results[k] = std::move(r);
        ++done;
        if (progress) progress(results[k], done, static_cast<int>(mine.size()));
      }
      // What the campaign keeps of a finished scenario is what the tables of its reports
      // show; its details wait on disk for the reports (DetailStore). Only this thread
      // touches results[k].
      if (options.files != nullptr && !options.out_dir.empty()) {
        try {
          std::shared_ptr<DetailStore> store;
          {
            std::lock_guard lock(mu);
            if (!details) details = DetailStore::open(options.out_dir);  // made by the scenario's set, if not before
            store = details;
          }
          store->keep(results[k]);
        } catch (const std::system_error& e) {
          std::lock_guard lock(mu);
          if (!output_error) output_error = std::make_exception_ptr(OutputError(e.what()));
          output_failed.store(true);
        }
      }
    }
  };
  const int jobs = std::max(1, std::min<int>(options.jobs, static_cast<int>(mine.size())));
  std::vector<std::thread> threads;
  for (int j = 1; j < jobs; ++j) threads.emplace_back(worker);
  worker();
  for (auto& t : threads) t.join();
  if (output_error) {
    if (options.files == nullptr) std::rethrow_exception(output_error);
    // Every scenario staged so far goes too: OUT holds the previous run entirely.
    std::vector<std::string> names;
    for (const int i : mine) names.push_back(result.scenario_names[static_cast<std::size_t>(i)]);
    try {
      std::rethrow_exception(output_error);
    } catch (const OutputError& e) {
      throw OutputError(e.what(), options.files->give_up(options.out_dir, names));
    }
  }
  result.scenarios = std::move(results);
  result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return result;
}

void copy_scenario_files(const std::string& from, const std::string& to, RunFiles* files) {
  can::AtomicFileSet set;
  if (files != nullptr) set.set_syncer(files->syncer());  // synced while the next one is copied
  try {
    set.make_folders(to);
    char buffer[1 << 16];
    for (const char* name : kScenarioFiles) {
      const fs::path source = fs::path(from) / name;
      const std::string dest = (fs::path(to) / name).string();
      std::error_code ec;
      if (!fs::is_regular_file(source, ec)) {
        if (ec && ec != std::errc::no_such_file_or_directory) throw std::system_error(ec, source.string());
        set.leave_out(dest);
        continue;
      }
      can::InputFile in(source.string());
      can::AtomicFile& out = set.add(dest);
      while (const std::size_t n = in.read(buffer, sizeof buffer)) out.write(std::string_view(buffer, n));
    }
  } catch (const std::system_error& e) {
    try {
      set.abandon(e);
    } catch (const can::AtomicFileSetError& a) {
      throw OutputError(a.what(), a.holds_text("scenario set", to));
    }
  }
  try {
    if (files != nullptr) {
      set.prepare();  // closed, its syncs handed over; put in place with the campaign's set
      files->add(set);
    } else {
      set.commit();
    }
  } catch (const can::AtomicFileSetError& e) {
    throw OutputError(e.what(), e.holds_text("scenario set", to));
  }
}

namespace {

// NAME.tmp.PID.N... of one of `names`, PID a process that is gone.
template <std::size_t N>
bool stale_temporary(const std::string& file, const char* const (&names)[N]) {
  for (const char* name : names) {
    const std::string prefix = std::string(name) + ".tmp.";
    if (file.rfind(prefix, 0) != 0) continue;
    std::size_t end = prefix.size();
    while (end < file.size() && file[end] >= '0' && file[end] <= '9') ++end;
    if (end == prefix.size() || end - prefix.size() > 9 || end >= file.size() || file[end] != '.') return false;
    const pid_t pid = static_cast<pid_t>(std::stol(file.substr(prefix.size(), end - prefix.size())));
    return pid > 0 && ::kill(pid, 0) != 0 && errno == ESRCH;
  }
  return false;
}

template <std::size_t N>
std::size_t remove_stale_in(const fs::path& folder, const char* const (&names)[N]) {
  std::size_t removed = 0;
  std::error_code ec;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string file = it->path().filename().string();
    if (!stale_temporary(file, names)) continue;
    if (::unlink(it->path().c_str()) != 0) {
      if (errno == ENOENT) continue;
      throw std::system_error(errno, std::generic_category(), it->path().string() + ": cannot remove a stale temporary");
    }
    ++removed;
  }
  if (ec && ec != std::errc::no_such_file_or_directory) throw std::system_error(ec, folder.string() + ": cannot read");
  return removed;
}

}  // namespace

std::size_t remove_stale_temporaries(const std::string& out) {
  std::size_t removed = remove_stale_in(out, kCampaignFiles);
  const fs::path scenarios = fs::path(out) / "scenarios";
  std::error_code ec;
  for (fs::directory_iterator it(scenarios, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->is_directory() && !it->is_symlink()) removed += remove_stale_in(it->path(), kScenarioFiles);
  }
  if (ec && ec != std::errc::no_such_file_or_directory) throw std::system_error(ec, scenarios.string() + ": cannot read");
  return removed;
}

void write_merged_outputs(const std::vector<std::string>& dirs, const std::vector<CampaignResult>& shards,
                          const CampaignResult& merged, const std::string& out) {
  // Every scenario folder copied is staged and put in place with the merged report set, in
  // one step: a failure leaves OUT as it was.
  RunFiles files;
  try {
    for (std::size_t i = 0; i < dirs.size() && i < shards.size(); ++i) {
      for (const auto& s : shards[i].scenarios) {
        if (!scenario_name_problem(s.name).empty()) throw std::invalid_argument("an unchecked scenario name");
        const fs::path from = fs::path(dirs[i]) / "scenarios" / s.name;
        const fs::path to = fs::path(out) / "scenarios" / s.name;
        if (fs::exists(from) && fs::weakly_canonical(from) != fs::weakly_canonical(to)) {
          copy_scenario_files(from.string(), to.string(), &files);  // one set, as a run writes it
        }
      }
    }
  } catch (const OutputError& e) {
    throw OutputError(e.what(), files.give_up(out, merged.scenario_names));
  }
  write_campaign_outputs(merged, out, {}, &files);
}

std::string joined_interface(int index) { return fmt::format("{}{}", kInterface, index + 1); }

void write_campaign_outputs(const CampaignResult& result, const std::string& out_dir,
                            const std::vector<std::pair<std::string, std::string>>& extra, RunFiles* files) {
  const fs::path out(out_dir);
  {
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec) throw std::system_error(ec, "cannot create the output folder " + out.string());
  }
  // Everything the folder shows of the campaign, replaced as one set (can::AtomicFileSet)
  // with the scenario folders staged in `files`: written and synced under temporary names
  // first; a failure (a full disk, a member that cannot be put in place) leaves the
  // previous run whole and no temporary.
  can::AtomicFileSet own;
  can::AtomicFileSet& set = files != nullptr ? files->set() : own;
  try {
    can::AtomicFile& summary = set.add((out / "summary.json").string());
    can::AtomicFile& junit = set.add((out / "junit.xml").string());
    can::AtomicFile& html = set.add((out / "report.html").string());
    can::AtomicFile& log = set.add((out / "trace.log").string());
    can::AtomicFile& pcap = set.add((out / "trace.pcapng").string());
    can::AtomicFile& lcm_member = set.add((out / "telemetry.lcmlog").string());
    // Each written piece by piece, a scenario at a time; summary.json and report.html side
    // by side, so each scenario's details are read back once for both.
    {
      SummaryJsonWriter summary_writer(result, [&](std::string_view piece) { summary.write(piece); });
      ReportHtmlWriter html_writer(result, [&](std::string_view piece) { html.write(piece); });
      for (const auto& stored : result.scenarios) {
        ScenarioResult storage;
        const ScenarioResult& full = with_details(stored, storage);
        summary_writer.scenario(full);
        html_writer.scenario(full);
      }
      summary_writer.finish();
      html_writer.finish();
    }
    write_junit_xml(result, [&](std::string_view piece) { junit.write(piece); });
    // Done: their syncs run while the joined traces are written (with the run's syncer).
    for (can::AtomicFile* f : {&summary, &html, &junit}) f->finish(set.syncer());
    for (const auto& [name, content] : extra) set.add((out / name).string()).write(content);
    // A file of an earlier run's set this one lacks (certificate.json of a certify run)
    // goes with the commit.
    for (const char* name : kCampaignFiles) {
      const std::string place = (out / name).string();
      if (set.current_path(place) == place) set.leave_out(place);  // no member there
    }
    // The joined traces: scenario k on its own interface agvK (its own bus in Wireshark and
    // cananalyze), k x 1000 s after the start, read from each scenario's staged temporaries
    // (or its folder, where nothing is staged for it: a merge in place). The pcapng writer
    // writes beside the member's temporary and renames onto it whole; the joined LCM log and
    // trace.log are written into their members. Either way the set puts the file in place
    // with the others.
    {
      can::PcapngWriter pw(pcap.temp_path(), kPcapngOptions);
      // The joined files have a line or an event per frame or message of every scenario:
      // written a piece of 64 KiB at a time, still in the cache when written.
      constexpr std::size_t kBufferBytes = std::size_t{1} << 16;
      std::string events;
      events.reserve(2 * kBufferBytes);
      std::string lines;
      lines.reserve(kBufferBytes + can::kMaxCandumpLineChars);
      char line[can::kMaxCandumpLineChars];
      std::int64_t telemetry_end_us = -1;  // log time of the joined log's last message
      std::int64_t telemetry_events = 0;
      for (const auto& s : result.scenarios) pw.declare_interface(joined_interface(s.index));
      for (const auto& s : result.scenarios) {
        if (!scenario_name_problem(s.name).empty()) throw std::invalid_argument("an unchecked scenario name");
        const fs::path sdir = out / "scenarios" / s.name;
        // A scenario that did not run (an error, an interrupted campaign, a shard missing
        // from a merge) wrote no files: what its folder holds is of an earlier run, which
        // is not joined and goes with the commit (the folder holds this run's nothing).
        if (!s.error.empty()) {
          for (const char* name : kScenarioFiles) {
            const std::string place = (sdir / name).string();
            if (set.current_path(place) == place) set.leave_out(place);
          }
          continue;
        }
        const std::string iface = joined_interface(s.index);
        const TimeNs offset = static_cast<TimeNs>(s.index) * kJoinedScenarioOffsetNs;
        const std::string trace = set.current_path((sdir / "trace.log").string());
        const std::string telemetry = set.current_path((sdir / "telemetry.lcmlog").string());
        if (fs::exists(trace)) {
          can::CandumpReader rd(trace);
          can::TimedFrame tf;
          while (rd.next(tf)) {
            tf.time_ns += offset;
            lines.append(line, can::format_candump_line(line, tf, iface));
            if (lines.size() >= kBufferBytes) {
              log.write(lines);
              lines.clear();
            }
            pw.write(tf, iface);
          }
        }
        if (fs::exists(telemetry)) {
          // Back to back: this scenario's log time 0 is the gap after the previous one's end.
          const std::int64_t start_us = telemetry_end_us < 0 ? 0 : telemetry_end_us + kJoinedTelemetryGapNs / 1000;
          const std::string suffix = "/" + s.name;
          lcm_log::Reader in(telemetry);
          lcm_log::Event ev;
          while (in.next(ev)) {
            const std::int64_t timestamp_us = ev.timestamp_us + start_us;
            lcm_log::append_event(events, telemetry_events++, timestamp_us, ev.channel, suffix, ev.data);
            if (events.size() >= kBufferBytes) {
              lcm_member.write(events);
              events.clear();
            }
            telemetry_end_us = std::max(telemetry_end_us, timestamp_us);
          }
        }
      }
      log.write(lines);
      lcm_member.write(events);
      pw.commit(set.syncer());
    }
  } catch (const std::system_error& e) {
    set.abandon(e);  // throws AtomicFileSetError: the previous set stays, no temporary is left
  }
  set.commit();
}

}  // namespace hil::bench

