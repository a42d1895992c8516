#include "bench/campaign/run/recorder.hpp"

#include <fmt/format.h>

#include "bench/campaign/run/common.hpp"
#include "can/candump.hpp"

namespace hil::bench::run {

Recorder::Recorder(const Catalogue& cat, analyzer::MetricsEngine& metrics)
    : cat_(cat), metrics_(metrics),
      home_task_(cat.value_of(agv_names::kTask, agv_names::kTaskSignal, agv_names::kHomeToCharger)) {
  for (int w = 1; w <= 4; ++w) cmd_ids_[static_cast<std::size_t>(w - 1)] = cat.message(agv_names::wheel_command(w)).id;
  imu_motion_id_ = cat.message(agv_names::kImuMotion).id;
  task_id_ = cat.message(agv_names::kTask).id;
  wheel_mode_id_ = cat.message(agv_names::kWheelModeCmd).id;
}

void Recorder::start_bench_trace(TimeNs bit_ns) {
  bench_trace_.clear();
  bench_trace_.push_back(can::bench_trace_header(bit_ns));
}

void Recorder::on_event(const can::BenchEvent& ev) {
  // A new piece when the last one may not hold another line (longer lines only make
  // that piece grow; the text is the same either way).
  constexpr std::size_t kRoomBytes = 512;
  if (bench_trace_.empty() || bench_trace_.back().size() + kRoomBytes > kBenchChunkBytes) {
    bench_trace_.emplace_back().reserve(kBenchChunkBytes);
  }
  std::string& text = bench_trace_.back();
  can::format_bench_event(ev, text);
  text += '\n';
  if (const auto* f = std::get_if<can::BenchFrameEvent>(&ev)) {
    const can::TimedFrame tf{f->eof_ns, f->frame};
    add_line(tf);
    analyzer::Record r;
    r.frame = tf;
    r.queued_ns = f->queued_ns;
    r.sof_ns = f->sof_ns;
    r.node = static_cast<std::int16_t>(f->node);
    metrics_.add(r);
    ++frames_;
    frames_window_++;
    busy_window_ns_ += f->eof_ns - f->sof_ns;
    for (std::size_t w = 0; w < 4; ++w) {
      if (f->frame.id != cmd_ids_[w]) continue;
      cmd_times_[w].push_back(f->eof_ns);
      if (cat_.decode(f->frame, dec_))
        wheel_cmds_.push_back({f->eof_ns, static_cast<int>(w), dec_.get(agv_names::kTargetSpeed)});
    }
    if (f->frame.id == wheel_mode_id_ && cat_.decode(f->frame, dec_)) {
      const bool normal = dec_.get(agv_names::kRequestedWheelSet) > 0.5;
      wheel_mode_cmds_.push_back({f->eof_ns, normal});
      events_.push_back({to_s(f->eof_ns), EventKind::wheel_set,
                         fmt::format("{} {}={} ({} wheels)", agv_names::kWheelModeCmd, agv_names::kRequestedWheelSet,
                                     normal ? 1 : 0, normal ? "normal" : "Mecanum")});
    }
    if (f->frame.id == imu_motion_id_ || f->frame.id == task_id_) {
      if (cat_.decode(f->frame, dec_)) {
        if (f->frame.id == imu_motion_id_) {
          if (dec_.flag(agv_names::kSlipDetected)) slip_times_.push_back(f->eof_ns);
          if (dec_.flag(agv_names::kRoughFloor)) {
            if (rough_times_.empty() || f->eof_ns - rough_times_.back() > 100 * kMs)
              events_.push_back({to_s(f->eof_ns), EventKind::floor,
                                 fmt::format("{} {}=1", agv_names::kImuMotion, agv_names::kRoughFloor)});
            rough_times_.push_back(f->eof_ns);
          }
        } else {
          const int issuer = static_cast<int>(dec_.get(agv_names::kIssuingNode));
          const int task = static_cast<int>(dec_.get(agv_names::kTaskSignal));
          if (issuer != last_issuer_) {
            events_.push_back({to_s(f->eof_ns), EventKind::supervisor, fmt::format("node {} issues TASK (supervisor)", issuer)});
            if (last_issuer_ != 0) leader_changed_ = true;
            last_issuer_ = issuer;
          }
          if (task != last_task_) {
            events_.push_back({to_s(f->eof_ns), EventKind::task,
                               "task " + cat_.value_name(agv_names::kTask, agv_names::kTaskSignal, task)});
            if (task == home_task_ && home_ns_ < 0) home_ns_ = f->eof_ns;
            last_task_ = task;
          }
        }
      }
    }
  } else if (const auto* e = std::get_if<can::BenchErrorEvent>(&ev)) {
    const can::TimedFrame tf{e->end_ns, e->error_frame};
    add_line(tf);
    analyzer::Record r;
    r.frame = tf;
    r.node = static_cast<std::int16_t>(e->node);
    metrics_.add(r);
    ++error_frames_;
    busy_window_ns_ += e->end_ns - e->sof_ns;
  } else if (const auto* s = std::get_if<can::BenchStateEvent>(&ev)) {
    const can::TimedFrame tf{s->time_ns, s->error_frame};
    add_line(tf);
    analyzer::Record r;
    r.frame = tf;
    r.node = static_cast<std::int16_t>(s->node);
    metrics_.add(r);
    transitions_.push_back({s->time_ns, s->node, static_cast<int>(s->to)});
    events_.push_back({to_s(s->time_ns), EventKind::controller,
                       fmt::format("{} {} -> {} (TEC {}, REC {})", node_name(s->node), can::to_string(s->from),
                                   can::to_string(s->to), s->tec, s->rec)});
  }
}


std::string Recorder::node_name(int ctrl) const {
  const auto i = static_cast<std::size_t>(ctrl);
  if (ctrl >= 0 && i < node_of_ctrl_.size() && node_of_ctrl_[i] > 0) return fmt::format("node {}", node_of_ctrl_[i]);
  return fmt::format("controller {} (no node)", ctrl);
}

void Recorder::add_line(const can::TimedFrame& tf) {
  char buf[can::kMaxCandumpLineChars];
  const std::size_t n = can::format_candump_line(buf, tf, kInterface);
  candump_.append(buf, n);
  frames_all_.push_back(tf);
}

}  // namespace hil::bench::run
