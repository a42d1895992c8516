ids:
  - id: WHEEL1_CDM
    jitter_std_max_us: 200
