"""Drivers that turn a config into result Datasets: simulate, sweep, ramp,
study and the paper's reproduction."""
