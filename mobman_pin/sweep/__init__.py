"""Monte-Carlo sweeps: settings, per-run draws, storage, report, cluster."""
