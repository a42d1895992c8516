all_ids: {jitter_std_max_us: 1000}
plot_signals: [TASK.Task, TASK.Task, BATTERY_STATUS.NoLoadVoltage, TASK]
