rta:
  nodes:
    - {node: WHEEL5, tx_buffers: 3}
bus:
  load_mean_max: 0.5
