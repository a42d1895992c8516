// cananalyze: measures a CAN bus from its traces and certifies it against requirements.
//
//   cananalyze TRACE...|- --out DIR [--dbc FILE] [--bitrate B|NAME=B]... [--data-bitrate B|NAME=B]... [--bus NAME]...
//              [--mode exact|worst-case|no-stuffing] [--requirements FILE]... [--windows-ms 10,100,1000]
//              [--progress]
//   cananalyze rta --dbc FILE [--bitrate B] [--data-bitrate B] [--requirements FILE] [--jitter-us ID=US]...
//                  [--deadline-ms ID=MS]...
//
// Exit codes: 0 every check passed (rta: every message schedulable); 1 bad usage or bad
// input (nothing written); 2 the report was written and a check failed (rta: a message is
// not schedulable). docs/analyzer.md has the details.

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "analyzer/buses.hpp"
#include "analyzer/catalogue.hpp"
#include "analyzer/inputs.hpp"
#include "analyzer/parallel.hpp"
#include "analyzer/metrics.hpp"
#include "analyzer/report.hpp"
#include "analyzer/requirements.hpp"
#include "analyzer/rta.hpp"
#include "can/atomic_file.hpp"
#include "can/dbc.hpp"
#include "can/trace_error.hpp"

namespace {

volatile int g_stop = 0;  // set by SIGINT/SIGTERM: a live capture ends and is reported
extern "C" void on_signal(int) { g_stop = 1; }

using namespace hil;
using namespace hil::analyzer;

struct Options {
  std::vector<std::string> traces;
  std::string interface;
  double duration_s = 0;
  std::string out_dir;
  std::string dbc;
  std::vector<std::string> requirements;
  std::int64_t bitrate = 125'000;            // rta
  std::vector<std::string> bitrates;         // analysis: B or NAME=B, repeatable
  std::vector<std::string> buses;            // --bus: analyse only these
  std::vector<std::string> data_bitrates;    // CAN FD data phase: B or NAME=B; none: the bitrate
  std::int64_t rta_data_bitrate = 0;         // rta: CAN FD data phase; 0: the bitrate
  std::string fd_format = "iso";
  int jobs = 1;                   // -j: threads for one candump log file
  std::string mode = "exact";
  std::vector<double> windows_ms = {10, 100, 1000};
  double late_tolerance = 0.10;
  bool progress = false;
  bool quiet = false;
  bool allow_empty = false;  // an input without frames is analysed, not an error
  std::vector<std::string> jitter_us;
  std::vector<std::string> deadline_ms;
  double default_jitter_us = 0;
};

// "0x101=500" -> (key, value in ns with the given unit).
std::pair<std::uint32_t, TimeNs> parse_override(const std::string& text, double unit_ns, const char* option) {
  const auto eq = text.find('=');
  if (eq == std::string::npos)
    throw std::invalid_argument(fmt::format("{} expects ID=VALUE, e.g. 0x101=500, got '{}'", option, text));
  const std::string id_text = text.substr(0, eq);
  const std::string value_text = text.substr(eq + 1);
  std::size_t used = 0;
  unsigned long id = 0;
  double value = 0;
  try {
    id = std::stoul(id_text, &used, 0);
    if (used != id_text.size()) throw std::invalid_argument("trailing");
    value = std::stod(value_text, &used);
    if (used != value_text.size() || value < 0) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    throw std::invalid_argument(fmt::format("{} expects ID=VALUE with a non-negative value, got '{}'", option, text));
  }
  const bool extended = id > can::kMaxStandardId;
  if (id > can::kMaxExtendedId) throw std::invalid_argument(fmt::format("{}: identifier {} out of range", option, id_text));
  return {message_key(static_cast<std::uint32_t>(id), extended), value * unit_ns};
}

// The requirements file's rta section, then the command line on top.
RtaOverrides overrides_of(const Options& o, const Requirements* req) {
  RtaOverrides r = req ? rta_overrides(*req) : RtaOverrides{};
  r.default_jitter_ns = o.default_jitter_us * 1e3;
  for (const std::string& s : o.jitter_us) r.jitter_ns.insert_or_assign(parse_override(s, 1e3, "--jitter-us").first,
                                                                       parse_override(s, 1e3, "--jitter-us").second);
  for (const std::string& s : o.deadline_ms)
    r.deadline_ns.insert_or_assign(parse_override(s, 1e6, "--deadline-ms").first,
                                   parse_override(s, 1e6, "--deadline-ms").second);
  return r;
}

RtaOptions rta_options(std::int64_t bitrate_bps, std::int64_t data_bitrate_bps, can::FdFormat fd_format,
                       const Requirements* req) {
  RtaOptions ro;
  ro.bitrate_bps = bitrate_bps;
  ro.data_bitrate_bps = data_bitrate_bps;
  ro.fd_format = fd_format;
  if (req) {
    ro.errors = req->rta.errors;
    ro.transmit = req->rta.nodes;
  }
  return ro;
}

int run_rta(const Options& o) {
  const can::Database db = load_catalogue_dbc(o.dbc);
  std::optional<Requirements> req;
  if (!o.requirements.empty()) req = load_requirements(o.requirements.front(), &db, RequirementsUse::rta_inputs);
  for (const std::string& w : db.warnings) std::cerr << w << '\n';
  const Catalogue cat = make_catalogue(db, overrides_of(o, req ? &*req : nullptr));
  const RtaReport rta = analyse(cat.rta_messages, rta_options(o.bitrate, o.rta_data_bitrate,
                                                              can::parse_fd_format(o.fd_format.c_str()),
                                                              req ? &*req : nullptr));
  std::cout << rta_text(rta, cat.info);
  return rta.schedulable ? 0 : 2;
}

int run_analysis(const Options& o) {
  // Everything that can be wrong with the inputs is found before the first report byte.
  BitrateOptions rates = parse_bitrates(o.bitrates);
  parse_data_bitrates(rates, o.data_bitrates);
  MetricsConfig config;
  config.bitrate_bps = rates.default_bps;
  config.data_bitrate_bps = rates.data_default_bps;
  config.fd_format = can::parse_fd_format(o.fd_format.c_str());
  config.mode = can::parse_length_mode(o.mode.c_str());
  config.late_tolerance = o.late_tolerance;
  config.windows_ns.clear();
  for (double w : o.windows_ms) config.windows_ns.push_back(static_cast<TimeNs>(w * 1e6));

  // The DBC first: the requirements' message and node names are resolved against it.
  std::optional<can::Database> db;
  if (!o.dbc.empty()) db = load_catalogue_dbc(o.dbc);
  std::vector<Requirements> reqs;
  for (const std::string& path : o.requirements) {
    reqs.push_back(load_requirements(path, db ? &*db : nullptr));
    for (const PeakLimit& p : reqs.back().load_peak_max)
      if (std::find(config.windows_ns.begin(), config.windows_ns.end(), p.window_ns) == config.windows_ns.end())
        config.windows_ns.push_back(p.window_ns);
  }
  const auto applies = [](const Requirements& r, const std::string& bus) {
    return r.interface.empty() || r.interface == bus_display_name(bus);
  };

  // The RTA is run after the trace (its frames the DBC lacks take part); its inputs are
  // checked here, before the first report byte.
  std::optional<Catalogue> cat;
  const auto rta_requirements = [&](const std::string& bus) -> const Requirements* {
    for (const Requirements& r : reqs)
      if (applies(r, bus)) return &r;  // the first file for the bus gives the rta section
    return nullptr;
  };
  const RtaOverrides overrides = overrides_of(o, reqs.empty() ? nullptr : &reqs.front());
  if (db) {
    for (const std::string& w : db->warnings) std::cerr << w << '\n';
    cat = make_catalogue(*db, overrides);
    (void)analyse(cat->rta_messages, rta_options(rates.default_bps, rates.data_default_bps, config.fd_format,
                                                 reqs.empty() ? nullptr : &reqs.front()));  // throws for bad inputs
  }

  const auto setup = [&](const std::string& bus, MetricsEngine& engine) {
    if (cat)
      for (const auto& [key, info] : cat->info)
        if (info.cycle_ns) engine.set_cycle_time(key & 0x1FFFFFFFU, (key & 0x80000000U) != 0, *info.cycle_ns);
    for (const Requirements& r : reqs)
      if (applies(r, bus)) apply_cycle_times(r, engine);
  };
  // The signals each bus's report plots: those the requirements that apply to it name,
  // else the defaults the DBC holds (an AGV catalogue: the bench's defaults).
  const auto plotted = [&](const std::string& bus) {
    std::vector<SignalName> names;
    for (const Requirements& r : reqs)
      if (applies(r, bus))
        for (const SignalName& n : r.plot_signals)
          if (std::find(names.begin(), names.end(), n) == names.end()) names.push_back(n);
    return names.empty() && db ? default_plot_signals(*db) : names;
  };
  const auto make_set = [&] {
    auto s = std::make_unique<BusSet>(config, rates, o.buses, setup);
    if (db) s->record_signals(*db, plotted);
    return s;
  };
  std::unique_ptr<BusSet> set_owner = make_set();

  const bool show_progress = o.progress || ::isatty(STDERR_FILENO) == 1;
  const auto started = std::chrono::steady_clock::now();
  std::uint64_t total = 0;
  std::vector<std::string> empty;  // inputs that gave no frame
  std::optional<std::uint64_t> live_dropped;  // frames the kernel dropped on --interface
  std::vector<std::string> names = o.traces;
  if (!o.interface.empty()) names.push_back(o.interface);
  for (const std::string& path : names) {
    if (o.jobs > 1 && names.size() == 1 && o.interface.empty()) {
      // One candump log file: its chunks in parallel, merged exactly; anything else (or
      // a merge that would not be exact) is read in one pass below.
      ParallelResult parallel = analyse_candump_parallel(path, o.jobs, make_set);
      if (parallel.set && parallel.frames > 0) {
        set_owner = std::move(parallel.set);
        total += parallel.frames;
        if (show_progress) {
          const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
          std::fprintf(stderr, "%s: %llu frames (%.2f Mframes/s, %d chunks)\n", path.c_str(),
                       static_cast<unsigned long long>(total), s > 0 ? static_cast<double>(total) / s / 1e6 : 0.0,
                       parallel.chunks);
        }
        continue;
      }
      if (show_progress) std::fprintf(stderr, "%s: one pass (%s)\n", path.c_str(), parallel.why_not.c_str());
    }
    BusSet& set = *set_owner;
    std::unique_ptr<FrameSource> source;
    SocketCanSource* live = nullptr;  // the --interface source, for its drop count
    if (!o.interface.empty() && &path == &names.back()) {
      struct sigaction sa {};
      sa.sa_handler = on_signal;
      if (::sigemptyset(&sa.sa_mask) != 0 || ::sigaction(SIGINT, &sa, nullptr) != 0 ||
          ::sigaction(SIGTERM, &sa, nullptr) != 0)
        throw std::system_error(errno, std::generic_category(), "sigaction");
      auto socket = std::make_unique<SocketCanSource>(path, static_cast<TimeNs>(o.duration_s * 1e9), &g_stop);
      live = socket.get();
      source = std::move(socket);
      if (!o.quiet) std::fprintf(stderr, "cananalyze: reading %s%s\n", path.c_str(),
                                 o.duration_s > 0 ? "" : " until Ctrl-C");
    } else {
      source = open_trace(path);
    }
    Record r;
    std::uint64_t n = 0;
    // Progress at most once a second, looked at every 256 frames: a file read at millions
    // of frames a second and a live pipe at a few hundred both show it.
    auto last_shown = std::chrono::steady_clock::now();
    const std::string shown_name = source->name();
    const auto show = [&](bool final) {
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
      std::fprintf(stderr, "\r%s: %llu frames (%.2f Mframes/s)%s", shown_name.c_str(),
                   static_cast<unsigned long long>(total + n), s > 0 ? static_cast<double>(total + n) / s / 1e6 : 0.0,
                   final ? "\n" : "");
    };
    const auto added = [&] {
      ++n;
      if (show_progress && (n & 0xFF) == 0) {
        const auto now = std::chrono::steady_clock::now();
        if (now - last_shown >= std::chrono::seconds(1)) {
          last_shown = now;
          show(false);
        }
      }
    };
    if (can::CandumpReader* candump = candump_reader_of(*source)) {
      // A candump log, the common input, read without a virtual call per record (the
      // records' other fields stay unknown, as CandumpSource leaves them).
      BusSet::Route route;
      while (candump->next(r.frame)) {
        set.add(route, candump->interface_index(), candump->interface_name(), r);
        added();
      }
    } else {
      while (source->next(r)) {
        set.add(source->bus(), r);
        added();
      }
    }
    if (show_progress) show(true);
    if (live != nullptr) {
      live_dropped = live->dropped_frames();
      if (*live_dropped > 0)
        std::fprintf(stderr, "cananalyze: warning: %s: the kernel dropped %llu frames (the socket's receive queue was "
                     "full); the figures are of the frames received\n", path.c_str(),
                     static_cast<unsigned long long>(*live_dropped));
    }
    if (n == 0) empty.push_back(fmt::format("{}: error: no frames read: {}", path, source->why_empty()));
    total += n;
  }
  // An analysis of nothing is no pass: every input that gave no frame is named.
  if (!empty.empty() && !o.allow_empty) {
    for (const std::string& e : empty) std::cerr << e << '\n';
    std::cerr << "cananalyze: no report written (--allow-empty analyses empty inputs)\n";
    return 1;
  }

  BusSet& set = *set_owner;
  std::vector<std::string> buses = set.names();
  std::vector<Metrics> metrics = set.finish();
  std::string present;
  for (const std::string& b : set.all_names()) present += (present.empty() ? "" : ", ") + bus_display_name(b);
  for (const std::string& wanted : o.buses)
    if (std::none_of(buses.begin(), buses.end(), [&](const std::string& b) { return bus_display_name(b) == wanted; }))
      throw std::invalid_argument(fmt::format("--bus {}: the traces have no such bus (buses: {})", wanted,
                                              present.empty() ? "none" : present));
  for (const Requirements& r : reqs)
    if (!r.interface.empty() && std::none_of(buses.begin(), buses.end(), [&](const std::string& b) {
          return bus_display_name(b) == r.interface;
        }))
      throw std::invalid_argument(fmt::format("{}: interface {}: the traces have no such bus (buses: {})", r.file,
                                              r.interface, present.empty() ? "none" : present));
  for (const auto& [name, rate] : rates.by_bus) {
    (void)rate;
    if (std::none_of(buses.begin(), buses.end(), [&](const std::string& b) { return bus_display_name(b) == name; }))
      throw std::invalid_argument(fmt::format("--bitrate {}=...: the traces have no such bus (buses: {})", name,
                                              present.empty() ? "none" : present));
  }
  for (const auto& [name, rate] : rates.data_by_bus) {
    (void)rate;
    if (std::none_of(buses.begin(), buses.end(), [&](const std::string& b) { return bus_display_name(b) == name; }))
      throw std::invalid_argument(fmt::format("--data-bitrate {}=...: the traces have no such bus (buses: {})", name,
                                              present.empty() ? "none" : present));
  }
  if (buses.empty()) {  // no frame at all: one empty bus, reported as such
    buses.emplace_back();
    MetricsEngine blank(config);
    metrics.push_back(blank.finish());
  }

  std::vector<std::optional<RtaReport>> rtas(buses.size());
  std::vector<BusReport> reports;
  std::string req_paths;
  for (const std::string& p : o.requirements) req_paths += (req_paths.empty() ? "" : ", ") + p;
  for (std::size_t i = 0; i < buses.size(); ++i) {
    std::optional<Catalogue> bus_cat = cat;  // the trace's own frames join the RTA of their bus
    if (bus_cat) {
      add_trace_frames(*bus_cat, metrics[i], overrides);
      rtas[i] = analyse(bus_cat->rta_messages, rta_options(rates.for_bus(buses[i]), rates.data_for_bus(buses[i]),
                                                           config.fd_format, rta_requirements(buses[i])));
    }
    BusReport br;
    br.name = buses[i];
    ReportContext& ctx = br.context;
    ctx.inputs = names;
    if (live_dropped && (buses[i] == o.interface || bus_display_name(buses[i]) == o.interface))
      ctx.dropped_by_kernel = live_dropped;
    ctx.dbc_path = o.dbc;
    ctx.requirements_path = req_paths;
    ctx.metrics = &metrics[i];
    ctx.rta = rtas[i] ? &*rtas[i] : nullptr;
    if (bus_cat) ctx.catalogue = bus_cat->info;
    if (const SignalRecorder* rec = set.signals(buses[i])) {
      ctx.plot_signals = rec->names();
      ctx.signals = rec->series(metrics[i].bus.start_ns);
    }
    for (const Requirements& r : reqs)
      if (applies(r, buses[i])) {
        auto checks = evaluate(r, metrics[i], ctx.rta);
        // Limits that select nothing on this bus (all_ids limits no identifier can be
        // measured for) would pass it with 0 checks: an error, no report written.
        if (checks.empty()) {
          std::cerr << fmt::format("{}: error: its limits select no check on bus {} (all_ids limits apply only "
                                   "where they can be measured)\n",
                                   r.file, buses[i].empty() ? "(none)" : bus_display_name(buses[i]));
          std::cerr << "cananalyze: no report written\n";
          return 1;
        }
        ctx.checks.insert(ctx.checks.end(), checks.begin(), checks.end());
      }
    reports.push_back(std::move(br));
  }
  write_bus_reports(reports, o.out_dir);
  if (!o.quiet)
    std::cout << buses_summary_text(reports) << fmt::format("reports: {}/report.json, junit.xml, report.html\n", o.out_dir);
  return buses_passed(reports) ? 0 : 2;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"cananalyze: bus load, latency, jitter, errors and response-time analysis of CAN traces, "
               "with pass/fail reports (report.json, junit.xml, report.html)"};
  app.footer("Exit codes: 0 all checks passed; 1 bad usage or input (no report written); 2 a check failed.\n"
             "See docs/analyzer.md.");
  Options o;
  app.add_option("traces", o.traces, "traces (candump log or screen output, pcapng, pcap, Vector ASC or BLF, PEAK TRC, bench trace; recognised by content; - is standard input; FIFOs and pipes are read as streams), read in order; each interface they name is its own bus");
  app.add_option("--interface,-i", o.interface, "also read a live SocketCAN interface (e.g. can0), after the traces");
  app.add_option("--duration", o.duration_s, "seconds to read --interface (default: until Ctrl-C)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--out,-o", o.out_dir, "folder for report.json, junit.xml and report.html");
  app.add_option("--dbc", o.dbc, "DBC catalogue: names, cycle times, and the response-time bounds")->check(CLI::ExistingFile);
  app.add_option("--bitrate,-b", o.bitrates,
                 "bitrate in bit/s: B for every bus (default 125000), NAME=B for one bus (repeatable)");
  app.add_option("--bus", o.buses, "analyse only this bus (interface name, channel; repeatable)");
  app.add_option("--data-bitrate", o.data_bitrates,
                 "bit rate of the data phase of CAN FD frames with BRS, in bit/s: B for every bus, NAME=B for one "
                 "bus (repeatable; default: the bus's bitrate); the RTA's FD frame times use it too");
  app.add_option("--fd-format", o.fd_format, "CAN FD frame format: iso (ISO 11898-1:2015) or non-iso (Bosch 1.0)")
      ->capture_default_str()
      ->check(CLI::IsMember({"iso", "non-iso"}));
  app.add_option("--mode", o.mode, "frame length for bus load: exact, worst-case or no-stuffing")
      ->capture_default_str()
      ->check(CLI::IsMember({"exact", "worst-case", "no-stuffing"}));
  app.add_option("--requirements,-r", o.requirements,
                 "requirements file (YAML); one check per limit; repeatable, each for every bus or the one it names")
      ->check(CLI::ExistingFile);
  app.add_option("--windows-ms", o.windows_ms, "bus-load window sizes in ms (each at most 4000)")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--late-tolerance", o.late_tolerance, "a period above T x (1 + this) counts as late")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.5));
  app.add_option("--jitter-us", o.jitter_us, "queuing jitter of one message for the RTA, ID=US (repeatable)");
  app.add_option("--default-jitter-us", o.default_jitter_us, "queuing jitter of every message for the RTA")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--deadline-ms", o.deadline_ms, "deadline of one message for the RTA, ID=MS (default: its cycle)");
  app.add_option("--jobs,-j", o.jobs,
                 "threads for one candump log file: its chunks are analysed in parallel and merged into the "
                 "same report as one thread; other inputs (other formats, several traces, standard input, "
                 "--interface) are read by one thread")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  app.add_flag("--progress", o.progress, "show progress on stderr (default: only when stderr is a terminal)");
  app.add_flag("--quiet,-q", o.quiet, "no summary on stdout");
  app.add_flag("--allow-empty", o.allow_empty, "analyse inputs that hold no CAN frame (otherwise an error, exit 1)");

