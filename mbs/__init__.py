"""Exudyn multibody aircraft, time-domain runs, validation harness and the taxisim command line."""
