"""What a run leaves behind: logs, run directories, metrics, report, plots, bench summary."""
