"""Post-processing: pure functions of result Datasets (metrics, regimes,
spectra, waterfall and envelope)."""
