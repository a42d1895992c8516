interface: can0
all_ids:
  cycle_ms: 10
