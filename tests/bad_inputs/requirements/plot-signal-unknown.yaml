bus:
  load_mean_max: 0.5
plot_signals:
  - TASK.Task
  - BATTERY_STATUS.NoLoadVoltag