  CLI::App* rta = app.add_subcommand("rta", "print each message's worst-case response time (docs/rta.md)");
  rta->add_option("--dbc", o.dbc, "DBC catalogue")->required()->check(CLI::ExistingFile);
  rta->add_option("--requirements,-r", o.requirements, "requirements file: its rta section (errors, event "
                  "message intervals, transmit paths)")->check(CLI::ExistingFile);
  rta->add_option("--bitrate,-b", o.bitrate, "bus bitrate in bit/s")->capture_default_str()->check(CLI::Range(1000, 1000000));
  rta->add_option("--data-bitrate", o.rta_data_bitrate,
                  "data-phase bitrate of CAN FD messages with BRS, in bit/s (default: the bitrate)")
      ->check(CLI::Range(1000, 20000000));
  rta->add_option("--fd-format", o.fd_format, "CAN FD frame format: iso or non-iso")
      ->capture_default_str()
      ->check(CLI::IsMember({"iso", "non-iso"}));
  rta->add_option("--jitter-us", o.jitter_us, "queuing jitter of one message, ID=US (repeatable)");
  rta->add_option("--default-jitter-us", o.default_jitter_us, "queuing jitter of every message")
      ->check(CLI::NonNegativeNumber);
  rta->add_option("--deadline-ms", o.deadline_ms, "deadline of one message, ID=MS (default: its cycle)");
  app.require_subcommand(0, 1);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "cananalyze: " << e.what() << "\nRun with --help for usage.\n";
    return 1;
  }

  try {
    if (rta->parsed()) return run_rta(o);
    if (o.traces.empty() && o.interface.empty()) {
      std::cerr << "cananalyze: no trace or --interface given\nRun with --help for usage.\n";
      return 1;
    }
    if (o.out_dir.empty()) {
      std::cerr << "cananalyze: --out DIR is required\nRun with --help for usage.\n";
      return 1;
    }
    return run_analysis(o);
  } catch (const can::TraceParseError& e) {
    std::cerr << e.what() << "\ncananalyze: no report written\n";
  } catch (const can::DbcError& e) {
    std::cerr << e.what() << "\ncananalyze: no report written\n";
  } catch (const RequirementsError& e) {
    std::cerr << e.what() << "\ncananalyze: no report written\n";
  } catch (const can::SocketCanError& e) {
    std::cerr << "cananalyze: " << e.what() << "\ncananalyze: no report written\n";
  } catch (const can::AtomicFileSetError& e) {
    std::cerr << "cananalyze: error: " << e.what() << "\ncananalyze: no report written; " << e.holds_text()
              << "\n";
  } catch (const std::system_error& e) {
    std::cerr << "cananalyze: error: " << e.what() << "\ncananalyze: no report written\n";
  } catch (const std::exception& e) {
    std::cerr << "cananalyze: error: " << e.what() << "\ncananalyze: no report written\n";
  }
  return 1;
}
