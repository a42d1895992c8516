campaign: x
defaults:
  world: {width_m: 20, length_m: 12}
  start: {x_m: 2.0, y_m: 3.0, yaw_deg: 0}
  mission:
    - {go_to: [9.0, 3.0], speed_m_s: 0.5}
  seed: 1
  duration_s: 10
scenarios:
  - name: a
    plot_signals:
      - TASK.Task
      - BATTERY_STATUS.Voltage
