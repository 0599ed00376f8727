"""Results of a run: the time series, metrics, figures and atomic saving."""
