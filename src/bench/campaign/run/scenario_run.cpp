#include "bench/campaign/run/scenario_run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <system_error>
#include <utility>

#include <fmt/format.h>

#include "agvlcm/agv_verdict_t.hpp"
#include "bench/io/schedstat.hpp"
#include "bench/campaign/criteria/criterion.hpp"
#include "bench/campaign/criteria/uncertainty.hpp"
#include "bench/campaign/run/evidence.hpp"
#include "bench/campaign/run/requirements_file.hpp"
#include "can/atomic_file.hpp"

namespace hil::bench::run {

namespace fs = std::filesystem;

void Run::sample_truth() {
  const plant::Pose2 p = plant_->pose();
  const auto tw = plant_->body_twist();
  const double speed = std::hypot(tw.x(), tw.y());
  int rough_wheels = 0;
  bool normal = true;
  for (int n = 0; n < plant::kWheelCount; ++n) {
    rough_wheels += plant_->world().wheels()[static_cast<std::size_t>(n)].on_rough ? 1 : 0;
    normal = normal && plant_->wheel_mode(n) == plant::WheelMode::kNormal;
  }
  truth_.push_back({sched_.now(), p.x_m, p.y_m, p.yaw_rad, speed, rough_wheels, normal});
  if (patch_entry_ns_ < 0) {
    for (const auto& fp : patches_) {
      if (fp.area.contains({p.x_m, p.y_m})) patch_entry_ns_ = sched_.now();
    }
  }
}
ScenarioRun Run::run() {
  const auto wall0 = std::chrono::steady_clock::now();
  ScenarioRun out;
  ScenarioResult& r = out.result;
  r.index = index_;
  r.name = sc_.name;
  r.description = sc_.description;
  r.world = sc_.world;
  r.start = sc_.start;
  for (const Task& t : sc_.mission)
    if (t.kind == Task::Kind::go_to) r.targets.push_back(t.target);

  if (!opt_.out_dir.empty()) {
    open_files();
    if (!opt_.lcm_url.empty()) telemetry_->publish_to(opt_.lcm_url, telemetry_channel_suffix(campaign_, index_));
  }
  build();
  r.patches = patches_;
  schedule_faults();

  // The plant steps at its fixed rate; ground truth every 10 ms; telemetry every 50 ms.
  const TimeNs dt = opt_.plant_step_ns;
  const double dt_s = static_cast<double>(dt) * 1e-9;  // the plant's inputs stay as seeded runs had them
  std::function<void(TimeNs)> plant_step = [&](TimeNs at) {
    plant_->step(dt_s);
    const bool c = plant_->collision();
    if (c && !in_collision_) {
      ++collisions_;
      recorder_.events_.push_back({to_s(at), EventKind::collision, "collision"});
    }
    in_collision_ = c;
    sched_.schedule_at(at + dt, [&, next = at + dt] { plant_step(next); });
  };
  sched_.schedule_at(dt, [&] { plant_step(dt); });
  std::function<void(TimeNs)> truth = [&](TimeNs at) {
    sample_truth();
    if (at % (100 * kMs) == 0) {
      const Truth& tr = truth_.back();
      path_.push_back({to_s(at), tr.x, tr.y, tr.yaw});
    }
    if (at % (50 * kMs) == 0) {
      try {
        telemetry_tick();
      } catch (const std::runtime_error& e) {  // the LCM log's write: an I/O error, no verdict
        output_failed(e);
      }
    }
    sched_.schedule_at(at + 10 * kMs, [&, next = at + 10 * kMs] { truth(next); });
  };
  sched_.schedule_at(0, [&] { truth(0); });
  // External wheel nodes read their encoder every 1 ms of plant time. The function lives
  // as long as the run: the events it schedules call it by reference.
  std::function<void(TimeNs)> encoders = [&](TimeNs at) {
    for (auto& e : externals_) send_encoder(*e);
    sched_.schedule_at(at + kMs, [&, next = at + kMs] { encoders(next); });
  };
  // Paced: in real time when a node is played outside (run_campaign refuses any other
  // pace then), else at --pace, or in real time when asked.
  if (!externals_.empty()) {
    sched_.schedule_at(0, [&] { encoders(0); });
    pacer_ = std::make_unique<RealtimePacer>(sched_, 1.0, opt_.pacer);
    start_externals();
    pacer_->start();
  } else if (opt_.pace > 0 || opt_.realtime) {
    pacer_ = std::make_unique<RealtimePacer>(sched_, opt_.pace > 0 ? opt_.pace : 1.0, opt_.pacer);
    pacer_->start();
  }

  // Run in 100 ms slices so a finished mission can end the run early.
  TimeNs t = 0;
  while (t < sc_.duration_ns) {
    t = std::min(sc_.duration_ns, t + 100 * kMs);
    if (pacer_) {
      pacer_->run_until(t, [this](int timeout_ms) { serve_externals(timeout_ms); });
      sample_host_timing();
    } else {
      sched_.run_until(t);
    }
    if (!opt_.stop_when_done) continue;
    bool done = false;
    for (const auto& fw : fw_) {
      if (fw && !fw->crashed() && fw->last_decision().in_charge) {
        done = fw->last_decision().task == TaskCode::done;
        break;
      }
    }
    if (done && done_since_ns_ < 0) done_since_ns_ = t;
    if (!done) done_since_ns_ = -1;
    if (done_since_ns_ >= 0 && t - done_since_ns_ >= 2 * kS) break;
  }
  end_ns_ = sched_.now();
  // A process that ended during the last slice is judged like any other end; then the
  // ones still running are stopped (the end of the scenario is not a failure).
  for (auto& e : externals_) e->spec.restart = false;
  if (!externals_.empty()) serve_externals(0);
  for (auto& e : externals_) {
    if (e->real && e->polls) {
      recorder_.events_.push_back({to_s(end_ns_), EventKind::note, fmt::format("node {} link {}", e->node, e->real->describe_link())});
    }
    if (e->process && !e->failed) e->process->stop();
  }
  r.sim_s = to_s(end_ns_);
  if (pacer_) {
    r.realtime = true;
    r.lateness_mean_ms = pacer_->stats().mean_ns / 1e6;
    r.lateness_max_ms = static_cast<double>(pacer_->stats().max_ns) / 1e6;
    r.lateness_max_at_s = to_s(pacer_->stats().max_at_ns);
    r.late_events_1ms = pacer_->stats().late_1ms;
    r.paced_events = pacer_->stats().events;
    HostTiming& h = r.host;
    h.slices = static_cast<int>(host_delay_ms_.size());
    double sq = 0;
    for (const double d : host_delay_ms_) {
      sq += d * d;
      h.delay_max_ms = std::max(h.delay_max_ms, d);
    }
    h.delay_rms_ms = h.slices ? std::sqrt(sq / h.slices) : 0.0;
    h.fw_wait_ms = fw_wait_ms_;
    h.fw_wait_slice_max_ms = fw_wait_slice_max_ms_;
    h.bench_late_slice_max_ms = bench_late_slice_max_ms_;
    h.timer_wake_slice_max_ms = timer_wake_slice_max_ms_;
    h.bench_scheduling = scheduling_of(0);
    h.fw_scheduling = fw_scheduling_;
    h.scheduling_requested = opt_.rt_outcome.requested;
    h.scheduling_refused = opt_.rt_outcome.refused;
    h.scheduling_refused.insert(h.scheduling_refused.end(), rt_refused_.begin(), rt_refused_.end());
    h.pacer_wait = pacer_wait_name(opt_.pacer.wait);
    h.pacer_spin_ms = static_cast<double>(pacer_->stats().spin_ns) / 1e6;
    h.pacer_margin_us = static_cast<double>(pacer_->stats().margin_ns) / 1e3;
    h.stamp_delay_max_ms = static_cast<double>(stamp_delay_max_ns_) / 1e6;
    h.frames_kernel_stamped = frames_kernel_stamped_;
    for (const auto& e : externals_) {
      if (e->bridge) h.frames_unstamped += e->bridge->stats().frames_unstamped;
    }
  }
  if (telemetry_ && telemetry_->publish_failures() > 0) {
    recorder_.events_.push_back({to_s(end_ns_), EventKind::note,
                                 fmt::format("telemetry: {} messages not published on {} (kept in the log)",
                                             telemetry_->publish_failures(), opt_.lcm_url)});
  }
  evaluate(r);
  r.verdict = Verdict::pass;
  for (const auto& c : r.criteria) r.verdict = worst(r.verdict, c.verdict);
  // The evidence of each verdict that did not pass: its moment and the decoded frames
  // around it (report.html links the verdict to them).
  for (auto& c : r.criteria) {
    if (c.verdict == Verdict::pass) continue;
    if (c.at_s < 0) c.at_s = evidence_moment(sc_, r, c);
    c.excerpt = trace_excerpt(cat_, recorder_.frames_all_, static_cast<TimeNs>(std::llround(c.at_s * 1e9)), 500 * kMs);
  }
  std::vector<Event> events = fault_events_;
  events.insert(events.end(), recorder_.events_.begin(), recorder_.events_.end());
  // In time to the millisecond the timeline shows, then in the order they were recorded.
  std::stable_sort(events.begin(), events.end(), [](const Event& a, const Event& b) {
    return std::llround(a.t_s * 1e3) < std::llround(b.t_s * 1e3);
  });
  if (events.size() > 400) events.resize(400);
  r.events = std::move(events);
  r.path = path_;
  for (const auto& m : recorder_.wheel_mode_cmds_) {
    // Where the vehicle was: the last ground-truth sample (every 10 ms) at or before it.
    const auto it = std::upper_bound(truth_.begin(), truth_.end(), m.t_ns,
                                     [](TimeNs at, const Truth& tr) { return at < tr.t_ns; });
    if (it == truth_.begin()) continue;
    const Truth& tr = *std::prev(it);
    r.wheel_switches.push_back({to_s(m.t_ns), tr.x, tr.y, m.normal});
  }
  r.frames = recorder_.frames_;
  r.error_frames = recorder_.error_frames_;

  if (!dir_.empty()) {
    try {
      write_files(r);
    } catch (const std::exception& e) {
      output_failed(e);  // a full disk is an I/O error, never a verdict
    }
  }
  out.candump = std::move(recorder_.candump_);
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return out;
}

void Run::open_files() {
  // The name was checked when the campaign was read (scenario_name_problem): no "..",
  // no '/', no empty name, at most 64 characters.
  dir_ = (fs::path(opt_.out_dir) / "scenarios" / sc_.name).string();
  files_ = std::make_unique<can::AtomicFileSet>();
  // Staged with the run's files: synced on the run's syncer thread while the next
  // scenario runs (the run's commit waits for it). On its own: synced in line.
  if (opt_.files != nullptr) files_->set_syncer(opt_.files->syncer());
  try {
    files_->make_folders(dir_);  // the set removes them again if it is given up
    const fs::path dir(dir_);
    bench_file_ = &files_->add((dir / "trace.bench").string());
    candump_file_ = &files_->add((dir / "trace.log").string());
    pcapng_file_ = &files_->add((dir / "trace.pcapng").string());
    telemetry_file_ = &files_->add((dir / "telemetry.lcmlog").string());
    telemetry_ = std::make_unique<TelemetryLog>(telemetry_file_->temp_path());
  } catch (const std::exception& e) {
    output_failed(e);
  }
}

void Run::output_failed(const std::exception& cause) {
  telemetry_.reset();  // its temporary goes first
  if (!files_) throw OutputError(cause.what());
  if (const auto* set_error = dynamic_cast<const can::AtomicFileSetError*>(&cause)) {
    throw OutputError(cause.what(), set_error->holds_text("scenario set", dir_));
  }
  const auto* sys = dynamic_cast<const std::system_error*>(&cause);
  try {
    files_->abandon(sys != nullptr ? *sys : std::system_error(std::make_error_code(std::errc::io_error)));
  } catch (const can::AtomicFileSetError& e) {
    throw OutputError(cause.what(), e.holds_text("scenario set", dir_));
  }
  throw std::logic_error("AtomicFileSet::abandon returned");
}

void Run::write_files(const ScenarioResult& r) {
  // Every file whole and synced under its temporary name, then all put in place together
  // (files_->commit()), or with the rest of the run (RunOptions::files): a failure on the
  // way leaves the previous set whole.
  for (const std::string& piece : recorder_.bench_trace_) bench_file_->write(piece);
  candump_file_->write(recorder_.candump_);
  {
    // The pcapng writer writes beside the member's temporary and renames onto it.
    can::PcapngWriter pw(pcapng_file_->temp_path(), kPcapngOptions);
    pw.declare_interface(kInterface);
    for (const auto& tf : recorder_.frames_all_) pw.write(tf, kInterface);
    pw.commit(files_->syncer());
  }
  // A requirements.yaml of an earlier run with other criteria may not stay beside this
  // trace: without bus criteria the set has none, and a previous one goes with the commit.
  const std::string req = (fs::path(dir_) / "requirements.yaml").string();
  if (!requirements_.empty()) {
    files_->add(req).write(requirements_);
  } else {
    files_->leave_out(req);
  }
  for (const auto& c : r.criteria) {
    agvlcm::agv_verdict_t v{};
    v.utime = end_ns_ / 1000;
    v.scenario = r.name;
    v.criterion = c.name;
    v.passed = c.passed();
    v.measured = c.measured;
    v.limit = c.limit;
    v.unit = c.unit;
    v.evidence = c.evidence;
    telemetry_->write("AGV_VERDICT", end_ns_, v);
  }
  telemetry_->commit(files_->syncer());  // onto its member's temporary, synced
  if (opt_.files != nullptr) {
    files_->prepare();        // every member closed under its temporary name, its sync handed over
    opt_.files->add(*files_);  // put in place with the campaign's set
  } else {
    files_->commit();
  }
}

void Run::sample_host_timing() {
  double wait_ms = 0;
  for (auto& e : externals_) {
    if (!e->process || e->failed) continue;
    const pid_t pid = e->process->pid();
    const std::optional<SchedStat> st = read_schedstat(pid);
    if (!st) continue;
    if (pid != e->stat_pid) {  // first slice of this process: its wait so far counts
      if (fw_scheduling_.empty()) fw_scheduling_ = scheduling_of(pid);
      e->stat_pid = pid;
      e->stat_wait_ns = 0;
    }
    wait_ms += static_cast<double>(st->wait_ns - std::min(st->wait_ns, e->stat_wait_ns)) / 1e6;
    e->stat_wait_ns = st->wait_ns;
  }
  const double late_ms = static_cast<double>(pacer_->take_window_max()) / 1e6;
  const double wake_ms = static_cast<double>(pacer_->take_wake_window_max()) / 1e6 + opt_.added_timer_wake_ms;
  wait_ms += opt_.added_host_delay_ms;
  const double stamp_ms = static_cast<double>(std::exchange(stamp_delay_slice_max_ns_, 0)) / 1e6;
  fw_wait_ms_ += wait_ms;
  fw_wait_slice_max_ms_ = std::max(fw_wait_slice_max_ms_, wait_ms);
  bench_late_slice_max_ms_ = std::max(bench_late_slice_max_ms_, late_ms);
  timer_wake_slice_max_ms_ = std::max(timer_wake_slice_max_ms_, wake_ms);
  host_delay_ms_.push_back(criteria::uncertainty::slice_delay_ms(wait_ms, wake_ms, late_ms, stamp_ms));
}

void Run::evaluate(ScenarioResult& r) {
  const analyzer::Metrics m = metrics_.finish();
  // Bus load series from the 100 ms windows; the limit is judged on 1 s windows.
  for (const auto& ws : m.bus.windows) {
    if (ws.window_ns == 100 * kMs) {
      for (std::size_t i = 0; i < ws.load.size(); ++i) {
        r.bus_load.push_back({to_s(ws.origin_ns + static_cast<TimeNs>(i) * ws.point_ns()), 100.0 * ws.load[i]});
      }
      r.bus_load_peak_pct = 100.0 * ws.peak;
    }
  }
  r.bus_load_mean_pct = 100.0 * m.bus.load_mean;
  for (const auto& msg : cat_.db().messages) {
    const analyzer::IdMetrics* im = m.find(msg.id, msg.extended);
    if (!im || im->count == 0) continue;
    MessageFigures f{msg.name, msg.id, msg.sender, im->count, im->period_mean_ns / 1e6,
                     static_cast<double>(im->period_max_ns) / 1e6, im->jitter_std_ns / 1e6,
                     msg.cycle_time_ms ? static_cast<double>(*msg.cycle_time_ms) : 0.0,
                     im->response.samples ? static_cast<double>(im->response.max_ns) / 1e6 : 0.0,
                     to_s(im->longest_gap_at_ns), {}, {}};
    const auto bins = [](const analyzer::LinearBins& b) {
      return MessageFigures::Bins{static_cast<double>(b.low_ns) / 1e6, static_cast<double>(b.width_ns) / 1e6, b.counts};
    };
    f.periods = bins(im->period_bins);
    f.latencies = bins(im->latency_bins);
    // The firmware under test (a node played outside the bench): its periods over time.
    const int sender = cat_.node_number(msg.sender);
    if (sender >= 1 && sc_.played_outside(static_cast<std::size_t>(sender - 1)))
      f.period_series = period_series(msg, recorder_.frames_all_);
    r.messages.push_back(std::move(f));
  }
  r.signals = decode_signals(cat_, plot_signals_of(sc_), recorder_.frames_all_);

  criteria::RunView v{sc_, cat_, opt_, r, recorder_, m, truth_, *plant_, ctrl_, collisions_, patch_entry_ns_, end_ns_,
                      {}, {}, false};
  for (const Fault& f : sc_.faults) {
    if (f.kind == Fault::Kind::node_crash || f.kind == Fault::Kind::bus_off) v.faulted.insert(f.node);
    if (f.kind == Fault::Kind::frame_corruption) {
      if (f.node) v.faulted.insert(f.node);
      else v.corruption_everywhere = true;
    }
  }

  for (const auto& e : externals_) {
    criteria::ExternalOutcome o;
    o.node = e->node;
    o.failed = e->failed;
    o.failure = e->failure;
    if (e->real) {
      const SocketCanNode::Stats& st = e->real->stats();
      const auto n = static_cast<std::size_t>(e->node);
      std::string others;
      for (const auto& member : e->real->members()) {
        if (member.node != e->node) others += fmt::format("{}{}", others.empty() ? "" : ", ", member.node);
      }
      o.report = fmt::format("on {} to the end{}: {} frames from the node, {} to the interface, {} I/O out, {} I/O in, "
                             "{} error frames, {} writes dropped, {} frames from {} matched no real node, {} kernel timestamps",
                             e->real->spec(e->node).bus, others.empty() ? "" : " beside node " + others,
                             st.from_each[n], st.to_node, st.io_out_each[n], st.io_in_each[n], st.error_frames, st.dropped,
                             st.unmatched, e->real->spec(e->node).bus, can::to_string(st.stamps));
    } else {
      o.report = fmt::format("{} ran to the end ({} restarts)", e->argv.front(), e->restarts);
    }
    v.externals.push_back(std::move(o));
  }
  std::vector<criteria::Judgement> judgements;
  for (const criteria::Criterion* c : criteria::table()) c->evaluate(v, judgements);
  for (const criteria::Judgement& j : judgements) r.criteria.push_back(criteria::to_result(j));
  requirements_ = requirements_file(v);
}
}  // namespace hil::bench::run
