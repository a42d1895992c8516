# Names resolved against fixtures/agv.dbc (the fuzz target reads every input with and without it).
bus:
  load_peak_max:
    - {window_ms: 1000, max: 0.6}
ids:
  - {id: WHEEL1_CMD, jitter_std_max_us: 200, latency_max_us: 2000}
  - {id: TASK, gap_max_ms: 600, within_rta_bound: true}
  - {id: 0x062, cycle_ms: 10, missed_max: 0}
rta:
  messages:
    - {id: ESTOP, min_interval_ms: 25}
  nodes:
    - {node: WHEEL1, tx_buffers: 3, policy: buffer-order, abort: false, txp_by_id: false}
    - {node: LASER, tx_buffers: 2}
plot_signals:
  - WHEEL1_STATUS.EncoderPulseRate
  - TASK.Task
