"""wetshear.statistics: steady-state statistics of time series (transient, means, blocking
errors), used by the runner (stop.rel_error, result.json) and by analysis/."""
