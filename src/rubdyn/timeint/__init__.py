"""Time integration: Runge-Kutta tableaux as data, the compiled event-locating
adaptive step, and steady-state detection. No I/O and no Datasets here."""
