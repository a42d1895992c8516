# Near misses of the DBC's names: "did you mean" from the edit-distance search.
ids:
  - {id: WHEEL1_CDM, jitter_std_max_us: 200}
rta:
  nodes:
    - {node: WHEL1, tx_buffers: 3}
plot_signals:
  - WHEEL1_STATS.EncoderPulseRate
  - TASK.Tsk
